"""What ``bamax``'s network sees of each move: a few numbers about the cell it leads to.

The paper's network looks at whole-map images squeezed to 16x16, in which a pocket of
one or two unexplored cells next to the agent is a fraction of a pixel, and in which
nothing says how far the other agents are from the cell a move leads to. ``bamax``
scores each of an agent's six moves from a short description of the move's cell ``c``
(its neighbour in that direction), the same on every grid size -- which is what lets a
policy trained on G10 play G60:

=====  =========================================================================
index  feature of the move to cell ``c``
=====  =========================================================================
0      pocket count: unexplored cells around ``c``, / 6 (the pocket rule's key)
1      two-step look-ahead of the pocket rule (:func:`bamax.features.moves.lookahead_values`), / 6
2      hex distance from ``c`` to the nearest other agent, / 10 (capped at 1)
3      that distance minus the same from the agent's own cell (-1, 0, +1: toward / away)
4      other agents within hex distance 2 of ``c``
5      other agents within hex distance 3 of ``c``
6      unexplored cells within hex distance 2 of ``c``, / 18
7      unexplored cells within hex distance 3 of ``c``, / 36
8      cells that exist within hex distance 2 of ``c``, / 18 (edges and holes)
9      a lower-index agent (which moves first this step) stands next to ``c``
10     1 / team size (1 for a lone agent): what the other-agent columns mean
11     sides of ``c`` known to be closed (walls seen from explored cells, grid edges, holes), / 6
12     open sides of the agent's own cell, / 6 (how walled the maze is around it)
13     communication: 1 / (1 + R) under a finite communication range R, 0 with the shared map
=====  =========================================================================

A network reads the first ``F`` columns (its checkpoint's ``features``): the 0.3 model
reads the first 10 and the shipped model the first 13, so appending columns never changes
an older model's moves. Column 13 is the same for every move and agent of a world: it
tells a network trained under several communication ranges which one it plays
(docs/conditions.md, "Training with a communication range").

Only the known state is read: which cells are explored, where the agents are, which
cells exist, the sides of explored cells. Counts of "unexplored" never include cells outside the maze's shape.
Nothing global (the share explored, the grid size) is included: such features let a
policy fitted on G10 tell G10 apart and lose at G40 (measured, docs/learner.md).

The pocket rule's own numbers live here too, so that the rule (``explorers/pocket.py``) and
the network read the same ones: :func:`pocket_counts` (features 0) and
:func:`lookahead_values` (feature 1, :data:`NOTHING_AHEAD` when a candidate has no
unexplored neighbour).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numba import njit

from bamax.maze.hexgrid import cube_coords
from bamax.world.lockstep import step_kernel

NUM_FEATURES = 14
#: The columns of the 0.3 release's model (the first ``LEGACY_FEATURES`` of the table).
LEGACY_FEATURES = 10
#: Radius of the neighbourhood counts around a move's cell.
RADIUS = 3
#: Distances to other agents are divided by this and capped at 1.
DISTANCE_SCALE = 10.0
#: The pocket rule's look-ahead value of a candidate with no unexplored neighbour (nothing ahead).
NOTHING_AHEAD = 6


def patch_offsets(radius: int) -> np.ndarray:
    """``(P, 3)`` cube offsets of every cell within ``radius`` (hex distance), in a fixed order."""
    r = np.arange(-radius, radius + 1)
    x, y = np.meshgrid(r, r, indexing="ij")
    z = -x - y
    keep = np.maximum(np.abs(x), np.maximum(np.abs(y), np.abs(z))) <= radius
    return np.stack([x[keep], y[keep], z[keep]], axis=1)


@lru_cache(maxsize=32)
def patch_table(rows: int, cols: int, radius: int = RADIUS) -> np.ndarray:
    """``(N, P)`` int32: the cell at each offset of :func:`patch_offsets` around each cell (-1: off grid)."""
    cube = cube_coords(rows, cols).astype(np.int64)
    world = cube[:, None, :] + patch_offsets(radius)[None, :, :]
    x, z = world[..., 0], world[..., 2]
    r, c = z, x + (z - (z & 1)) // 2
    inside = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
    table = np.where(inside, r * cols + c, -1).astype(np.int32)
    table.setflags(write=False)
    return table


@lru_cache(maxsize=8)
def _ring(radius: int) -> np.ndarray:
    """Hex distance of each offset of :func:`patch_offsets` from the centre."""
    return np.abs(patch_offsets(radius)).max(1)


def world_exists(world) -> np.ndarray:
    """``(B, N)`` cells that exist (the maze's shape; every cell of a rectangle)."""
    exists = getattr(world, "exists", None)
    if exists is None:
        return np.ones((world.num_mazes, world.num_cells), dtype=bool)
    return exists


def move_features(world, which: np.ndarray) -> np.ndarray:
    """``(n, 6, NUM_FEATURES)`` float32 for the agents ``which`` ``(B, k)``, row-major order.

    Compiled (:func:`agent_features`, the function the compiled episodes call), so that the
    step-by-step and the compiled ``bamax`` read the very same numbers."""
    which = np.ascontiguousarray(which, dtype=bool).reshape(world.num_mazes, world.num_agents)
    return _features_batch(*feature_tables(world), *feature_state(world), which)


def comm_signal(world) -> float:
    """Feature 13: ``1 / (1 + R)`` under a finite communication range ``R``, 0 with the shared map."""
    from bamax.core.conditions import UNLIMITED_RANGE

    comm_range = getattr(world, "comm_range", UNLIMITED_RANGE)
    return 0.0 if comm_range == UNLIMITED_RANGE else 1.0 / (1.0 + int(comm_range))


def feature_state(world) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(explored, exists, open_sides, occupied, pos)``: the per-maze state :func:`agent_features` reads
    (of ``open_sides`` only the rows of explored cells, which the agents know)."""
    return world.explored, world_exists(world), world.open_sides, world.occupied, world.pos


def feature_tables(world) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """``(nbr, cube, patch, ring, signal)``: the constant tables :func:`agent_features` reads, and
    the world's :func:`comm_signal`."""
    cube = cube_coords(world.rows, world.cols).astype(np.int64)
    return world.nbr, cube, patch_table(world.rows, world.cols), _ring(RADIUS).astype(np.int64), comm_signal(world)


@step_kernel
def _hex_distance(cube, a, b):
    return max(abs(cube[a, 0] - cube[b, 0]), abs(cube[a, 1] - cube[b, 1]), abs(cube[a, 2] - cube[b, 2]))


@step_kernel
def _nearest_other(cube, pos_b, i, c):
    """Hex distance from cell ``c`` to the nearest agent but ``i`` (10**6: there is none)."""
    best = 10**6
    for j in range(pos_b.shape[0]):
        if j != i:
            best = min(best, _hex_distance(cube, c, pos_b[j]))
    return best


@step_kernel
def _unexplored_count(nbr, explored_b, exists_b, c):
    """Existing unexplored cells around cell ``c``."""
    count = 0
    for e in range(6):
        x = nbr[c, e]
        if x >= 0 and exists_b[x] and not explored_b[x]:
            count += 1
    return count


@step_kernel
def _lookahead(nbr, explored_b, exists_b, c):
    """:func:`lookahead_values` of the candidate cell ``c``."""
    c_unexplored = 1 if exists_b[c] and not explored_b[c] else 0
    ahead = NOTHING_AHEAD
    for e in range(6):
        x = nbr[c, e]
        if x >= 0 and exists_b[x] and not explored_b[x]:
            ahead = min(ahead, _unexplored_count(nbr, explored_b, exists_b, x) - c_unexplored)
    return ahead


@step_kernel
def _agent_at(pos_b, cell):
    """The agent standing on ``cell`` (-1: nobody)."""
    for j in range(pos_b.shape[0]):
        if pos_b[j] == cell:
            return j
    return -1


@step_kernel
def agent_features(nbr, cube, patch, ring, signal, explored_b, exists_b, open_b, occupied_b, pos_b, i, out, row):
    """The features of agent ``i``'s six moves (module table) into ``out[row]`` ``(6, F)`` float32.

    The one implementation of the table: counts in integers, divisions in float64, one
    rounding to float32 (what numpy's formula of each column gives)."""
    here = pos_b[i]
    from_here = _nearest_other(cube, pos_b, i, here)
    own_open = 0
    for d in range(6):
        own_open += open_b[here, d]
    for d in range(6):
        target = nbr[here, d]
        c = target if target >= 0 else here
        to_c = _nearest_other(cube, pos_b, i, c)
        pocket = _unexplored_count(nbr, explored_b, exists_b, c) if target >= 0 else 0
        ahead = _lookahead(nbr, explored_b, exists_b, c) if target >= 0 else NOTHING_AHEAD
        near2 = near3 = unexplored2 = unexplored3 = exist2 = first = 0
        for p in range(patch.shape[1]):
            x = patch[c, p]
            if x < 0 or not exists_b[x]:
                continue
            inner = ring[p] <= 2
            exist2 += inner
            if not explored_b[x]:
                unexplored3 += 1
                unexplored2 += inner
            elif occupied_b[x]:
                who = _agent_at(pos_b, x)
                if who >= 0 and who != i:
                    near3 += 1
                    near2 += inner
                if 0 <= who < i and ring[p] == 1:
                    first = 1
        out[row, d, 0] = np.float32(pocket / 6.0)
        out[row, d, 1] = np.float32(ahead / 6.0)
        out[row, d, 2] = min(np.float32(np.float32(to_c) / np.float32(DISTANCE_SCALE)), np.float32(1.0))
        out[row, d, 3] = np.float32(max(-1, min(1, to_c - from_here)))
        out[row, d, 4] = np.float32(near2)
        out[row, d, 5] = np.float32(near3)
        out[row, d, 6] = np.float32(unexplored2 / 18.0)
        out[row, d, 7] = np.float32(unexplored3 / 36.0)
        out[row, d, 8] = np.float32(exist2 / 18.0)
        out[row, d, 9] = np.float32(first)
        out[row, d, 10] = np.float32(1.0 / pos_b.shape[0])
        out[row, d, 11] = np.float32(_known_closed(nbr, explored_b, exists_b, open_b, c) / 6.0) if target >= 0 else 0
        out[row, d, 12] = np.float32(own_open / 6.0)
        out[row, d, 13] = np.float32(signal)


@step_kernel
def _known_closed(nbr, explored_b, exists_b, open_b, c):
    """Sides of cell ``c`` known to be closed: facing off the grid or a hole, or a wall of an
    explored neighbour (whose sides its visitor saw)."""
    count = 0
    for e in range(6):
        x = nbr[c, e]
        if x < 0 or not exists_b[x] or (explored_b[x] and not open_b[c, e]):
            count += 1
    return count


@njit(cache=True)
def _features_batch(nbr, cube, patch, ring, signal, explored, exists, open_sides, occupied, pos, which):
    b_count, k = which.shape
    out = np.zeros((which.sum(), 6, NUM_FEATURES), dtype=np.float32)
    row = 0
    for b in range(b_count):
        for i in range(k):
            if which[b, i]:
                agent_features(
                    nbr, cube, patch, ring, signal, explored[b], exists[b], open_sides[b], occupied[b], pos[b], i, out,
                    row,
                )  # fmt: skip
                row += 1
    return out


def _unexplored(world) -> np.ndarray:
    """``(B, N)`` cells that exist and are not explored."""

    return world_exists(world) & ~world.explored


def _count_around(world, cells: np.ndarray, unexplored: np.ndarray) -> np.ndarray:
    """Unexplored cells around each of ``cells`` ``(B, ...)`` (off-grid entries count 0)."""
    around = world.nbr[np.maximum(cells, 0)]
    rows = np.arange(world.num_mazes).reshape((-1,) + (1,) * (around.ndim - 1))
    return ((around >= 0) & unexplored[rows, np.maximum(around, 0)]).sum(-1)


def pocket_counts(world) -> np.ndarray:
    """``(B, k, 6)`` int: unexplored cells around the neighbour in each direction of each agent."""
    cells = world.nbr[world.pos]
    return np.where(cells >= 0, _count_around(world, cells, _unexplored(world)), 0)


def lookahead_values(world) -> np.ndarray:
    """``(B, k, 6)`` int: the two-step look-ahead of each candidate (lower = more isolated).

    For the neighbour ``c`` in direction ``d``: the fewest unexplored cells around any
    unexplored neighbour ``x`` of ``c``, not counting ``c`` itself (it will be explored);
    :data:`NOTHING_AHEAD` when ``c`` has no unexplored neighbour.
    """
    unexplored = _unexplored(world)
    cells = world.nbr[world.pos]  # (B, k, 6)
    ahead = world.nbr[np.maximum(cells, 0)]  # (B, k, 6, 6)
    rows = np.arange(world.num_mazes)[:, None, None, None]
    live = (ahead >= 0) & (cells[..., None] >= 0) & unexplored[rows, np.maximum(ahead, 0)]
    c_unexplored = (cells >= 0) & unexplored[rows[..., 0], np.maximum(cells, 0)]
    counts = _count_around(world, ahead, unexplored) - c_unexplored[..., None]  # c is around each x
    return np.where(live, counts, NOTHING_AHEAD).min(-1)

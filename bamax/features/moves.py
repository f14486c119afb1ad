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
=====  =========================================================================

Only the known state is read: which cells are explored, where the agents are, which
cells exist. Counts of "unexplored" never include cells outside the maze's shape.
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

from bamax.maze.hexgrid import cube_coords

NUM_FEATURES = 10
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
    """``(n, 6, NUM_FEATURES)`` float32 for the agents ``which`` ``(B, k)``, row-major order."""

    b_idx, agent = np.nonzero(which)
    k = world.num_agents
    cube = cube_coords(world.rows, world.cols).astype(np.int64)
    here = world.pos[b_idx, agent]
    target = world.nbr[here]  # (n, 6); -1 off grid
    cells = np.where(target >= 0, target, here[:, None])
    others = world.pos[b_idx]  # (n, k)
    is_other = np.arange(k)[None, :] != agent[:, None]

    def nearest_other(from_cells):  # (n, m) -> (n, m) hex distance to the nearest other agent
        gap = np.abs(cube[from_cells][:, :, None, :] - cube[others][:, None, :, :]).max(-1)
        return np.where(is_other[:, None, :], gap, 10**6).min(-1)

    to_c = nearest_other(cells).astype(np.float32)
    from_here = nearest_other(here[:, None])
    rows = b_idx[:, None, None]
    ring = _ring(RADIUS)
    around = patch_table(world.rows, world.cols)[cells]  # (n, 6, P)
    inside = around >= 0
    safe = np.maximum(around, 0)
    exists = inside & world_exists(world)[rows, safe]
    unexplored = exists & ~world.explored[rows, safe]
    occupant = np.zeros((world.num_mazes, world.num_cells), dtype=np.int64)  # agent index + 1
    occupant[np.repeat(np.arange(world.num_mazes), k), world.pos.reshape(-1)] = np.tile(
        np.arange(1, k + 1), world.num_mazes
    )
    who = np.where(exists, occupant[rows, safe] - 1, -1)
    other = (who >= 0) & (who != agent[:, None, None])
    first = (who >= 0) & (who < agent[:, None, None]) & (ring == 1)
    columns = [
        pocket_counts(world)[b_idx, agent] / 6.0,
        lookahead_values(world)[b_idx, agent] / 6.0,
        np.minimum(to_c / DISTANCE_SCALE, 1.0),
        np.clip(to_c - from_here, -1, 1),
        (other & (ring <= 2)).sum(-1),
        other.sum(-1),
        (unexplored & (ring <= 2)).sum(-1) / 18.0,
        unexplored.sum(-1) / 36.0,
        (exists & (ring <= 2)).sum(-1) / 18.0,
        first.any(-1),
    ]
    return np.stack(columns, axis=-1).astype(np.float32)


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

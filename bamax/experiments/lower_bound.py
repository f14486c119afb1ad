"""A per-episode lower bound on simulation steps: the layered counting bound.

For an episode with ``k`` agents on starts ``s_1..s_k`` let ``d(c)`` be the maze
distance (moves through open sides of the *true* maze) from cell ``c`` to its nearest
start, and ``N_r = #{c : d(c) > r}`` the cells farther than ``r`` from every start.
Then every explorer, however clever and whatever it knows, needs at least

    LB = max over 0 <= r < max_c d(c) of  r + ceil(N_r / k)

simulation steps (``LB = 0`` when the starts already cover the maze).

Why it is a lower bound. An agent moves at most one cell per step, so after ``t``
steps it has stood only on cells within distance ``t`` of its own start; hence after
``r`` steps every one of the ``N_r`` cells farther than ``r`` from *every* start is
still unexplored. From then on each step explores at most ``k`` new cells (one per
agent), so at least ``ceil(N_r / k)`` further steps are needed: ``T >= r + ceil(N_r/k)``
for every ``r`` with ``N_r > 0``. (We stop at ``r < max d``: for larger ``r``, ``N_r = 0``
and the term ``r`` would no longer be implied.) ``r = 0`` gives the plain counting
bound ``ceil((N - k) / k)``; ``r = max d - 1`` gives the farthest-cell bound ``max d``.
Failed agents or collisions only slow exploration down, so the bound holds for every
method and every episode. Since ``N_r <= N - r - 1`` whenever ``N_r > 0``, the bound is
at most ``N - 1``, below any step cap of ``4 N``: a capped episode never reports fewer
steps than its bound either.

Distances are one compiled breadth-first search per maze from all its starts at once,
for all mazes of a :class:`~bamax.world.World` in one call. On a shape (SPEC section 9)
only existing cells count: ``N_r`` and ``max d`` are taken over them, missing cells have
no distance.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from bamax.maze.hexgrid import neighbour_table
from bamax.maze.types import Maze


def start_distances(
    open_sides: np.ndarray, nbr: np.ndarray, starts: np.ndarray, exists: np.ndarray | None = None
) -> np.ndarray:
    """``(B, N)`` maze distance of every cell to its nearest start (-1 for a missing cell).

    ``open_sides`` is ``(B, N, 6)`` bool (the true maze), ``nbr`` the ``(N, 6)``
    neighbour table, ``starts`` ``(B, k)`` flat start cells, ``exists`` ``(B, N)`` the
    shape (default: every cell). One breadth-first search per maze from all its starts
    at once (compiled; ``tests/test_lower_bound.py`` checks it against networkx).
    """
    b, n, _ = open_sides.shape
    starts = np.ascontiguousarray(np.asarray(starts, dtype=np.int64).reshape(b, -1))
    exists = np.ones((b, n), dtype=bool) if exists is None else np.asarray(exists, dtype=bool).reshape(b, n)
    dist = _multi_source_bfs(np.ascontiguousarray(open_sides), np.ascontiguousarray(nbr, dtype=np.int64), starts)
    if (dist[exists] < 0).any():
        raise ValueError("a cell is unreachable from every start: the maze is not connected")
    return np.where(exists, dist, -1)


@njit(cache=True)
def _multi_source_bfs(open_sides, nbr, starts):
    b_count, n = open_sides.shape[0], open_sides.shape[1]
    dist = np.full((b_count, n), -1, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    for b in range(b_count):
        head, tail = 0, 0
        for cell in starts[b]:
            if dist[b, cell] < 0:
                dist[b, cell] = 0
                queue[tail] = cell
                tail += 1
        while head < tail:
            cell = queue[head]
            head += 1
            for d in range(6):
                other = nbr[cell, d]
                if other >= 0 and open_sides[b, cell, d] and dist[b, other] < 0:
                    dist[b, other] = dist[b, cell] + 1
                    queue[tail] = other
                    tail += 1
    return dist


def layered_bound(distances: np.ndarray, num_agents: int) -> int:
    """``max over 0 <= r < max d of r + ceil(N_r / k)`` for one maze's distances ``d``
    (negative entries, missing cells, are left out)."""
    distances = distances[distances >= 0]
    far = int(distances.max(initial=0))
    if far == 0:
        return 0
    counts = np.bincount(distances, minlength=far + 1)
    beyond = counts.sum() - np.cumsum(counts)  # beyond[r] = N_r = #cells with d > r
    r = np.arange(far)
    return int((r + -(-beyond[:far] // num_agents)).max())


def lower_bounds_of(
    open_sides: np.ndarray, nbr: np.ndarray, starts: np.ndarray, exists: np.ndarray | None = None
) -> np.ndarray:
    """``(B,)`` layered bounds of mazes ``open_sides`` ``(B, N, 6)`` with starts ``(B, k)``
    on the shapes ``exists`` ``(B, N)`` (SPEC section 9: missing cells do not count)."""
    starts = np.asarray(starts).reshape(open_sides.shape[0], -1)
    dist = start_distances(open_sides, nbr, starts, exists)
    return np.array([layered_bound(d, starts.shape[1]) for d in dist], dtype=np.int64)


def lower_bound(maze: Maze, starts) -> int:
    """The layered bound of one episode: ``maze`` with agents starting on flat cells ``starts``."""
    nbr = neighbour_table(maze.rows, maze.cols)
    starts = np.asarray(starts, dtype=np.int64).reshape(1, -1)
    return int(lower_bounds_of(maze.open_sides[None], nbr, starts, maze.exists[None])[0])


def lower_bounds(world) -> np.ndarray:
    """``(B,)`` layered bounds of every maze of a :class:`~bamax.world.World` (from its starts)."""
    return lower_bounds_of(world.open_sides, world.nbr, world.starts, world.exists)

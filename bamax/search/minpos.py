"""``minpos``'s targets (Bautin et al. 2012): each agent's frontier cell with the fewest agents closer.

Agent ``i`` scores a frontier cell ``f`` by ``(agents ahead of i at f, d_i(f), tie draw)``;
an agent is ahead when its known-graph distance to ``f`` is shorter, or equal with a lower
index. Computed exactly, but with little search:

- an agent next to a frontier cell that no lower-index agent is also next to has the best
  possible score (0 ahead, distance 1): its choice is local (:func:`_local_minpos`);
- any other agent scores the frontier cells in order of its distance, its BFS advanced one
  level at a time, and stops at the first level holding a cell with nobody ahead, or once
  no frontier cell it has not scored can beat its best (:func:`_rest_is_out`); another
  agent's BFS is advanced (only as far as that level) when the hex-distance lower bound
  cannot rule it out of being ahead.

The targets are identical to a full computation at every step (``tests/test_frontier_speedups.py``
checks them against a brute-force reference). :func:`minpos_targets` serves the step-by-step
explorer, :func:`minpos_maze` (one maze, with the frontier of :mod:`bamax.search.frontier`)
the compiled episodes.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from bamax.core.rng import tie_draw
from bamax.search.frontier import FRONTIER, _adjacent, start_frontier
from bamax.world.lockstep import step_kernel


@step_kernel
def _local_minpos(links, explored_b, pos_b, active_b, i, mixed_key, step, n_slots, n):
    """MinPos target of agent ``i`` when decided by its own neighbours alone, else -1.

    A frontier cell ``f`` next to agent ``i`` has ``d_i(f) = 1``, the least possible
    (``f`` is unexplored, so no agent stands on it); agents ahead of ``i`` there are
    exactly the active lower-index agents also next to ``f``. If there is such an ``f``
    with nobody ahead, the best score is (0 ahead, distance 1): among those cells the
    largest tie draw wins (equal draws: the lower cell), as in the full scoring.
    """
    here = pos_b[i]
    best, best_draw = -1, np.uint64(0)
    for d in range(6):
        f = links[here, d]
        if f < 0 or explored_b[f]:
            continue
        ahead = False
        for j in range(i):
            if active_b[j] and _adjacent(links, pos_b[j], f):
                ahead = True
                break
        if ahead:
            continue
        draw = tie_draw(mixed_key, step, n_slots, i * n + f)
        if best < 0 or draw > best_draw or (draw == best_draw and f < best):
            best, best_draw = f, draw
    return best


@step_kernel
def _advance(links, explored_b, dist, queue, state, j, radius):
    """Resume agent ``j``'s BFS until every cell at distance ``<= radius`` has its distance.

    ``state[j]`` = ``[head, tail]`` of ``queue[j]``; the search is ``bamax.search.bfs._bfs_distances``
    run level by level (unexplored cells get a distance but are not expanded). On return
    ``queue[j, state[j, 0]:state[j, 1]]`` are the cells at distance ``radius`` (or nothing).
    A cell's sides are pushed without a branch per side, in direction order as the plain
    search does (each side leads to another cell, so one push changes none of the tests);
    a side that pushes nothing writes past the tail, where the next push writes again."""
    head, tail = state[j, 0], state[j, 1]
    while head < tail:
        c = queue[j, head]
        if dist[j, c] >= radius:
            break
        head += 1
        if not explored_b[c]:
            continue
        dc = dist[j, c] + 1
        for d in range(6):
            m = links[c, d]
            um = max(m, 0)  # (a wall, -1, reads and rewrites cell 0's distance unchanged)
            old = dist[j, um]
            fresh = (m >= 0) & (old < 0)
            dist[j, um] = dc if fresh else old
            queue[j, tail] = m
            tail += fresh
    state[j, 0], state[j, 1] = head, tail


@step_kernel
def _hex(cube, a, b):
    return max(abs(cube[a, 0] - cube[b, 0]), abs(cube[a, 1] - cube[b, 1]), abs(cube[a, 2] - cube[b, 2]))


@step_kernel
def _searched_minpos(
    links,
    cube,
    explored_b,
    frontier,
    frontier_count,
    pos_b,
    active_b,
    i,
    dist,
    queue,
    state,
    cells,
    mixed_key,
    step,
    n_slots,
):
    """MinPos target of agent ``i`` by searches that stop as soon as the answer is known.

    Frontier cells are scored in order of ``i``'s distance ``r`` (its BFS advanced one
    level at a time). No farther cell can score better once a level holds a cell with
    nobody ahead, once all ``frontier_count`` frontier cells are scored, or once every
    frontier cell not yet scored has as many agents ahead as the best cell
    (:func:`_rest_is_out`). Agent ``j`` can be ahead at ``f`` only if ``d_j(f) <= r``; the hex
    distance is a lower bound of ``d_j``, so ``j``'s BFS is advanced (to radius ``r``) only
    when that bound does not already rule ``j`` out, and the agents ahead are counted only
    until the cell is out. Equal to the full scoring.
    """
    k = pos_b.shape[0]
    n = links.shape[0]
    best, best_rank, best_d, best_draw = -1, k + 1, 1 << 30, np.uint64(0)
    radius, scan = 0, 1  # queue[i][scan:] are the cells not yet scored (the source is not a frontier cell)
    scored = 0
    while True:
        radius += 1
        # i's search may be ahead already (advanced as another agent's rival): scan by distance
        _advance(links, explored_b, dist, queue, state, i, radius)
        level_end = scan
        while level_end < state[i, 1] and dist[i, queue[i, level_end]] == radius:
            level_end += 1
        if level_end == scan:
            break
        for q in range(scan, level_end):
            f = queue[i, q]
            if explored_b[f]:
                continue
            scored += 1
            # A cell with this many agents ahead cannot beat the best (cells come in order of
            # distance: a farther equal rank is worse), so counting stops there.
            enough = best_rank if radius > best_d else best_rank + 1
            rank = 0
            for j in range(k):
                if j == i or not active_b[j]:
                    continue
                bound = _hex(cube, pos_b[j], f)
                if bound > radius or (bound == radius and j > i):
                    continue
                _advance(links, explored_b, dist, queue, state, j, radius)
                dj = dist[j, f]
                if dj >= 0 and (dj < radius or (dj == radius and j < i)):
                    rank += 1
                    if rank >= enough:
                        break
            if rank >= enough:
                continue
            draw = tie_draw(mixed_key, step, n_slots, i * n + f)
            if rank < best_rank or draw > best_draw or (draw == best_draw and f < best):
                best, best_rank, best_d, best_draw = f, rank, radius, draw
        scan = level_end
        if best_rank == 0 or scored == frontier_count:
            break
        if best_rank < k and _rest_is_out(cube, frontier, pos_b, active_b, i, radius, best_rank, dist, cells):
            break
    return best


@step_kernel
def _rest_is_out(cube, frontier, pos_b, active_b, i, radius, need, dist, cells):
    """True when every frontier cell not yet scored by agent ``i`` (so farther than ``radius``)
    has at least ``need`` agents ahead of ``i``: then none of them can beat a best cell of
    ``need`` agents ahead found within ``radius``. Agent ``j`` is surely ahead at ``f`` when its
    search has met ``f`` no farther than ``i`` can be: ``d_i(f)`` is at least ``radius + 1``,
    the hex distance, and exactly ``dist[i, f]`` if ``i``'s search has met ``f``. ``cells`` lists
    the frontier cells on first need (``cells[-1]``: how many, -1 before)."""
    k = active_b.shape[0]
    if cells[-1] < 0:
        count = 0
        for c in range(frontier.shape[0]):
            if frontier[c]:
                cells[count] = c
                count += 1
        cells[-1] = count
    for q in range(cells[-1]):
        f = cells[q]
        if 0 <= dist[i, f] <= radius:
            continue  # scored
        least = max(radius + 1, _hex(cube, pos_b[i], f), dist[i, f])
        ahead = 0
        for j in range(k):
            dj = dist[j, f]
            if j != i and active_b[j] and 0 <= dj and (dj < least or (dj == least and j < i)):
                ahead += 1
        if ahead < need:
            return False
    return True


@njit(cache=True)
def minpos_targets(nbr, cube, open_sides, explored, pos, active, blocked, mixed_keys, step):
    """``(B, k)`` MinPos targets (-1: none) for the active agents of every maze.

    Agent ``i`` picks the frontier cell minimising (active agents ahead of it, its own
    known-graph distance, then the largest ``tie_draw(mixed_keys[b], step, k*N, i*N+f)``,
    equal draws: the lower cell); agent ``j`` is ahead at ``f`` when ``d_j(f) < d_i(f)``
    or equal with ``j < i``. ``cube`` are the cells' cube coordinates (hex bound).
    """
    b_count, k = pos.shape
    out = np.full((b_count, k), -1, dtype=np.int64)
    dist, queue, state, cells = minpos_scratch(nbr.shape[0], k)
    links, frontier = np.empty((nbr.shape[0], 6), dtype=np.int32), np.empty(nbr.shape[0], dtype=np.bool_)
    memo = np.zeros(2, dtype=np.int64)
    for b in range(b_count):
        start_frontier(nbr, open_sides[b], explored[b], blocked[b], memo, frontier, links)
        minpos_maze(
            links,
            cube,
            explored[b],
            frontier,
            memo[FRONTIER],
            pos[b],
            active[b],
            mixed_keys[b],
            step,
            dist,
            queue,
            state,
            cells,
            out[b],
        )
    return out


@njit(cache=True)
def minpos_scratch(n_cells, k):
    """Scratch of :func:`minpos_maze`: per-agent distances (all -1), queues (one longer than
    the cells: :func:`_advance` writes one past its tail), search states and a list of the
    frontier cells (:func:`_rest_is_out`)."""
    return (
        np.full((k, n_cells), -1, dtype=np.int32),
        np.empty((k, n_cells + 1), dtype=np.int64),
        np.zeros((k, 2), np.int64),
        np.empty(n_cells + 1, dtype=np.int64),
    )


@step_kernel
def minpos_maze(
    links,
    cube,
    explored_b,
    frontier,
    frontier_count,
    pos_b,
    active_b,
    mixed_key,
    step,
    dist,
    queue,
    state,
    cells,
    out_b,
):
    """:func:`minpos_targets` of one maze, written to ``out_b`` (also used by compiled episodes);
    ``links``, the ``frontier`` cells and their count: the maze's, from :func:`start_frontier`
    (and :func:`track_frontier` step after step)."""
    k = pos_b.shape[0]
    n = links.shape[0]
    n_slots = k * n
    for i in range(k):
        out_b[i] = -1
        if active_b[i]:
            out_b[i] = _local_minpos(links, explored_b, pos_b, active_b, i, mixed_key, step, n_slots, n)
    cells[-1] = -1  # (the frontier cells are listed only if a search needs them)
    for j in range(k):  # fresh searches, started only where needed
        state[j, 0], state[j, 1] = 0, 1
        queue[j, 0] = pos_b[j]
        dist[j, pos_b[j]] = 0
    for i in range(k):
        if active_b[i] and out_b[i] < 0:
            out_b[i] = _searched_minpos(
                links,
                cube,
                explored_b,
                frontier,
                frontier_count,
                pos_b,
                active_b,
                i,
                dist,
                queue,
                state,
                cells,
                mixed_key,
                step,
                n_slots,
            )
    for j in range(k):
        for q in range(state[j, 1]):
            dist[j, queue[j, q]] = -1

"""Numba kernels of the frontier-assignment baselines (``minpos``, ``hungarian``).

Both baselines used to run, every step, a full BFS from every agent over the whole
explored region: ``O(k * explored)`` per maze and step, which made them 10-20x slower
than ``nearest-frontier``. These kernels avoid most of that work, each exactly:

- :func:`minpos_targets`: an agent next to a frontier cell that no lower-index agent
  is also next to has MinPos's best possible score (0 agents ahead, distance 1), so
  its choice is local and needs no search. Any other agent scores the frontier cells
  in order of its distance, its BFS advanced one level at a time, and stops at the
  first level holding a cell with nobody ahead, or once no frontier cell it has not
  scored can beat its best; another agent's BFS is advanced (only as far as that level)
  when the hex-distance lower bound cannot rule it out of being ahead. The targets are
  identical to a full computation at every step (``tests/test_frontier_speedups.py``
  checks it against a brute-force reference).
- :func:`assignment_candidates`: by an exchange argument, some minimum-cost matching
  of ``a`` agents to frontier cells gives every agent one of its own ``a`` nearest
  cells (if agent ``i``'s cell is not among them, one of them is free - the other
  ``a - 1`` agents hold at most ``a - 1`` - and is no farther). So each agent's BFS
  stops after its ``a`` nearest frontier cells, the columns are their union (at most
  ``a * a`` cells, in cell order), and a pair the BFS did not reach costs ``FAR``:
  the matching found is still of minimum total distance.

Everything reads only the known state: ``open_sides`` of explored cells (``hungarian_maze``'s
``links`` copy every cell's sides, and are followed only out of explored cells).
:func:`minpos_maze` and :func:`hungarian_maze` (one maze's targets) serve the compiled
episodes (:mod:`bamax.explorers.frontier_episodes`); :func:`hungarian_maze` keeps a memory
from step to step of one maze and prunes the candidate searches with it, exactly.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .lsap import assign_into, assign_scratch
from .planner import _bfs_distances, tie_draw
from .world import step_kernel

#: Cost of a pair whose distance is unknown or infinite (larger than any path).
FAR = 1 << 30


# -- the frontier of one maze, kept step by step (both baselines' compiled episodes) ----------
#: ``memo`` slots: cells met by :func:`hungarian_maze`'s searches since its ``lower`` bounds were
#: last refreshed, and the number of frontier cells (-1: a new maze, see :func:`start_frontier`).
WORK, FRONTIER = 0, 1


@step_kernel
def start_frontier(nbr, open_b, explored_b, blocked_b, memo, frontier, links):
    """The memory of a maze met for the first time: ``links[c, d]``, the neighbour one open side
    ``d`` away from ``c`` unless it is blocked (else -1; only explored cells' links are ever
    followed), and the frontier: cells not blocked, not explored, linked to an explored one."""
    n_cells = nbr.shape[0]
    for c in range(n_cells):
        frontier[c] = False
        for d in range(6):
            n = nbr[c, d]
            links[c, d] = n if n >= 0 and open_b[c, d] and not blocked_b[n] else -1
    memo[FRONTIER] = 0
    for c in range(n_cells):
        if explored_b[c] and not blocked_b[c]:
            _join_frontier(explored_b, c, memo, frontier, links)


@step_kernel
def track_frontier(explored_b, pos_b, active_b, memo, frontier, links):
    """Bring the frontier up to date: the only cells explored since the last step are where
    agents stand (entering a cell explores it); such a cell leaves the frontier and its
    unexplored linked neighbours join it."""
    for i in range(pos_b.shape[0]):
        x = pos_b[i]
        if active_b[i] and frontier[x]:
            frontier[x] = False
            memo[FRONTIER] -= 1
            _join_frontier(explored_b, x, memo, frontier, links)


@step_kernel
def _join_frontier(explored_b, c, memo, frontier, links):
    """The unexplored cells linked to the explored cell ``c`` join the frontier (and its count)."""
    for d in range(6):
        n = links[c, d]
        if n >= 0 and not explored_b[n] and not frontier[n]:
            frontier[n] = True
            memo[FRONTIER] += 1


# -- minpos ------------------------------------------------------------------------------
@step_kernel
def _adjacent(links, here, cell):
    """True when ``cell`` is one known open move from the (explored) cell ``here``."""
    for d in range(6):
        if links[here, d] == cell:
            return True
    return False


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

    ``state[j]`` = ``[head, tail]`` of ``queue[j]``; the search is ``bamax.planner._bfs_distances``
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
def _searched_minpos(links, cube, explored_b, frontier, frontier_count, pos_b, active_b, i, dist, queue, state,
                     cells, mixed_key, step, n_slots):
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
        minpos_maze(links, cube, explored[b], frontier, memo[FRONTIER], pos[b], active[b], mixed_keys[b], step, dist,
                    queue, state, cells, out[b])
    return out


@njit(cache=True)
def minpos_scratch(n_cells, k):
    """Scratch of :func:`minpos_maze`: per-agent distances (all -1), queues (one longer than
    the cells: :func:`_advance` writes one past its tail), search states and a list of the
    frontier cells (:func:`_rest_is_out`)."""
    return (np.full((k, n_cells), -1, dtype=np.int32), np.empty((k, n_cells + 1), dtype=np.int64),
            np.zeros((k, 2), np.int64), np.empty(n_cells + 1, dtype=np.int64))


@step_kernel
def minpos_maze(links, cube, explored_b, frontier, frontier_count, pos_b, active_b, mixed_key, step, dist, queue,
                state, cells, out_b):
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
            out_b[i] = _searched_minpos(links, cube, explored_b, frontier, frontier_count, pos_b, active_b, i, dist,
                                        queue, state, cells, mixed_key, step, n_slots)
    for j in range(k):
        for q in range(state[j, 1]):
            dist[j, queue[j, q]] = -1


def match_targets(which: np.ndarray, cost: np.ndarray, columns: np.ndarray, n_columns: np.ndarray,
                  full_costs=None) -> np.ndarray:
    """``(B, k)`` target cell of each agent of ``which`` from a candidate kernel's output (-1: none).

    Per maze, ``scipy.optimize.linear_sum_assignment`` matches the agents to distinct
    columns at minimum total cost; with fewer columns than agents the unmatched ones take
    their cheapest column. A maze the kernel gave up on (``n_columns == -1``) gets its
    ``(cells, matrix)`` from ``full_costs(b, agents)``.
    """
    from scipy.optimize import linear_sum_assignment

    target = np.full(which.shape, -1, dtype=np.int64)
    for b in np.flatnonzero(n_columns != 0):
        agents = np.flatnonzero(which[b])
        if n_columns[b] > 0:
            cells, matrix = columns[b, : n_columns[b]], cost[b, agents, : n_columns[b]]
        else:
            cells, matrix = full_costs(b, agents)
        rows, cols = linear_sum_assignment(matrix)
        target[b, agents[rows]] = cells[cols]
        if rows.size < agents.size:
            unmatched = np.setdiff1d(np.arange(agents.size), rows)
            target[b, agents[unmatched]] = cells[matrix[unmatched].argmin(1)]
    return target


@njit(cache=True)
def assignment_candidates(nbr, open_sides, explored, pos, active, blocked):
    """Cost matrices of the frontier assignment, restricted to each agent's nearest cells.

    Returns ``cost`` ``(B, k, k*k)`` int64, ``columns`` ``(B, k*k)`` and ``n_columns``
    ``(B,)``: with ``a`` active agents in maze ``b``, each one's BFS stops after its ``a``
    nearest frontier cells; the columns are the union of those cells in cell order and
    ``cost[b, i, c]`` is agent ``i``'s distance to ``columns[b, c]``, ``FAR`` where its
    search did not reach it (or ``i`` is inactive).
    """
    b_count, k = pos.shape
    nothing = np.zeros((b_count, nbr.shape[0]), dtype=np.bool_)
    return _candidates(nbr, open_sides, explored, pos, active, blocked, nothing, 0, k * k, False)


@njit(cache=True)
def assisted_candidates(nbr, open_sides, explored, pos, assisted, blocked, reserved, penalty):
    """Cost matrices of ``bamax``'s coordinated assistance, restricted to the cells that matter.

    Like :func:`assignment_candidates`, for the ``a`` *assisted* agents of each maze, with
    cost ``distance + penalty`` for a ``reserved`` frontier cell. Each agent's BFS runs
    until it has met ``a`` unreserved frontier cells and then finishes that distance
    level ``D``: its ``a`` cheapest cells all cost at most ``D``, and a reserved cell of
    cost at most ``D`` lies nearer still, so by the exchange argument the matching over
    these candidates has the minimum total cost over all frontier cells. Columns are the
    union of the cells met, in cell order; ``FAR`` where an agent's search did not reach.
    At most ``width`` columns fit; a maze that meets more gets ``n_columns = -1`` (the
    caller then computes it in full: it needs the rare maze with many cells at one distance).
    """
    b_count, k = pos.shape
    width = min(nbr.shape[0], 8 * k * k + 16)
    return _candidates(nbr, open_sides, explored, pos, assisted, blocked, reserved, penalty, width, True)


@njit(cache=True)
def _candidates(nbr, open_sides, explored, pos, which, blocked, reserved, penalty, width, levels):
    """The shared body of the two candidate kernels: per maze, each agent of ``which``
    searches (``levels``: :func:`_bfs_levels`, else :func:`_bfs_distances` stopping after
    as many frontier cells as there are agents), the frontier cells met form the columns
    (in cell order) and ``cost`` is distance plus ``penalty`` for ``reserved`` cells.
    A maze that meets more than ``width`` cells gets ``n_columns = -1``."""
    b_count, k = pos.shape
    n = nbr.shape[0]
    cost = np.full((b_count, k, width), FAR, dtype=np.int64)
    columns = np.full((b_count, width), -1, dtype=np.int64)
    n_columns = np.zeros(b_count, dtype=np.int64)
    dist = np.full((k, n), -1, dtype=np.int32)
    queue = np.empty((k, n + 1), dtype=np.int64)  # (+1: _bfs_levels writes one past its tail)
    reached = np.zeros(k, dtype=np.int64)  # queue length of each agent's search
    flag = np.zeros(n, dtype=np.bool_)
    for b in range(b_count):
        agents = 0
        for i in range(k):
            agents += which[b, i]
        if agents == 0:
            continue
        count = 0
        for i in range(k):
            reached[i] = 0
            if not which[b, i]:
                continue
            if levels:
                reached[i] = _bfs_levels(nbr, open_sides[b], explored[b], pos[b, i], blocked[b], reserved[b],
                                         dist[i], queue[i], agents)
            else:
                reached[i] = _bfs_distances(nbr, open_sides[b], explored[b], pos[b, i], blocked[b], dist[i],
                                            queue[i], agents)
            count = _add_columns(explored[b], queue[i], reached[i], flag, columns[b], count, width)
        if count > width:  # too many to hold: the caller does this maze in full
            for i in range(k):
                for q in range(reached[i]):
                    flag[queue[i, q]] = False
            n_columns[b] = -1
        else:
            columns[b, :count].sort()
            n_columns[b] = count
            for col in range(count):
                c = columns[b, col]
                flag[c] = False
                for i in range(k):
                    if dist[i, c] >= 0:
                        cost[b, i, col] = dist[i, c] + penalty * reserved[b, c]
        for i in range(k):  # reset the touched distances (keeps the reset O(visited))
            for q in range(reached[i]):
                dist[i, queue[i, q]] = -1
    return cost, columns, n_columns


@step_kernel
def _add_columns(explored_b, queue_i, reached_i, flag, columns_b, count, width):
    """The frontier cells of ``queue_i[:reached_i]`` not yet ``flag``-ged join the columns (the
    first ``width`` of them fit); returns the new column count."""
    for q in range(reached_i):
        c = queue_i[q]
        if not explored_b[c] and not flag[c]:
            flag[c] = True
            if count < width:
                columns_b[count] = c
            count += 1
    return count


@step_kernel
def _bfs_levels(nbr, open_b, explored_b, source, blocked_b, reserved_b, dist, queue, wanted):
    """BFS from ``source`` until ``wanted`` unreserved frontier cells are met, to the end of that level.

    A cell's sides are pushed without a branch per side, in direction order (as
    :func:`_advance`; ``queue`` has room for one more than the cells)."""
    dist[source] = 0
    queue[0] = source
    head, tail, found, stop_level = 0, 1, 0, -1
    while head < tail:
        c = queue[head]
        head += 1
        if stop_level >= 0 and dist[c] >= stop_level:
            break
        if not explored_b[c]:
            continue
        dc = dist[c] + 1
        first = tail
        for d in range(6):
            m = nbr[c, d]
            um = max(m, 0)  # (off the grid, -1, reads and rewrites cell 0's distance unchanged)
            old = dist[um]
            fresh = (m >= 0) & open_b[c, d] & (old < 0) & (not blocked_b[um])
            dist[um] = dc if fresh else old
            queue[tail] = m
            tail += fresh
        if stop_level < 0:
            met = 0
            for q in range(first, tail):
                met += (not explored_b[queue[q]]) & (not reserved_b[queue[q]])
            if found < wanted <= found + met:
                stop_level = dc
            found += met
    return tail


# -- hungarian's targets, one maze at a time (compiled episodes) ------------------------------
#: ``lower`` is refreshed once the searches have met this many times the maze's explored cells
#: (a refresh costs about one search over every explored cell).
REFRESH_AFTER = 16
#: :func:`_forced_first_move`'s answer when the shortest paths to a target start differently
#: (or are too many to follow): the caller runs A*.
UNDECIDED = -2
#: The most cells of one distance :func:`_forced_first_move` follows before it gives up.
TRACE_WIDTH = 8


@njit(cache=True)
def hungarian_scratch(n_cells, k):
    """Scratch of :func:`hungarian_maze`: per-agent distances (all -1) and queues, queue lengths,
    column flags (all False), columns, the maze's search memory - ``lower``, ``reach``,
    ``memo``, the ``frontier`` cells and the ``links`` - which :func:`hungarian_forget` resets,
    the ``trace`` of :func:`_forced_first_move`, and room for the cost matrix, the matched
    columns and the matching's own arrays (:func:`bamax.lsap.assign_scratch`)."""
    memory = (np.zeros(n_cells, dtype=np.int64), np.full(k, -1, dtype=np.int64), np.zeros(2, dtype=np.int64),
              np.zeros(n_cells, dtype=np.bool_), np.empty((n_cells, 6), dtype=np.int32))
    hungarian_forget(*memory)
    return ((np.full((k, n_cells), -1, dtype=np.int32), np.empty((k, n_cells + 1), dtype=np.int64),
             np.zeros(k, dtype=np.int64), np.zeros(n_cells, dtype=np.bool_), np.empty(k * k, dtype=np.int64))
            + memory + (np.empty((2, 6 * TRACE_WIDTH), dtype=np.int64), np.empty(k * k * k, dtype=np.float64),
                        np.empty(k, dtype=np.int64), assign_scratch(k, k * k)))


@step_kernel
def hungarian_forget(lower, reach, memo, frontier, links):
    """Reset the search memory of :func:`hungarian_maze`: before a new maze and after a failure."""
    lower[:] = 0
    reach[:] = -1
    memo[WORK] = 0
    memo[FRONTIER] = -1


@step_kernel
def hungarian_maze(nbr, open_b, explored_b, explored_count, pos_b, active_b, blocked_b, dist, queue, reached, flag,
                   columns, lower, reach, memo, frontier, links, trace, grid, col4row, lsap, target_b, first_b):
    """``HungarianExplorer.targets`` of one maze, written to ``target_b``: the same candidate
    columns and costs as :func:`assignment_candidates`, matched by :func:`bamax.lsap.assign_into`
    (SciPy's algorithm) with the unmatched-agent rule of :func:`match_targets`. ``first_b``:
    each agent's first move toward its target where every shortest path starts with it
    (:func:`_forced_first_move`), else :data:`UNDECIDED` (-1: no target).

    Called step after step on one maze (``blocked`` fixed, cells only ever explored), it keeps
    a memory: the open ``links`` between cells, the ``frontier``, lower bounds ``lower`` of each
    cell's distance to the unexplored cells (refreshed now and then, :func:`_refresh_lower`) and
    each agent's last ``reach``; the searches are pruned with them
    (:func:`_nearest_frontier_cells`), with the same results."""
    k = pos_b.shape[0]
    agents = 0
    for i in range(k):
        target_b[i] = -1
        first_b[i] = -1
        agents += active_b[i]
    if memo[FRONTIER] < 0:
        start_frontier(nbr, open_b, explored_b, blocked_b, memo, frontier, links)
    else:
        track_frontier(explored_b, pos_b, active_b, memo, frontier, links)
    if memo[WORK] > REFRESH_AFTER * explored_count:
        _refresh_lower(explored_b, lower, links, dist[0], queue[0])
        memo[WORK] = 0
    count = 0
    for i in range(k):
        reached[i] = 0
        if active_b[i]:
            reached[i] = _nearest_frontier_cells(links, explored_b, pos_b[i], dist[i], queue[i], agents, lower, reach,
                                                 memo, i)
            memo[WORK] += reached[i]
            count = _add_columns(explored_b, queue[i], reached[i], flag, columns, count, columns.shape[0])
    if count > 0:
        _sort_small(columns, count)
        matrix = grid[: agents * count].reshape(agents, count)  # rows: the active agents in index order
        row = 0
        for i in range(k):
            if active_b[i]:
                for col in range(count):
                    matrix[row, col] = dist[i, columns[col]] if dist[i, columns[col]] >= 0 else FAR
                row += 1
        assign_into(matrix, col4row, lsap)
        row = 0
        for i in range(k):
            if active_b[i]:  # an agent left out (fewer columns than agents) takes its cheapest column
                target_b[i] = columns[col4row[row] if col4row[row] >= 0 else np.argmin(matrix[row])]
                row += 1
        for col in range(count):
            flag[columns[col]] = False
        for i in range(k):
            if target_b[i] >= 0:
                first_b[i] = _forced_first_move(links, explored_b, dist[i], pos_b[i], target_b[i], flag, trace)
    for i in range(k):
        for q in range(reached[i]):
            dist[i, queue[i, q]] = -1


@step_kernel
def _sort_small(values, count):
    """Sort ``values[:count]`` in place (insertion sort: the few candidate columns of a step)."""
    for a in range(1, count):
        v = values[a]
        b = a - 1
        while b >= 0 and values[b] > v:
            values[b + 1] = values[b]
            b -= 1
        values[b + 1] = v


@step_kernel
def _forced_first_move(links, explored_b, dist, source, target, flag, trace):
    """The direction every shortest known path ``source -> target`` starts with, found from the
    search's distances ``dist`` by following the cells one step nearer the source back from
    ``target``, one distance at a time; :data:`UNDECIDED` when those paths start in different
    directions, more than :data:`TRACE_WIDTH` cells lie at one distance, or the target was
    not met. Any shortest path then starts this way, so A*'s does too (``planner.path_step``, in ``act``).

    ``dist`` holds exact distances of every cell on those paths (see
    :func:`_nearest_frontier_cells`); a cell one nearer that links to one on a path is on one
    too. ``flag`` (all False) and ``trace`` ``(2, 6 * TRACE_WIDTH)`` are scratch."""
    if dist[target] < 1:
        return UNDECIDED
    level, count, side = dist[target], 1, 0
    trace[0, 0] = target
    while level > 1:
        nearer = 0
        for q in range(count):
            c = trace[side, q]
            for d in range(6):
                p = links[c, d]  # a neighbour; the explored p's own side, opposite, must link it to c
                if p >= 0 and dist[p] == level - 1 and explored_b[p] and links[p, (d + 3) % 6] == c and not flag[p]:
                    flag[p] = True
                    trace[1 - side, nearer] = p
                    nearer += 1
        for q in range(nearer):
            flag[trace[1 - side, q]] = False
        if nearer > TRACE_WIDTH:
            return UNDECIDED
        side, count, level = 1 - side, nearer, level - 1
    if count != 1:
        return UNDECIDED
    for d in range(6):
        if links[source, d] == trace[side, 0]:
            return d
    return UNDECIDED


@step_kernel
def _nearest_frontier_cells(links, explored_b, source, dist, queue, wanted, lower, reach, memo, i):
    """``_bfs_distances(..., stop_after=wanted)`` from agent ``i``'s cell ``source``, pruned; returns
    the queue length. ``queue[:length]`` and their ``dist`` hold the plain search's frontier
    cells, in its order and with its distances - all that the candidates read.

    Pruning (as ``planner._nearest_unexplored``): ``lower[x]`` is a lower bound of cell ``x``'s
    distance to its nearest unexplored cell, so a cell reached at distance ``j`` with
    ``j + lower[x] > B`` lies on no shortest path to an unexplored cell within distance ``B``
    and is not entered. The cells on such paths keep their distances and their order in the
    queue (breadth-first order is the order of the least direction sequence of a shortest
    path, and every cell on such a path stays), so the frontier cells within ``B`` come out
    as in the plain search. When those are ``wanted`` cells, or every frontier cell of the
    maze, the answer is the plain search's; else ``B`` doubles. The first ``B`` is one more
    than the farthest cell of the agent's last search (``reach[i]``): it moved one cell.
    """
    n_cells = links.shape[0]
    bound = max(reach[i] + 1, lower[source] + 1)
    while True:
        tail, found, last = _bounded_bfs(links, explored_b, source, dist, queue, wanted, lower, bound)
        if found == wanted or found == memo[FRONTIER] or bound < 0:
            break
        for q in range(tail):
            dist[queue[q]] = -1
        bound = 2 * bound if 2 * bound < n_cells else -1
    reach[i] = last
    return tail


@step_kernel
def _bounded_bfs(links, explored_b, source, dist, queue, wanted, lower, bound):
    """``_bfs_distances`` over ``links`` until ``wanted`` frontier cells, entering no cell reached at
    ``j`` with ``j + lower[cell] > bound`` (``bound < 0``: no pruning). Returns ``(queue length,
    frontier cells found, distance of the last one found)``.

    A cell's sides are pushed without a branch per side, in direction order (as
    :func:`_advance`); when they hold the ``wanted``-th frontier cell, the ones pushed after
    it are taken back, so the queue ends where the plain search stops."""
    dist[source] = 0
    queue[0] = source
    head, tail, found, last = 0, 1, 0, -1
    if bound < 0:
        bound = links.shape[0] + 1  # farther than any path: nothing is cut off
    while head < tail:
        c = queue[head]
        head += 1
        if not explored_b[c]:
            continue
        dc = dist[c] + 1
        first = tail
        for d in range(6):
            m = links[c, d]
            um = max(m, 0)  # (a wall, -1, reads and rewrites cell 0's distance unchanged)
            old = dist[um]
            fresh = (m >= 0) & (old < 0) & (dc + lower[um] <= bound)
            dist[um] = dc if fresh else old
            queue[tail] = m
            tail += fresh
        met = 0
        for q in range(first, tail):
            met += not explored_b[queue[q]]
        if met == 0:
            continue
        last = dc
        if found + met < wanted:
            found += met
            continue
        for q in range(first, tail):  # the wanted-th frontier cell ends the search
            if not explored_b[queue[q]]:
                found += 1
                if found == wanted:
                    for r in range(q + 1, tail):
                        dist[queue[r]] = -1
                    return q + 1, found, last
    return tail, found, last


@step_kernel
def _refresh_lower(explored_b, lower, links, h, queue):
    """Raise ``lower`` to each explored cell's distance to its nearest unexplored cell now: a
    search from every unexplored cell at once over the (symmetric) links; ``h`` is scratch, all
    -1 on entry and on return. Cells that reach none get the number of cells. Exploring cells
    only makes those distances grow, so they stay lower bounds."""
    n_cells = links.shape[0]
    tail = 0
    for c in range(n_cells):
        if explored_b[c]:
            for d in range(6):
                n = links[c, d]
                if n >= 0 and not explored_b[n]:
                    h[c] = 1
                    queue[tail] = c
                    tail += 1
                    break
    head = 0
    while head < tail:  # (sides pushed without a branch per side, as in _advance)
        c = queue[head]
        head += 1
        hc = h[c] + 1
        for d in range(6):
            n = links[c, d]
            un = max(n, 0)
            old = h[un]
            fresh = (n >= 0) & explored_b[un] & (old < 0)
            h[un] = hc if fresh else old
            queue[tail] = n
            tail += fresh
    for c in range(n_cells):
        if explored_b[c]:
            lower[c] = max(lower[c], h[c] if h[c] >= 0 else n_cells)
    for q in range(tail):
        h[queue[q]] = -1

"""``hungarian``'s targets inside compiled episodes: candidate searches pruned by a memory, then the matching.

:func:`hungarian_maze` computes one maze's targets for one step exactly as
:func:`bamax.search.candidates.assignment_candidates` plus the assignment would, and keeps a
memory from step to step of that maze: ``lower`` bounds of each cell's distance to the
frontier, refreshed once the searches have met the explored cells ``REFRESH_AFTER`` times
over, prune the candidate searches (:func:`_bounded_bfs`, :func:`_nearest_frontier_cells`) with
the same answers. The matching runs in preallocated arrays (:func:`bamax.search.lsap.assign_into`),
and a target whose shortest paths all start with the same move needs no A*
(:func:`_forced_first_move`). Only the known state is read: the ``links`` copy every cell's
sides and are followed only out of explored cells.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from bamax.search.candidates import _add_columns
from bamax.search.frontier import FAR, FRONTIER, WORK, start_frontier, track_frontier
from bamax.search.lsap import assign_into, assign_scratch
from bamax.world.lockstep import step_kernel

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
    columns and the matching's own arrays (:func:`bamax.search.lsap.assign_scratch`)."""
    memory = (
        np.zeros(n_cells, dtype=np.int64),
        np.full(k, -1, dtype=np.int64),
        np.zeros(2, dtype=np.int64),
        np.zeros(n_cells, dtype=np.bool_),
        np.empty((n_cells, 6), dtype=np.int32),
    )
    hungarian_forget(*memory)
    return (
        (
            np.full((k, n_cells), -1, dtype=np.int32),
            np.empty((k, n_cells + 1), dtype=np.int64),
            np.zeros(k, dtype=np.int64),
            np.zeros(n_cells, dtype=np.bool_),
            np.empty(k * k, dtype=np.int64),
        )
        + memory
        + (
            np.empty((2, 6 * TRACE_WIDTH), dtype=np.int64),
            np.empty(k * k * k, dtype=np.float64),
            np.empty(k, dtype=np.int64),
            assign_scratch(k, k * k),
        )
    )


@step_kernel
def hungarian_forget(lower, reach, memo, frontier, links):
    """Reset the search memory of :func:`hungarian_maze`: before a new maze and after a failure."""
    lower[:] = 0
    reach[:] = -1
    memo[WORK] = 0
    memo[FRONTIER] = -1


@step_kernel
def hungarian_maze(
    nbr,
    open_b,
    explored_b,
    explored_count,
    pos_b,
    active_b,
    blocked_b,
    dist,
    queue,
    reached,
    flag,
    columns,
    lower,
    reach,
    memo,
    frontier,
    links,
    trace,
    grid,
    col4row,
    lsap,
    target_b,
    first_b,
):
    """``HungarianExplorer.targets`` of one maze, written to ``target_b``: the same candidate
    columns and costs as :func:`assignment_candidates`, matched by :func:`bamax.search.lsap.assign_into`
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
            reached[i] = _nearest_frontier_cells(
                links, explored_b, pos_b[i], dist[i], queue[i], agents, lower, reach, memo, i
            )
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
    not met. Any shortest path then starts this way, so A*'s does too (``astar.path_step``, in ``act``).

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

    Pruning (as ``bfs._nearest_unexplored``): ``lower[x]`` is a lower bound of cell ``x``'s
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

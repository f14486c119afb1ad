"""Candidate columns for assigning agents to frontier cells: each agent's nearest frontier cells.

By an exchange argument, some minimum-cost matching of ``a`` agents to frontier cells gives
every agent one of its own ``a`` nearest cells (if agent ``i``'s cell is not among them, one
of them is free - the other ``a - 1`` agents hold at most ``a - 1`` - and is no farther). So
each agent's BFS stops after its ``a`` nearest frontier cells, the columns are their union
(at most ``a * a`` cells, in cell order), and a pair the BFS did not reach costs ``FAR``:
the matching found is still of minimum total distance.

:func:`assignment_candidates` serves ``hungarian`` step by step; :func:`assisted_candidates`
the coordinated backtrack assistance of ``bamax`` (cells other agents are about to take cost
a penalty); :func:`match_targets` solves the matchings (SciPy's ``linear_sum_assignment``)
and returns each agent's target. Only the known state is read.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

import numpy as np
from numba import njit

from bamax.search.bfs import _bfs_distances
from bamax.search.frontier import FAR
from bamax.world.lockstep import step_kernel

#: ``first`` of a cell whose shortest paths start with different moves (:func:`_bfs_levels`).
MANY_FIRST_MOVES = -2

if TYPE_CHECKING:
    from collections.abc import Callable


def match_targets(
    which: np.ndarray,
    cost: np.ndarray,
    columns: np.ndarray,
    n_columns: np.ndarray,
    full_costs: Callable[..., tuple[np.ndarray, np.ndarray]] | None = None,
) -> np.ndarray:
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
            # given by the callers whose kernel can give up on a maze (assisted_candidates)
            cells, matrix = cast("Callable[..., tuple[np.ndarray, np.ndarray]]", full_costs)(b, agents)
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
    """The shared body of the two candidate kernels: per maze, :func:`candidates_maze`."""
    b_count, k = pos.shape
    n = nbr.shape[0]
    cost = np.full((b_count, k, width), FAR, dtype=np.int64)
    columns = np.full((b_count, width), -1, dtype=np.int64)
    n_columns = np.zeros(b_count, dtype=np.int64)
    scratch = candidates_scratch(n, k)
    for b in range(b_count):
        n_columns[b] = candidates_maze(
            nbr, open_sides[b], explored[b], pos[b], which[b], blocked[b], reserved[b], penalty, width, levels,
            cost[b], columns[b], *scratch,
        )  # fmt: skip
    return cost, columns, n_columns


@njit(cache=True)
def candidates_scratch(n_cells, k):
    """Room for :func:`candidates_maze`: ``dist``, ``queue``, ``reached``, ``flag``, ``first``,
    ``lower`` and ``bounds`` (no pruning)."""
    return (
        np.full((k, n_cells), -1, dtype=np.int32),
        np.empty((k, n_cells + 1), dtype=np.int64),  # (+1: _bfs_levels writes one past its tail)
        np.zeros(k, dtype=np.int64),  # queue length of each agent's search
        np.zeros(n_cells, dtype=np.bool_),
        np.full((k, n_cells), MANY_FIRST_MOVES, dtype=np.int64),
        np.zeros(n_cells, dtype=np.int64),  # lower (read only with bounds)
        np.full(k, -1, dtype=np.int64),  # bounds: none
    )


@njit(cache=True)
def candidates_maze(
    nbr, open_b, explored_b, pos_b, which_b, blocked_b, reserved_b, penalty, width, levels,
    cost_b, columns_b, dist, queue, reached, flag, first, lower, bounds, keep=False,
):  # fmt: skip
    """One maze of the candidate kernels (compiled episodes call it directly): each agent of
    ``which_b`` searches (``levels``: :func:`_bfs_levels`, else :func:`_bfs_distances` stopping
    after as many frontier cells as there are agents), the frontier cells met form the columns
    ``columns_b`` (in cell order) and ``cost_b[i, col]`` is distance plus ``penalty`` for
    ``reserved_b`` cells (``FAR`` where ``i``'s search did not reach it). Returns the number of
    columns: 0 without agents, -1 when more than ``width`` cells were met (``cost_b`` and
    ``columns_b`` are then not written). The scratch (:func:`candidates_scratch`) is left clean,
    unless ``keep``: then ``dist`` and ``first`` (:func:`_bfs_levels`) of the searches stay for
    the caller to read, until it calls :func:`candidates_clear`. ``bounds[i] >= 0``: an upper
    bound of agent ``i``'s stop level, its search pruned by ``lower`` (:func:`_bfs_levels`),
    which each levels search then improves (:func:`learn_lower`)."""
    k = pos_b.shape[0]
    agents = 0
    for i in range(k):
        agents += which_b[i]
    if agents == 0:
        return 0
    count = 0
    for i in range(k):
        reached[i] = 0
        if not which_b[i]:
            continue
        if levels:
            reached[i] = _bfs_levels(
                nbr, open_b, explored_b, pos_b[i], blocked_b, reserved_b, dist[i], queue[i], agents, first[i], lower,
                bounds[i],
            )  # fmt: skip
            if keep:  # (compiled episodes: the bounds serve the next searches)
                learn_lower(explored_b, dist[i], queue[i], reached[i], lower)
        else:
            reached[i] = _bfs_distances(nbr, open_b, explored_b, pos_b[i], blocked_b, dist[i], queue[i], agents)
        count = _add_columns(explored_b, queue[i], reached[i], flag, columns_b, count, width)
    if count > width:  # too many to hold: the caller does this maze in full
        for i in range(k):
            for q in range(reached[i]):
                flag[queue[i, q]] = False
        count = -1
    else:
        columns_b[:count].sort()
        for col in range(count):
            c = columns_b[col]
            flag[c] = False
            for i in range(k):
                cost_b[i, col] = dist[i, c] + penalty * reserved_b[c] if dist[i, c] >= 0 else FAR
    if not keep:
        candidates_clear(dist, queue, reached)
    return count


@step_kernel
def candidates_clear(dist, queue, reached):
    """Reset the distances :func:`candidates_maze` touched (keeps the reset O(visited))."""
    for i in range(dist.shape[0]):
        for q in range(reached[i]):
            dist[i, queue[i, q]] = -1
        reached[i] = 0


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
def _bfs_levels(nbr, open_b, explored_b, source, blocked_b, reserved_b, dist, queue, wanted, first, lower, bound):
    """BFS from ``source`` until ``wanted`` unreserved frontier cells are met, to the end of that level.

    A cell's sides are pushed without a branch per side, in direction order (as
    :func:`_advance`; ``queue`` has room for one more than the cells). ``first[c]`` of each
    cell reached: the first move (direction from ``source``) that *every* shortest path to
    ``c`` shares, or :data:`MANY_FIRST_MOVES` when shortest paths start differently - then
    A* decides (its path is one of them).

    Pruning (compiled episodes; ``bound = -1``: none): given ``bound``, an upper bound of the
    level the search stops at, and ``lower[x]``, a lower bound of cell ``x``'s distance to its
    nearest unexplored cell, a cell reached at depth ``j`` with ``j + lower[x] > bound`` is on
    no shortest path to an unexplored cell within ``bound`` and is not entered. Every
    unexplored cell within ``bound`` keeps its distance and every shortest path to it, so
    the levels, the cells met, their costs and first moves are unchanged (cells pruned
    could be reached later by longer ways: only explored cells beyond the bound, which
    nothing reads, may get a larger distance). :func:`learn_lower` keeps ``lower``."""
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
        start = tail
        for d in range(6):
            m = nbr[c, d]
            um = max(m, 0)  # (off the grid, -1, reads and rewrites cell 0's distance unchanged)
            old = dist[um]
            edge = (m >= 0) & open_b[c, d] & (not blocked_b[um])
            fresh = edge & (old < 0) & ((bound < 0) | (dc + lower[um] <= bound))
            label = d if c == source else first[c]
            if edge & (old == dc) & (first[um] != label):  # a second shortest way in, starting otherwise
                first[um] = MANY_FIRST_MOVES
            first[um] = label if fresh else first[um]
            dist[um] = dc if fresh else old
            queue[tail] = m
            tail += fresh
        if stop_level < 0:
            met = 0
            for q in range(start, tail):
                met += (not explored_b[queue[q]]) & (not reserved_b[queue[q]])
            if found < wanted <= found + met:
                stop_level = dc
            found += met
    return tail


@step_kernel
def learn_lower(explored_b, dist, queue, reached, lower):
    """After a search of :func:`_bfs_levels` (``queue[:reached]``, distances ``dist``): every
    explored cell ``x`` it reached at depth ``j`` is at least ``d0 - j`` from its nearest
    unexplored cell, ``d0`` the source's (were it nearer, so would the source be; a recorded
    depth is never less than the true one). Exploring cells never brings an unexplored cell
    nearer, so the bounds hold for the rest of the episode (blocked cells unchanged)."""
    d0 = -1
    for q in range(reached):
        c = queue[q]
        if not explored_b[c]:
            d0 = dist[c]  # the first unexplored cell queued is a nearest one (queue order = depth order)
            break
    if d0 < 0:
        return  # none reached: nothing learnt (the search may have been cut short)
    for q in range(reached):
        c = queue[q]
        if explored_b[c] and d0 - dist[c] > lower[c]:
            lower[c] = d0 - dist[c]

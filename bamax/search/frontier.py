"""The frontier of one maze, kept step by step inside compiled episodes.

A frontier cell is an unexplored cell next to an explored one through a known open side.
:func:`start_frontier` lists a maze's frontier once (and builds its ``links`` table: the
open, unblocked neighbour of each side, else -1); :func:`track_frontier` updates it after
each step from the cells the agents entered. ``minpos`` (:mod:`bamax.search.minpos`) and
``hungarian`` (:mod:`bamax.search.hungarian`) read it to stop their searches as soon as
every frontier cell is scored. ``FAR`` is the cost of a pair whose distance is unknown.
"""

from __future__ import annotations

from bamax.world.lockstep import step_kernel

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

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















































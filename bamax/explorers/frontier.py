"""Frontier baselines stronger than the paper's: nearest-frontier, MinPos and Hungarian.

All three work on the **shared** known graph (explored cells and their open sides);
a *frontier cell* is an unexplored cell behind a known open side
(:func:`bamax.planner.frontier_mask`). Every agent always has a frontier target while
any is reachable, so each of them explores the whole (reachable) maze. Moves toward a
target follow shortest known paths (:mod:`bamax.planner`); cells of failed agents are
walls. After the moves are chosen, the give-way rule (:func:`bamax.planner.give_way`)
breaks head-on blocks and moves idle agents out of the way.

Ties are broken by ``tie_keys`` draws (per-maze streams), so every method is
deterministic and a maze alone behaves as inside a batch.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.optimize import linear_sum_assignment

from .. import planner
from ..rng import splitmix64, tie_keys
from ..world import STAY, World
from .assisted import AssistedExplorer, ConvoyRule, first_unexplored_policy
from .base import Explorer

#: Cost of an unreachable frontier cell in an assignment (larger than any path).
_FAR = 1 << 30


def _failed_cells(world: World) -> np.ndarray | None:
    """``(B, N)`` cells of failed agents (permanent obstacles), or None when nobody failed."""
    if not world.failed.any():
        return None
    blocked = np.zeros((world.num_mazes, world.num_cells), dtype=bool)
    b, i = np.nonzero(world.failed)
    blocked[b, world.pos[b, i]] = True
    return blocked


def unexplored_neighbour_step(world: World, draws: np.ndarray) -> np.ndarray:
    """``(B, k)``: the open side of the agent's cell leading to an unexplored cell with the
    largest tie draw, ``STAY`` if there is none (only sides of the agent's own cell are read)."""
    rows = np.arange(world.num_mazes)[:, None]
    sides = world.open_sides[rows, world.pos]  # (B, k, 6): the agent's own cell is explored
    nbr = world.nbr[world.pos]  # (B, k, 6)
    unexplored = sides & ~world.explored[rows[..., None], np.maximum(nbr, 0)]
    score = np.where(unexplored, draws >> np.uint64(1), 0) + unexplored
    best = score.argmax(-1)
    return np.where(unexplored.any(-1), best, STAY)


class _FrontierBase(Explorer):
    """Shared state: the jam counter of the give-way rule, and the convoy rule.

    Every subclass's ``act`` is wrapped (``__init_subclass__``) so that its actions pass
    through :class:`~bamax.explorers.assisted.ConvoyRule`: a maze that explores nothing
    new for ``stall_limit`` steps runs in convoy mode until it does, which guarantees
    that every reachable cell gets explored (docs/guarantees.md).
    """

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "act" in cls.__dict__ and not getattr(cls.__dict__["act"], "_convoyed", False):
            cls.act = _with_convoy(cls.__dict__["act"])

    def reset(self, world: World, keys: np.ndarray) -> None:
        super().reset(world, keys)
        self.jam = planner.JamTracker((world.num_mazes, world.num_agents))
        self.convoy = ConvoyRule()
        self.convoy.reset(world)

    def update(self, world: World, info) -> None:
        self.jam.update(info.collided)
        self.convoy.update(world)


def _with_convoy(act):
    def act_with_convoy(self, world: World) -> np.ndarray:
        return self.convoy.apply(world, act(self, world))

    act_with_convoy._convoyed = True
    act_with_convoy.__doc__ = act.__doc__
    return act_with_convoy


class NearestFrontierExplorer(AssistedExplorer):
    """``nearest-frontier``: BAMAX with the network taken out (the "no learning" ablation).

    :class:`~bamax.explorers.assisted.AssistedExplorer` with a fixed rule as the policy:
    an agent with an open side into an unexplored cell takes it - among several, the
    one with the largest seeded tie draw (standing in for the Q-network). Otherwise it
    takes backtrack assistance: the first move of a shortest path through the shared
    known graph to the nearest unexplored cell
    (:func:`bamax.planner.nearest_unexplored_step`, ties by a seeded direction order
    at the agent's cell), which is the frontier-based exploration of Yamauchi (1997).
    The assisted explorer's stuck, give-way and convoy rules make it finish.
    """

    name = "nearest-frontier"

    def __init__(self, **options):
        super().__init__(first_unexplored_policy(), **options)


@njit(cache=True)
def _minpos_targets(dist, frontier, mixed_keys, step):
    """MinPos target per agent: the frontier cell with the fewest agents ahead of it.

    ``dist`` ``(B, k, N)`` known-graph distances (-1 unreachable), ``frontier`` ``(B, N)``;
    tie draws are ``tie_keys(keys, step, (k, N))`` computed only where needed. Agent ``j`` is *ahead of* ``i`` at ``f`` when
    ``d_j(f) < d_i(f)``, or equal with ``j < i`` (so two agents at the same distance
    do not both count the other as behind). Minimise (agents ahead, own distance,
    draw - the largest draw wins).
    """
    b_count, k, n = dist.shape
    out = np.full((b_count, k), -1, dtype=np.int64)
    for b in range(b_count):
        for i in range(k):
            best_rank, best_d, best_draw = k + 1, 1 << 30, np.uint64(0)
            for f in range(n):
                di = dist[b, i, f]
                if not frontier[b, f] or di < 0:
                    continue
                rank = 0
                for j in range(k):
                    dj = dist[b, j, f]
                    if j != i and dj >= 0 and (dj < di or (dj == di and j < i)):
                        rank += 1
                better = rank < best_rank or (rank == best_rank and di < best_d)
                if not better and (rank != best_rank or di != best_d):
                    continue
                draw = planner.tie_draw(mixed_keys[b], step, k * n, i * n + f)
                if better or draw > best_draw:
                    best_rank, best_d, best_draw = rank, di, draw
                    out[b, i] = f
    return out


class _AssignmentExplorer(_FrontierBase):
    """Targets from an assignment of frontier cells to agents, recomputed every step."""

    def act(self, world: World) -> np.ndarray:
        blocked = _failed_cells(world)
        sources = np.where(world.active, world.pos, -1)
        frontier = planner.frontier_mask(world)
        if blocked is not None:
            frontier &= ~blocked
        dist = planner.known_distances_batch(world, sources, blocked=blocked, frontier=frontier)
        target = self.targets(world, dist, frontier)
        target = np.where(world.active, target, -1)
        step = planner.path_step(world, target, blocked=blocked)
        return planner.give_way(world, step, self.keys, self.jam.jammed)

    def targets(self, world: World, dist: np.ndarray, frontier: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class MinPosExplorer(_AssignmentExplorer):
    """``minpos``: Bautin, Simonin & Charpillet (2012), MinPos.

    Every step each agent ``i`` picks the frontier cell ``f`` that minimises the
    number of other agents closer to ``f`` than ``i`` (known-graph path distance;
    an equally close agent of lower index counts as closer), ties by ``i``'s own
    distance, then by seeded tie draws; it moves along a shortest known path
    (A*). Agents thus spread over the frontier instead of all chasing the nearest
    cell.
    """

    name = "minpos"

    def targets(self, world, dist, frontier):
        return _minpos_targets(dist, frontier, splitmix64(self.keys), world.t)


class HungarianExplorer(_AssignmentExplorer):
    """``hungarian``: frontier cells assigned to agents by a minimum-cost matching.

    Every step, per maze, ``scipy.optimize.linear_sum_assignment`` matches the active
    agents to distinct frontier cells minimising the sum of known-graph path
    distances (unreachable pairs cost ``2**30``); the frontier cells are the
    columns in cell order, so equal-cost optima are resolved by SciPy's
    deterministic solver. With fewer frontier cells than agents the unmatched
    agents head to their nearest frontier cell. Agents move along shortest known
    paths (A*).
    """

    name = "hungarian"

    def targets(self, world, dist, frontier):
        target = np.full((world.num_mazes, world.num_agents), -1, dtype=np.int64)
        for b in np.flatnonzero(~world.done):
            cells = np.flatnonzero(frontier[b])
            agents = np.flatnonzero(world.active[b])
            if cells.size == 0 or agents.size == 0:
                continue
            cost = dist[b][agents][:, cells].astype(np.int64)
            cost[cost < 0] = _FAR
            rows, cols = linear_sum_assignment(cost)
            target[b, agents[rows]] = cells[cols]
            unmatched = np.setdiff1d(np.arange(agents.size), rows)
            target[b, agents[unmatched]] = cells[cost[unmatched].argmin(1)]
        return target


__all__ = ["NearestFrontierExplorer", "MinPosExplorer", "HungarianExplorer"]

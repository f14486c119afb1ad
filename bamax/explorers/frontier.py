"""Frontier baselines stronger than the paper's: nearest-frontier, MinPos and Hungarian.

All three work on the **shared** known graph (explored cells and their open sides);
a *frontier cell* is an unexplored cell behind a known open side
(:func:`bamax.search.bfs.frontier_mask`). Every agent always has a frontier target while
any is reachable, so each of them explores the whole (reachable) maze. Moves toward a
target follow shortest known paths (:mod:`bamax.search.bfs`); cells of failed agents are
walls. After the moves are chosen, the give-way rule (:func:`bamax.explorers.give_way.give_way`)
breaks head-on blocks and moves idle agents out of the way.

Ties are broken by ``tie_keys`` draws (per-maze streams), so every method is
deterministic and a maze alone behaves as inside a batch.

All three also play whole episodes in compiled code (``run_until``,
:mod:`bamax.explorers.frontier_episodes`), which :func:`bamax.runner.run_world` uses;
``tests/test_frontier_episodes.py`` holds the results equal to step-by-step play (``act``,
where ``hungarian`` calls SciPy's matching; its compiled episodes use the port
:mod:`bamax.search.lsap`, which returns the same pairs).
"""

from __future__ import annotations

import numpy as np

from bamax.core.rng import splitmix64
from bamax.explorers import give_way
from bamax.explorers.assisted import AssistedExplorer, ConvoyRule, first_unexplored_policy
from bamax.explorers.base import Explorer
from bamax.explorers.frontier_episodes import HUNGARIAN, MINPOS, run_frontier_episodes
from bamax.maze.hexgrid import cube_coords
from bamax.search import astar, minpos
from bamax.search.candidates import assignment_candidates, match_targets
from bamax.world.lockstep import World


class NearestFrontierExplorer(AssistedExplorer):
    """``nearest-frontier``: BAMAX with the network taken out (the "no learning" ablation).

    :class:`~bamax.explorers.assisted.AssistedExplorer` with a fixed rule as the policy:
    an agent with an open side into an unexplored cell takes it - among several, the
    one with the largest seeded tie draw (standing in for the Q-network). Otherwise it
    takes backtrack assistance: the first move of a shortest path through the shared
    known graph to the nearest unexplored cell
    (:func:`bamax.search.bfs.nearest_unexplored_step`, ties by a seeded direction order
    at the agent's cell), which is the frontier-based exploration of Yamauchi (1997).
    The assisted explorer's stuck, give-way and convoy rules make it finish.
    """

    name = "nearest-frontier"
    compiled_code = "frontier_episodes"
    own_maps = True  # every rule reads the agent's own map (docs/conditions.md)

    def __init__(self, **options):
        super().__init__(first_unexplored_policy(), **options)


class _AssignmentExplorer(Explorer):
    """Targets from an assignment of frontier cells to agents, recomputed every step.

    Subclasses choose the targets from the known state (:meth:`targets`); the agents
    then move along shortest known paths (A*) and the give-way rule applies. Cells of
    failed agents are walls and never targets. The actions finally pass through
    :class:`~bamax.explorers.assisted.ConvoyRule`: a maze that explores nothing new for
    ``stall_limit`` steps runs in convoy mode until it does, which guarantees that every
    reachable cell gets explored (docs/guarantees.md).
    """

    def reset(self, world: World, keys: np.ndarray) -> None:
        super().reset(world, keys)
        self.jam = give_way.JamTracker((world.num_mazes, world.num_agents))
        self.convoy = ConvoyRule()
        self.convoy.reset(world)

    def update(self, world: World, info) -> None:
        self.jam.update(info.collided)
        self.convoy.update(world)

    own_maps = True

    def act(self, world: World) -> np.ndarray:
        failed = world.failed_cells()
        blocked = np.zeros((world.num_mazes, world.num_cells), dtype=bool) if failed is None else failed
        if world.known is None:
            target = self.targets(world, blocked)
        else:
            target = self._group_targets(world, blocked)
        target = np.where(world.active, target, -1)
        step = astar.path_step(world, target, blocked=blocked)  # on each agent's own map, if it has one
        return self.convoy.apply(world, give_way.give_way(world, step, self.keys, self.jam.jammed))

    def _group_targets(self, world: World, blocked: np.ndarray) -> np.ndarray:
        """A finite communication range: the assignment of each merge group on its own.

        The members of a group hold one map (they merged at the end of the last step), so each
        group is a maze of its own for :meth:`targets_of`: that map, only its members active. An
        agent alone is a group of one and plans on its own map.
        """
        assert world.known is not None
        labels = world.group_of
        b_of, i_of = np.nonzero(world.active)
        pairs = np.unique(np.stack([b_of, labels[b_of, i_of]], 1), axis=0)
        target = np.full((world.num_mazes, world.num_agents), -1, dtype=np.int64)
        if pairs.size == 0:
            return target
        mazes, roots = pairs[:, 0], pairs[:, 1]
        members = world.active[mazes] & (labels[mazes] == roots[:, None])
        chosen = self.targets_of(
            world,
            np.ascontiguousarray(world.open_sides[mazes]),
            np.ascontiguousarray(world.known[mazes, roots]),
            np.ascontiguousarray(world.pos[mazes]),
            members,
            np.ascontiguousarray(blocked[mazes]),
            self.keys[mazes],
        )
        g, i = np.nonzero(members)
        target[mazes[g], i] = chosen[g, i]
        return target

    def targets(self, world: World, blocked: np.ndarray) -> np.ndarray:
        """``(B, k)`` int64 target cell of each active agent (-1: none), on the shared map."""
        return self.targets_of(world, world.open_sides, world.explored, world.pos, world.active, blocked, self.keys)

    def targets_of(self, world, open_sides, explored, pos, active, blocked, keys) -> np.ndarray:
        """``(M, k)`` int64 target cell of each active agent (-1: none) of ``M`` mazes given by
        their arrays (the world's, or one per merge group); ``world`` gives the grid and step."""
        raise NotImplementedError


class MinPosExplorer(_AssignmentExplorer):
    """``minpos``: Bautin, Simonin & Charpillet (2012), MinPos.

    Every step each agent ``i`` picks the frontier cell ``f`` that minimises the
    number of other agents closer to ``f`` than ``i`` (known-graph path distance;
    an equally close agent of lower index counts as closer), ties by ``i``'s own
    distance, then by seeded tie draws; it moves along a shortest known path
    (A*). Agents thus spread over the frontier instead of all chasing the nearest
    cell.

    Speed (:func:`bamax.search.minpos.minpos_targets`): an agent next to a
    frontier cell that no lower-index agent is next to already has the best score
    (nobody ahead, distance 1), so it is decided without a search; distances are
    computed only in mazes where some agent is not so decided. The targets are the
    same as those of the full computation at every step.
    """

    name = "minpos"
    compiled_episodes = True
    compiled_code = "frontier_episodes"

    def run_until(self, world: World, stop: int) -> None:
        """Play every maze to its end or step ``stop`` in one kernel call (same moves as ``act``)."""
        run_frontier_episodes(world, stop, self.keys, MINPOS, self.jam, self.convoy)

    def targets_of(self, world, open_sides, explored, pos, active, blocked, keys):
        cube = cube_coords(world.rows, world.cols).astype(np.int64)
        return minpos.minpos_targets(
            world.nbr, cube, open_sides, explored, pos, active, blocked, splitmix64(keys), world.t
        )


class HungarianExplorer(_AssignmentExplorer):
    """``hungarian``: frontier cells assigned to agents by a minimum-cost matching.

    Every step, per maze, ``scipy.optimize.linear_sum_assignment`` matches the active
    agents to distinct frontier cells minimising the sum of known-graph path
    distances. Candidate columns (:func:`bamax.search.candidates.assignment_candidates`):
    with ``a`` active agents, the union of each agent's ``a`` nearest frontier cells
    (BFS order), in cell order; a pair whose distance that search did not reach costs
    ``2**30``. Some minimum-cost matching over *all* frontier cells uses only such
    candidates, so the matching found has the minimum total distance; among equal-cost
    optima, SciPy's deterministic solver on this candidate matrix decides (before the
    speed-up the columns were every frontier cell, which resolved such ties
    differently). With fewer candidate cells than agents (then every reachable
    frontier cell is a candidate) the unmatched agents head to their nearest one.
    Agents move along shortest known paths (A*).

    Speed: ``run_until`` plays whole episodes in compiled code
    (:func:`bamax.search.hungarian.hungarian_maze`: the same candidates from searches pruned
    by what the earlier steps learnt, matched by :func:`bamax.search.lsap.assign`, SciPy's
    algorithm ported), with the same moves as ``act``.
    """

    name = "hungarian"
    compiled_episodes = True
    compiled_code = "frontier_episodes"

    def run_until(self, world: World, stop: int) -> None:
        """Play every maze to its end or step ``stop`` in one kernel call (same moves as ``act``)."""
        run_frontier_episodes(world, stop, self.keys, HUNGARIAN, self.jam, self.convoy)

    def targets_of(self, world, open_sides, explored, pos, active, blocked, keys):
        candidates = assignment_candidates(world.nbr, open_sides, explored, pos, active, blocked)
        return match_targets(active, *candidates)


__all__ = ["NearestFrontierExplorer", "MinPosExplorer", "HungarianExplorer"]

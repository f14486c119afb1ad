"""Backtrack assistance for *any* policy, with a proof that exploration ends.

:class:`AssistedExplorer` wraps a pluggable **policy** - ``policy(world, deciding)``
returning ``(B, k)`` actions, any direction ``0..5`` (walls included) or ``STAY`` - in
the rules below. Whatever the policy does (random moves, always a wall, always back
into explored cells, an untrained network), every cell the surviving agents can reach
gets explored, within the bound proved at the end. ``nearest-frontier`` is this
explorer with a fixed rule as the policy; the frontier baselines (``minpos``,
``hungarian``) and ``bamax`` carry the same last-resort rule (:class:`ConvoyRule`).
docs/guarantees.md restates all of it.

The rules, applied every step to every active agent (not failed, maze not finished)
----------------------------------------------------------------------------------
1. **Policy turn.** The agent has an open side onto an unexplored cell (sides of its
   own cell are always known) and is not *assisted*: the policy picks its move.
2. **Stuck rule (patience).** ``idle[b, i]`` counts the agent's *idle* policy turns
   since it last entered a new cell (a cell nobody had explored): turns where the
   policy chose anything but an open side onto an unexplored cell (a wall, an explored
   cell, ``STAY``). A turn on an open unexplored side is never idle: the agent enters
   a new cell, or an agent acting before it entered that cell in the same step. When
   ``idle`` reaches ``patience`` the agent becomes *assisted*; entering a new cell
   resets it to 0, which ends the assistance.
3. **Backtrack assistance.** An agent with no open unexplored neighbour, or an assisted
   one, takes the first move of a shortest path over the shared known graph to the
   nearest unexplored cell (:func:`bamax.search.bfs.nearest_unexplored_step`); the cells
   of failed agents are walls for this search.
4. **Give way** (:func:`bamax.explorers.give_way.give_way` with a :class:`~bamax.explorers.give_way.JamTracker`):
   idle agents on a wanted cell step aside, a cycle of agents wanting each other's
   cells (two face to face in a corridor) is broken by one member stepping aside,
   agents blocked ``JAM_STEPS`` steps running step aside. This removes the everyday
   blocks cheaply but proves nothing by itself (agents may swap targets forever).
5. **Convoy rule** (:class:`ConvoyRule`, the guarantee). ``stall[b]`` counts the steps
   since maze ``b`` last explored a new cell. When it reaches ``stall_limit`` the maze
   runs in *convoy mode*: the lowest-index active agent that can reach an unexplored
   cell is the leader, ``P`` a shortest known path from its cell to the nearest
   unexplored cell avoiding failed agents (:func:`bamax.search.bfs.nearest_unexplored_path`).
   Every active agent standing on ``P`` moves one cell forward along ``P``; every other
   agent stays. The path is kept until the maze explores a new cell (convoy mode ends,
   ``stall`` restarts from 0) or an agent fails (the path is planned again).

Why it terminates, and what it costs
------------------------------------
*Convoy steps always progress.* All cells of ``P`` but the last are explored and free
of failed agents; the last is unexplored, so nobody stands on it (standing on a cell
explores it). Let ``f`` be the agent farthest along ``P``. The cell after it on ``P``
is free: no agent on ``P`` is ahead of ``f``, agents off ``P`` stay off ``P``, and no
failed agent is on ``P``. So ``f``'s move succeeds whatever the index order, and the
farthest position along ``P`` grows by one every convoy step; after at most
``len(P) - 1 <= E`` steps (``E`` explored cells) an agent enters the unexplored end of
``P``. (An agent failing during the convoy only forces a new plan, at most once per
agent.)

*A convoy can always be formed while reachable cells remain.* If a surviving agent
``s`` can reach an unexplored cell ``u`` in the true maze avoiding failed agents
(what :class:`~bamax.world.World` calls reachable), the first unexplored cell on such a
path is adjacent, through a known open side, to explored cells joined to ``s``: the
known-graph search from ``s`` finds it.

*Bound.* Between two consecutive newly explored cells a maze spends at most
``stall_limit`` steps before the convoy and ``E <= N - 1`` convoy steps, so an episode
with ``U`` initially unexplored reachable cells and ``F`` agent failures ends within

    ``T <= U * (stall_limit + N - 1) + F * (N - 1)``   (``N`` = cells)

steps, for any policy and any positions of the other agents. With the defaults
(``stall_limit = 2 * (rows + cols) + k``) that is ``O(N^2)``: a worst-case certificate,
not the typical cost. The typical cost of rules 1-3 is what the patience bounds: a
policy wastes at most ``patience`` of an agent's turns per new cell before the
planner takes it there (``patience + d`` steps for a cell at known distance ``d``),
and an agent whose policy enters a new cell every turn is never overridden.
benchmarks/stress.py measures both on random and adversarial policies.

Policies shipped here (the stress test's adversaries): :func:`random_policy` (any of
the six directions, walls included), :func:`worst_policy` (back into explored cells,
else a wall), :func:`wall_policy` (always a wall, else toward an explored cell) and
:func:`first_unexplored_policy` (nearest-frontier's fixed rule).

Compiled episodes: a policy with a ``compiled_rule`` (the first-unexplored rule, the
pocket rule) in the default configuration (nearest assistance, no claims, default
patience and stall limit) plays whole episodes in one kernel call
(:meth:`AssistedExplorer.run_until`, :mod:`bamax.explorers.frontier_episodes`); so does a
policy with a ``compiled_scorer`` (``bamax``'s move scorer, the pocket rule, the seeded
random preference) with claims and assigned assistance, default patience and stall limit
(``bamax``, ``pocket-assigned``, ``random-assigned``:
:mod:`bamax.explorers.assigned_episodes`). Both give the same results as ``act`` step by
step (``tests/test_frontier_episodes.py``, ``tests/test_assigned_episodes.py``); every
other configuration (the paper's network, the adversaries, other patience) runs step by
step. With a finite communication range every rule reads the agent's own map (searches,
``open_unexplored_sides``, the convoy), claims bind only the claimer's merge group and the
assigned assistance matches each group on its own map; such worlds always play step by step.
The training hooks of the claimed explorers (``override``, ``recorder``: forced
moves and recorded decisions, :func:`bamax.explorers.learned.assigned_explorer`) act the
same on both paths.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

import numpy as np

from bamax.core.rng import tie_keys
from bamax.explorers import give_way
from bamax.explorers.assigned_episodes import RANDOM_RULE, Recorder, Scorer, rule_scorer, run_assigned_episodes
from bamax.explorers.base import Explorer
from bamax.explorers.frontier_episodes import FIRST_UNEXPLORED, NO_PATH, POLICY_STREAM, run_frontier_episodes
from bamax.search import astar, bfs
from bamax.search.candidates import assisted_candidates, match_targets
from bamax.world.lockstep import STAY, World

#: ``policy(world, deciding) -> (B, k) actions``; ``deciding`` is ``(B, k)`` bool.
Policy = Callable[[World, np.ndarray], np.ndarray]

#: Policy turns without a new cell before backtrack assistance takes over (rule 2).
PATIENCE = 2


def default_stall_limit(world: World) -> int:
    """Steps a maze may go without a new cell before the convoy rule (rule 5).

    Longer than any ordinary backtrack trip of the frontier methods on the project's
    mazes (measured in benchmarks/stress.py), so the convoy is a last resort only.
    """
    return 2 * (world.rows + world.cols) + world.num_agents


# -- rule 5: the convoy ----------------------------------------------------------------
class ConvoyRule:
    """The last-resort rule that makes exploration end (module docstring, rule 5).

    ``reset`` with the world, ``apply`` to the chosen actions each step (overrides the
    actions of stalled mazes), ``update`` after the step.
    """

    def __init__(self, stall_limit: int | None = None):
        self.stall_limit = stall_limit

    def reset(self, world: World) -> None:
        self.limit = default_stall_limit(world) if self.stall_limit is None else int(self.stall_limit)
        self.stall = np.zeros(world.num_mazes, dtype=np.int64)
        self.last_count = self._progress_count(world)
        # each maze's convoy path, path[b, :path_len[b]] (NO_PATH: none planned); arrays, so
        # that compiled episodes (frontier_episodes) carry the plan on where this left it
        self.path = np.zeros((world.num_mazes, world.num_cells), dtype=np.int64)
        self.path_len = np.full(world.num_mazes, NO_PATH, dtype=np.int64)
        self.failed_seen = world.failed.sum(1)
        self.maze_convoy_steps = np.zeros(world.num_mazes, dtype=np.int64)

    @property
    def convoy_steps(self) -> int:
        """How many maze-steps ran in convoy mode (for reports)."""
        return int(self.maze_convoy_steps.sum())

    def apply(self, world: World, actions: np.ndarray) -> np.ndarray:
        stalled = np.flatnonzero((self.stall >= self.limit) & ~world.done)
        if stalled.size == 0:
            return actions
        actions = np.array(actions, dtype=np.int64)
        blocked = world.failed_cells()
        for b in stalled:
            actions[b] = self._convoy_moves(world, int(b), None if blocked is None else blocked[b])
            self.maze_convoy_steps[b] += 1
        return actions

    def _convoy_moves(self, world: World, b: int, blocked) -> np.ndarray:
        if self.path_len[b] == NO_PATH or world.failed[b].sum() != self.failed_seen[b]:
            planned = self._plan(world, b, blocked)
            self.path[b, : planned.size] = planned
            self.path_len[b] = planned.size
            self.failed_seen[b] = world.failed[b].sum()
        path = self.path[b, : self.path_len[b]]
        moves = np.full(world.num_agents, STAY, dtype=np.int64)
        index = {int(c): j for j, c in enumerate(path[:-1])}
        for i in np.flatnonzero(world.active[b]):
            j = index.get(int(world.pos[b, i]))
            if j is not None:
                moves[i] = planner_direction(world, path[j], path[j + 1])
        return moves

    @staticmethod
    def _progress_count(world: World) -> np.ndarray:
        """``(B,)`` what progress is measured in: explored cells, or with a finite communication
        range the cells of all the agents' own maps together (a map that grows is progress)."""
        if world.known is None:
            return world.explored_count.copy()
        return world.known.sum((1, 2))

    @staticmethod
    def _plan(world: World, b: int, blocked) -> np.ndarray:
        """The convoy path: the lowest-index active agent's shortest path to the nearest cell
        unexplored in its map. With own maps (a finite range) a plan that avoids the other
        agents' cells is tried first, for every agent in turn: a cell another agent stands on
        can be unexplored in this agent's map (they never met), and a path onto it stalls
        for good when that agent cannot move on (a dead end: two agents that never talk, each
        wanting the other's cell). The plain plan follows (others pushed along the path)."""
        for around_others in (True, False) if world.known is not None else (False,):
            for i in np.flatnonzero(world.active[b]):
                own = None if world.known is None else world.known[b, i]  # a finite range: its own map
                avoid = _and_other_agents(world, b, int(i), blocked) if around_others else blocked
                path = bfs.nearest_unexplored_path(world, b, int(i), avoid, own)
                if path.size:
                    return path
        return np.zeros(0, dtype=np.int64)

    def update(self, world: World) -> None:
        count = self._progress_count(world)
        progress = count > self.last_count
        self.stall = np.where(progress, 0, self.stall + 1)
        self.last_count = count
        self.path_len[progress] = NO_PATH


def _and_other_agents(world: World, b: int, agent: int, blocked) -> np.ndarray:
    """``(N,)``: ``blocked`` (or nothing) and the cells of maze ``b``'s agents other than ``agent``."""
    cells = np.zeros(world.num_cells, dtype=bool) if blocked is None else np.array(blocked, dtype=bool)
    cells[np.delete(world.pos[b], agent)] = True
    return cells


def claimed_choices(world: World, scores: np.ndarray, deciding: np.ndarray):
    """Rule 1 with claims: agents choose in index order, never a cell an earlier agent just chose.

    ``scores`` ``(B, k, 6)``: the policy's preference (higher first). Each deciding agent
    takes its best open unexplored side whose cell no lower-index agent chose this step
    (it would only collide there); an agent whose every such cell is claimed is no longer
    deciding this step and gets backtrack assistance instead. Returns ``(actions, deciding)``.

    With a finite communication range a claim binds only the claimer's merge group (the
    agents that can talk to it, ``World.group_of``): each group keeps its own claimed cells.
    """
    b_count, k = deciding.shape
    rows = np.arange(b_count)
    options = world.open_unexplored_sides() & deciding[..., None]
    cells = np.maximum(world.nbr[world.pos], 0)  # (B, k, 6); off-grid sides are never options
    # one set of claimed cells per maze (shared map) or per merge group, named by its root
    group = np.zeros((b_count, k), dtype=np.int64) if world.known is None else np.maximum(world.group_of, 0)
    claimed = np.zeros((b_count, k if world.known is not None else 1, world.num_cells), dtype=bool)
    actions = np.full((b_count, k), STAY, dtype=np.int64)
    still = deciding.copy()
    for i in range(k):
        mine = claimed[rows, group[:, i]]  # (B, N): the cells claimed in agent i's group
        free = options[:, i] & ~mine[rows[:, None], cells[:, i]]
        choose = free.any(-1)
        best = np.where(free, scores[:, i], -np.inf).argmax(-1)
        actions[choose, i] = best[choose]
        claimed[rows[choose], group[choose, i], cells[rows[choose], i, best[choose]]] = True
        still[:, i] &= choose
    return actions, still


# -- rule 3: backtrack assistance -------------------------------------------------------
def nearest_assistance(world: World, assisted: np.ndarray, deciding: np.ndarray, keys) -> np.ndarray:
    """The paper's assistance: each assisted agent heads for its own nearest unexplored cell."""
    return bfs.nearest_unexplored_step(world, assisted, keys=keys, blocked=world.failed_cells())


#: Extra cost (steps) of a frontier cell next to a deciding agent, which will likely take it.
RESERVED_COST = 5


def assigned_targets(world: World, assisted: np.ndarray, deciding: np.ndarray) -> np.ndarray:
    """``(B, k)`` frontier cell of each assisted agent by a minimum-cost matching (-1: none).

    Per maze, the assisted agents are matched to distinct frontier cells by
    ``scipy.optimize.linear_sum_assignment`` on known-graph path distances, plus
    :data:`RESERVED_COST` for a cell behind an open side of a *deciding* agent (the
    agent next to it will most likely take it); only the cells that can be in an
    optimal matching are columns (:func:`bamax.search.candidates.assisted_candidates`).
    With fewer frontier cells than assisted agents, the unmatched ones head to their
    cheapest cell. With a finite communication range the same is done per merge group
    (:func:`_group_assigned_targets`).
    """
    failed = world.failed_cells()
    blocked = np.zeros((world.num_mazes, world.num_cells), dtype=bool) if failed is None else failed
    if world.known is not None:
        return _group_assigned_targets(world, assisted, deciding, blocked)
    reserved = _reserved_cells(world, deciding, np.arange(world.num_mazes))
    return _matched(world.nbr, world.open_sides, world.explored, world.pos, assisted, blocked, reserved)


def _reserved_cells(world: World, deciding: np.ndarray, maze_of: np.ndarray) -> np.ndarray:
    """``(M, N)``: the cells behind the open unexplored sides of the ``deciding`` ``(M, k)`` agents
    of rows ``maze_of`` ``(M,)`` of the world (each agent's sides on its own map)."""
    reserved = np.zeros((maze_of.size, world.num_cells), dtype=bool)
    g, i, d = np.nonzero(world.open_unexplored_sides()[maze_of] & deciding[..., None])
    reserved[g, world.nbr[world.pos[maze_of[g], i], d]] = True
    return reserved


def _matched(nbr, open_sides, explored, pos, assisted, blocked, reserved) -> np.ndarray:
    """``(M, k)`` the matching of :func:`assigned_targets` on ``M`` maps given by their arrays."""
    candidates: tuple[np.ndarray, np.ndarray, np.ndarray] = assisted_candidates(
        nbr, open_sides, explored, pos, assisted, blocked, reserved, RESERVED_COST
    )

    def full_costs(b: int, agents: np.ndarray):
        return _full_costs(nbr, open_sides[b], explored[b], pos[b, agents], blocked[b], reserved[b])

    return match_targets(assisted, *candidates, full_costs=full_costs)


def _group_assigned_targets(world: World, assisted: np.ndarray, deciding: np.ndarray, blocked: np.ndarray):
    """A finite communication range: the matching of each merge group with an assisted member
    on its own, on the group's (merged) map, among its members only (the deciding members'
    cells are the reserved ones); an agent alone is matched alone on its own map."""
    assert world.known is not None
    labels = world.group_of.astype(np.int64)
    target = np.full(assisted.shape, -1, dtype=np.int64)
    b_of, i_of = np.nonzero(assisted)
    if b_of.size == 0:
        return target
    pairs = np.unique(np.stack([b_of, labels[b_of, i_of]], 1), axis=0)
    mazes, roots = pairs[:, 0], pairs[:, 1]
    members = labels[mazes] == roots[:, None]
    chosen = _matched(
        world.nbr,
        np.ascontiguousarray(world.open_sides[mazes]),
        np.ascontiguousarray(world.known[mazes, roots]),
        np.ascontiguousarray(world.pos[mazes]),
        assisted[mazes] & members,
        np.ascontiguousarray(blocked[mazes]),
        _reserved_cells(world, deciding[mazes] & members, mazes),
    )
    g, i = np.nonzero(assisted[mazes] & members)
    target[mazes[g], i] = chosen[g, i]
    return target


def _full_costs(nbr, open_sides, explored, sources, blocked, reserved):
    """Every frontier cell of one map and the costs of agents at ``sources`` to it (the slow path)."""
    from bamax.search.frontier import FAR

    cells = np.flatnonzero(bfs.map_frontier(nbr, open_sides[None], explored[None])[0] & ~blocked)
    dist = bfs.map_distances(nbr, open_sides, explored, sources, blocked)[:, cells].astype(np.int64)
    return cells, np.where(dist < 0, FAR, dist) + RESERVED_COST * reserved[cells]


def assigned_assistance(world: World, assisted: np.ndarray, deciding: np.ndarray, keys) -> np.ndarray:
    """Coordinated assistance: assisted agents go to *assigned* frontier cells (:func:`assigned_targets`)."""
    target = assigned_targets(world, assisted, deciding)
    return astar.path_step(world, target, blocked=world.failed_cells())


#: Backtrack assistance kinds: ``nearest`` (the paper's) and ``assigned`` (coordinated).
ASSISTANCE = {"nearest": nearest_assistance, "assigned": assigned_assistance}


def _onto_unexplored(world: World, actions: np.ndarray) -> np.ndarray:
    """``(B, k)``: the action is an open side of the agent's cell onto an unexplored cell."""
    sides = world.open_unexplored_sides()
    chosen = np.take_along_axis(sides, np.clip(actions, 0, 5)[..., None], -1)[..., 0]
    return chosen & (actions >= 0)


def planner_direction(world: World, here: int, there: int) -> int:
    """Direction from cell ``here`` to its neighbour ``there``."""
    return int(np.flatnonzero(world.nbr[here] == there)[0])


# -- the explorer ----------------------------------------------------------------------
class AssistedExplorer(Explorer):
    """A policy with backtrack assistance, the stuck rule, give-way and the convoy rule.

    ``policy`` may also be an object with ``reset(world, keys)`` (called on each reset,
    e.g. to keep the tie-break keys) and ``__call__(world, deciding)``.
    """

    name = "assisted"

    def __init__(
        self,
        policy: Policy | None = None,
        patience: int = PATIENCE,
        stall_limit: int | None = None,
        name: str | None = None,
        assistance: str = "nearest",
        claims: bool = False,
    ):
        if patience < 1:
            raise ValueError(f"patience must be at least 1, got {patience}")
        if assistance not in ASSISTANCE:
            raise ValueError(f"unknown assistance {assistance!r}; choose from: {', '.join(ASSISTANCE)}")
        self.policy = policy if policy is not None else first_unexplored_policy()
        self.assistance = ASSISTANCE[assistance]
        if claims and not hasattr(self.policy, "scores"):
            raise ValueError("claims need a policy with scores(world, deciding)")
        self.claims = claims
        self.patience = int(patience)
        self.convoy = ConvoyRule(stall_limit)
        if name is not None:
            self.name = name
        #: Training hooks (claims only; :func:`bamax.explorers.learned.assigned_explorer`):
        #: ``(B, 3)`` rows ``(step, agent, move)`` of forced moves, and a decision recorder.
        self.override: np.ndarray | None = None
        self.recorder: Recorder | None = None

    def reset(self, world: World, keys: np.ndarray) -> None:
        super().reset(world, keys)
        shape = (world.num_mazes, world.num_agents)
        self.jam = give_way.JamTracker(shape)
        self.idle = np.zeros(shape, dtype=np.int64)
        self.idle_turn = np.zeros(shape, dtype=bool)
        self.convoy.reset(world)
        if hasattr(self.policy, "reset"):
            self.policy.reset(world, self.keys)

    def act(self, world: World) -> np.ndarray:
        active = world.active
        deciding = active & world.open_unexplored_sides().any(-1) & (self.idle < self.patience)
        actions = np.full(deciding.shape, STAY, dtype=np.int64)
        if deciding.any() and self.claims:
            # claims need a policy with scores (checked in __init__)
            scores = _overridden(world, cast(Any, self.policy).scores(world, deciding), deciding, self.override)
            before = deciding
            actions, deciding = claimed_choices(world, scores, deciding)
            if self.recorder is not None:
                _record_decisions(world, before, actions, self.recorder)
        elif deciding.any():
            chosen = np.asarray(self.policy(world, deciding), dtype=np.int64).reshape(deciding.shape)
            actions = np.where(deciding, chosen, actions)
        assisted = active & ~deciding
        if assisted.any():
            actions = np.where(assisted, self.assistance(world, assisted, deciding, self.keys), actions)
        # a turn spent on an open side onto an unexplored cell is never idle: the agent
        # enters a new cell, or another agent entered it first this step (team progress)
        self.idle_turn = deciding & ~_onto_unexplored(world, actions)
        actions = give_way.give_way(world, actions, self.keys, self.jam.jammed)
        return self.convoy.apply(world, actions)

    def update(self, world: World, info) -> None:
        self.jam.update(info.collided)
        self.idle = np.where(info.new_cell, 0, self.idle + self.idle_turn)
        self.convoy.update(world)

    @property
    def compiled_episodes(self) -> bool:  # type: ignore[override]  # read-only: computed from the configuration
        """Whether :meth:`run_until` can play this configuration (default patience and stall
        limit): a policy with a compiled rule (``compiled_rule``), nearest assistance and no
        claims (:mod:`bamax.explorers.frontier_episodes`), or a policy with a compiled scorer
        (``compiled_scorer``), claims and assigned assistance
        (:mod:`bamax.explorers.assigned_episodes`)."""
        return self._compiled_rule() is not None or self._compiled_scorer() is not None

    def _default_limits(self) -> bool:
        return self.patience == PATIENCE and self.convoy.stall_limit is None

    def _compiled_rule(self) -> int | None:
        default = self.assistance is nearest_assistance and not self.claims and self._default_limits()
        return getattr(self.policy, "compiled_rule", None) if default else None

    def _compiled_scorer(self) -> Scorer | None:
        default = self.assistance is assigned_assistance and self.claims and self._default_limits()
        return getattr(self.policy, "compiled_scorer", None) if default else None

    def run_until(self, world: World, stop: int) -> None:
        """Play every maze to its end or step ``stop`` in one kernel call (same moves as ``act``)."""
        scorer = self._compiled_scorer()
        if scorer is not None:
            run_assigned_episodes(
                world, stop, self.keys, scorer, self.jam, self.convoy, self.idle, self.patience, self.override,
                self.recorder,
            )  # fmt: skip
            return
        rule = self._compiled_rule()
        if rule is None:
            raise TypeError(f"{self.name}: this configuration has no compiled episode (compiled_episodes)")
        run_frontier_episodes(world, stop, self.keys, rule, self.jam, self.convoy, self.idle, self.patience)


def _overridden(world: World, scores: np.ndarray, deciding: np.ndarray, override: np.ndarray | None) -> np.ndarray:
    """``scores`` with each maze's forced move (``override`` rows ``(step, agent, move)``) scored
    +inf at its step when that agent is deciding (as the training loop's ``OverridePolicy``)."""
    if override is None:
        return scores
    scores = np.array(scores, dtype=np.float64)
    step, agent, move = override[:, 0], override[:, 1], override[:, 2]
    rows = np.arange(world.num_mazes)
    hit = (step == world.t) & (agent >= 0) & (agent < world.num_agents) & (move >= 0) & (move < 6)
    hit[hit] &= deciding[rows[hit], agent[hit]]
    scores[rows[hit], agent[hit], move[hit]] = np.inf
    return scores


def _record_decisions(world: World, deciding: np.ndarray, actions: np.ndarray, recorder: Recorder) -> None:
    """Record the decisions with two or more open unexplored sides free of lower-index agents'
    claims (``RecordingPolicy.record`` without its subsampling)."""
    from bamax.features.moves import NUM_FEATURES, move_features

    cells = world.nbr[world.pos]  # (B, k, 6)
    chosen = np.where(actions >= 0, np.take_along_axis(cells, np.maximum(actions, 0)[..., None], -1)[..., 0], -1)
    earlier = np.tril(np.ones((world.num_agents, world.num_agents), dtype=bool), -1)  # [i, j]: j < i
    claimed = (cells[:, :, :, None] == chosen[:, None, None, :]) & earlier[None, :, None, :]
    options = world.open_unexplored_sides() & ~claimed.any(-1)
    which = deciding & (options.sum(-1) >= 2)
    if which.any():
        b, i = np.nonzero(which)
        if world.known is None:
            features = move_features(world, which)
        else:  # a finite communication range: each agent's features on its own map
            features = np.zeros((b.size, 6, NUM_FEATURES), dtype=np.float32)
            for view, only in own_views(world, which):
                features[np.flatnonzero(only[b, i])] = move_features(view, only)
        recorder.add(b, world.t, i, options[b, i], features)


def own_views(world: World, which: np.ndarray):
    """``(view, which)`` pairs that make a shared-map computation read each agent's own map.

    With the shared map (``comm_range`` inf): the world itself and ``which``, once. With a
    finite communication range: per agent ``i``, the world as ``i`` sees it
    (``World.as_seen_by``: ``explored`` is its own map, so the known sides are those of the
    cells it knows) and ``which`` restricted to agent ``i``; agents without a decision are skipped.
    """
    if getattr(world, "known", None) is None:
        yield world, which
        return
    for i in np.flatnonzero(which.any(0)):
        only = np.zeros_like(which)
        only[:, i] = which[:, i]
        yield world.as_seen_by(int(i)), only


# -- policies --------------------------------------------------------------------------
class _SeededPolicy:
    """A policy that breaks ties with the explorer's per-maze streams."""

    #: The rule's number in compiled episodes (:mod:`bamax.explorers.frontier_episodes`);
    #: None: the policy runs in Python only. A subclass changing the rule must reset it.
    compiled_rule: int | None = None
    #: The policy's ``scores`` in compiled episodes with claims (:mod:`bamax.explorers.assigned_episodes`).
    compiled_scorer: Scorer | None = None

    def reset(self, world: World, keys: np.ndarray) -> None:
        self.keys = keys

    def draws(self, world: World) -> np.ndarray:
        # a stream apart from the explorer's own tie draws (step offset by 2**40)
        return tie_keys(self.keys, world.t + POLICY_STREAM, (world.num_agents, 6))


def _pick(draws: np.ndarray, allowed: np.ndarray, fallback: np.ndarray | None = None) -> np.ndarray:
    """Per agent, the allowed direction with the largest draw (``fallback`` where none)."""
    score = np.where(allowed, (draws >> np.uint64(1)) + np.uint64(1), np.uint64(0))
    best = score.argmax(-1)
    if fallback is None:
        return best
    return np.where(allowed.any(-1), best, fallback)


class first_unexplored_policy(_SeededPolicy):
    """nearest-frontier's fixed rule: the open unexplored side with the largest tie draw
    of ``tie_keys(keys, t, (k, 6))`` (the explorer's own stream, as before the rules)."""

    compiled_rule = FIRST_UNEXPLORED
    #: ``random-assigned``'s scorer in compiled episodes (its ``scores``).
    compiled_scorer = rule_scorer(RANDOM_RULE)

    def draws(self, world: World) -> np.ndarray:
        return tie_keys(self.keys, world.t, (world.num_agents, 6))

    def __call__(self, world: World, deciding: np.ndarray) -> np.ndarray:
        unexplored = world.open_unexplored_sides()
        return _pick(self.draws(world), unexplored, np.full(deciding.shape, STAY))

    def scores(self, world: World, deciding: np.ndarray) -> np.ndarray:
        """``(B, k, 6)`` float: the tie draws (a seeded random preference)."""
        return (self.draws(world) >> np.uint64(11)).astype(np.float64)


class random_policy(_SeededPolicy):
    """Any of the six directions, uniformly - walls and other agents included."""

    def __call__(self, world: World, deciding: np.ndarray) -> np.ndarray:
        return (self.draws(world)[..., 0] % np.uint64(6)).astype(np.int64)


class worst_policy(_SeededPolicy):
    """The worst legal move: back into an explored cell (occupied or not), else a wall."""

    def __call__(self, world: World, deciding: np.ndarray) -> np.ndarray:
        rows = np.arange(world.num_mazes)[:, None]
        sides = world.own_open_sides()
        nbr = world.nbr[world.pos]
        explored = sides & world.explored[rows[..., None], np.maximum(nbr, 0)]
        return _pick(self.draws(world), explored, _pick(self.draws(world), ~sides))


class wall_policy(_SeededPolicy):
    """Always a wall (a side that is closed); a cell open all round: an explored cell."""

    def __call__(self, world: World, deciding: np.ndarray) -> np.ndarray:
        rows = np.arange(world.num_mazes)[:, None]
        sides = world.own_open_sides()
        nbr = world.nbr[world.pos]
        explored = sides & world.explored[rows[..., None], np.maximum(nbr, 0)]
        return _pick(self.draws(world), ~sides, _pick(self.draws(world), explored))


POLICIES: dict[str, Callable[[], Policy]] = {
    "random": random_policy,
    "worst": worst_policy,
    "wall": wall_policy,
    "first-unexplored": first_unexplored_policy,
}


def adversarial_explorer(kind: str, **options) -> AssistedExplorer:
    """``AssistedExplorer`` with the named policy of :data:`POLICIES`, named ``assisted-KIND``."""
    return AssistedExplorer(POLICIES[kind](), name=f"assisted-{kind}", **options)


__all__ = [
    "AssistedExplorer",
    "ConvoyRule",
    "PATIENCE",
    "POLICIES",
    "adversarial_explorer",
    "default_stall_limit",
]

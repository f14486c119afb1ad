"""The paper's four baselines (SPEC section 5): DFS, BFS and their collaborative versions.

Each explorer keeps its per-agent state in arrays with leading ``(B, k)`` axes.
``act`` decides for every agent of every maze in one numba kernel call per step;
``run_until`` (what :func:`bamax.runner.run_world` uses) plays whole episodes in one
kernel call - each maze's decisions and the world's move loop
(:func:`bamax.world.lockstep.step_maze`) alternate in compiled code, with the very same
results as ``act`` + ``World.step`` step by step (a test holds it).

What an agent knows
    ``dfs`` / ``bfs`` agents use their **private** map: the cells they stood on
    themselves (``world.visited[:, i]``) and the sides of those cells. ``collab-*``
    agents use the **shared** map (``world.explored``, ``world.known_open``). All
    agents see where the other agents stand (``world.occupied``) - a move into an
    agent's cell would be a collision anyway.

Ties
    A choice among several cells (which unexplored neighbour a DFS enters, in which
    order a BFS enqueues a cell's neighbours, where a yielding agent steps) takes
    the candidate with the largest draw of ``tie_keys(keys, world.t, (k, 6))``,
    indexed by direction: per-maze streams, so a maze alone or inside a batch of 100
    makes the same choices.

Collisions and the give-way rule (this project's, the paper is silent)
    A move that fails (the target cell is held by another agent) is simply retried
    next step and counted as a collision by the world. To keep the baselines from
    blocking each other forever, after all agents of a maze have chosen:

    1. *Idle blocker*: an agent that is finished (or waiting) and stands on the
       cell another agent wants to enter steps aside.
    2. *Cycle*: agents whose wanted cells form a cycle (two agents facing each
       other in a corridor, three in a triangle of cells) - the highest-index agent
       of the cycle that can steps aside; the others keep their moves.
    3. *Jam*: an agent whose moves failed ``give_way.JAM_STEPS`` (3) steps running
       and whose wanted cell is held steps aside as well (a cycle walled in by
       other agents cannot step aside itself; the side-steps around it free a cell).

    4. *Long blocks*: in tree corridors there may be no side cell at all (one agent in a
       dead end, another wanting into it, more lined up behind). A DFS agent that has made
       no progress for :data:`DFS_RETREAT_STEPS` turns backtracks instead of waiting for an
       occupied cell; a BFS agent that has got no closer to its target for
       :data:`BFS_DEFER_STEPS` turns puts the target at the back of its queue. Both are
       longer than any block on the paper's mazes: their records are the same as without.

    "Stepping aside" means moving through an open side of one's own cell (always
    known) into a cell that is neither occupied nor wanted by another agent this
    step, the choice by tie draws; if there is none the agent keeps its move.
    A DFS agent that steps aside *pushes* the new cell on its stack, so it later
    walks back along the stack and no branch of its search is lost; a BFS agent
    simply re-plans its travel leg. Each step aside lets another agent move, and
    each agent's search is finite, so the rule removes these deadlocks without
    changing what a search visits.

Failed agents (issue 5) are permanent obstacles: their cells are never targets and
BFS travel avoids them. The classical baselines promise nothing more under failures
(a DFS whose stack runs through a failed agent waits there); full coverage under
failures is the job of the backtrack-assisted methods.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from bamax.core.rng import splitmix64, tie_draw, tie_keys
from bamax.explorers.base import Explorer
from bamax.explorers.give_way import JAM_STEPS, JamTracker, _anyone_blocked, _give_way
from bamax.maze.hexgrid import cube_coords
from bamax.search.astar import _astar_path, _direction, astar_scratch
from bamax.search.bfs import known_rows
from bamax.world.lockstep import STAY, StepInfo, World, end_step, maze_views, run_compiled, step_kernel, step_maze

# DFS move kinds, remembered between ``act`` and the next ``act``.
_NONE, _PUSH, _POP, _ASIDE = 0, 1, 2, 3  # _ASIDE: a give-way step, pushed like _PUSH


# -- shared pieces of the whole-episode kernels ---------------------------------------------
@step_kernel
def _draws_into(mixed_key, t, draws_b):
    """``tie_keys(keys, t, (k, 6))[b]`` for one maze (``mixed_key = splitmix64(keys[b])``)."""
    k = draws_b.shape[0]
    for i in range(k):
        for d in range(6):
            draws_b[i, d] = tie_draw(mixed_key, t, k * 6, i * 6 + d)


@step_kernel
def _agents_now(failed_b, streak_b, active_b, jammed_b):
    """Who acts (a running maze: every agent not failed; no agent fails inside a kernel call)
    and who is jammed (``JamTracker``)."""
    for i in range(failed_b.shape[0]):
        active_b[i] = not failed_b[i]
        jammed_b[i] = streak_b[i] >= JAM_STEPS


@step_kernel
def _count_jams(collided_b, streak_b, jammed_b):
    """``JamTracker.update`` for one maze."""
    for i in range(collided_b.shape[0]):
        streak_b[i] = streak_b[i] + 1 if collided_b[i] else 0
        jammed_b[i] = streak_b[i] >= JAM_STEPS


@step_kernel
def _best_of(draws_b, i, allowed):
    """``_best_direction(draws_b[i], allowed)`` without taking a view (no reference counting)."""
    best, best_d = np.uint64(0), -1
    for d in range(6):
        draw = draws_b[i, d]
        better = allowed[d] & ((best_d < 0) | (draw > best))
        best = draw if better else best
        best_d = d if better else best_d
    return best_d


# -- DFS ---------------------------------------------------------------------------------
#: Turns without progress (a move into a cell new to the agent, or a pop below the
#: shallowest stack depth since its last new cell) after which a DFS agent stops waiting
#: for an occupied cell and backtracks instead. Agents queued in a dead-end corridor, or
#: lined up in a tree corridor each waiting for the next one's cell, would otherwise wait
#: for each other forever: the give-way rule finds no side cell to step into there, and
#: side-steps that succeed reset the jam count without freeing anybody.
DFS_RETREAT_STEPS = 4 * JAM_STEPS


# Inlined by numba into its callers: as a step kernel, LLVM keeps this big function out of
# line, and each call passes its 22 arguments as some 150 words (every array as a struct).
# Inlined, a whole collab-dfs run takes a sixth less time.
@njit(cache=True, _nrt=False, inline="always")  # type: ignore[call-overload]  # _nrt: valid at runtime, not in the stubs
def _dfs_choose(
    b,
    nbr,
    open_b,
    known,
    private,
    pos_b,
    occupied_b,
    active_b,
    failed_b,
    stack_b,
    depth_b,
    kind_b,
    finished_b,
    draws_b,
    out_b,
    allowed,
    free,
    key,
    t,
    lazy,
    low_b,
    stale_b,
):
    """One DFS decision for every agent of maze ``b``, written to ``out_b`` (-1 = STAY),
    before the give-way rule (``_dfs_give_way``, when ``_anyone_blocked``). With ``lazy``,
    an agent's tie draws are computed (from ``key``, step ``t``) only when it has a choice."""
    k = pos_b.shape[0]
    any_failed = False
    for j in range(k):
        any_failed = any_failed or failed_b[j]
    for i in range(k):
        out_b[i] = -1
        if not active_b[i] or finished_b[i]:
            continue
        here = pos_b[i]
        # Learn what the last move did: a pop reached stack[depth-2]; anything else is a push.
        # Progress: a chosen push (always a cell new to the agent) or a pop below ``low``.
        progress = False
        if here != stack_b[i, depth_b[i] - 1]:
            if kind_b[i] == _POP:
                depth_b[i] -= 1
                progress = depth_b[i] < low_b[i]
            else:
                stack_b[i, depth_b[i]] = here
                depth_b[i] += 1
                progress = kind_b[i] == _PUSH
        if progress:
            low_b[i] = depth_b[i]
            stale_b[i] = 0
        else:
            stale_b[i] += 1
        kind_b[i] = _NONE
        row = np.uint64(b * k + i if private else b)
        cell = np.uint64(here)  # unsigned indices: numba adds no negative-index fix-up
        any_free = False
        for d in range(6):  # & rather than `and`: no branch to mispredict (n = -1 reads cell 0, masked)
            n = nbr[cell, d]
            un = np.uint64(max(n, 0))
            ok = (n >= 0) & open_b[cell, d] & (not known[row, un])
            if ok and any_failed:
                for j in range(k):  # a failed agent's cell is a wall from now on
                    if failed_b[j] and pos_b[j] == n:
                        ok = False
            allowed[d] = ok
            free[d] = ok & (not occupied_b[un])
            any_free |= free[d]
        if lazy and (allowed[0] | allowed[1] | allowed[2] | allowed[3] | allowed[4] | allowed[5]):
            for e in range(6):
                draws_b[i, e] = tie_draw(key, t, k * 6, i * 6 + e)
        d = _best_of(draws_b, i, free) if any_free else -1
        if d < 0 and not (stale_b[i] >= DFS_RETREAT_STEPS and depth_b[i] >= 2):
            d = _best_of(draws_b, i, allowed)  # wait for the occupied cell (unless blocked too long)
        if d >= 0:
            out_b[i] = d
            kind_b[i] = _PUSH
        elif depth_b[i] >= 2:
            out_b[i] = _direction(nbr, here, stack_b[i, depth_b[i] - 2])
            kind_b[i] = _POP
        else:
            finished_b[i] = True


@njit(cache=True)
def _dfs_give_way(nbr, open_b, occupied_b, pos_b, active_b, out_b, draws_b, yielded, jammed_b, kind_b, finished_b):
    """The give-way rule; an agent that steps aside pushes its new cell (see the module text)."""
    yielded[:] = False
    _give_way(nbr, open_b, occupied_b, pos_b, active_b, out_b, draws_b, yielded, jammed_b)
    for i in range(pos_b.shape[0]):
        if yielded[i] and not finished_b[i]:
            kind_b[i] = _ASIDE


@njit(cache=True)
def _dfs_act(
    nbr,
    open_sides,
    known,
    private,
    pos,
    occupied,
    active,
    failed,
    stack,
    depth,
    kind,
    finished,
    draws,
    jammed,
    low,
    stale,
):
    """One DFS decision for every agent; returns ``(B, k)`` directions (-1 = STAY)."""
    b_count, k = pos.shape
    out = np.full((b_count, k), -1, dtype=np.int64)
    allowed = np.zeros(6, dtype=np.bool_)
    free = np.zeros(6, dtype=np.bool_)
    yielded = np.zeros(k, dtype=np.bool_)
    for b in range(b_count):
        _dfs_choose(
            b,
            nbr,
            open_sides[b],
            known,
            private,
            pos[b],
            occupied[b],
            active[b],
            failed[b],
            stack[b],
            depth[b],
            kind[b],
            finished[b],
            draws[b],
            out[b],
            allowed,
            free,
            np.uint64(0),
            0,
            False,
            low[b],
            stale[b],
        )
        if _anyone_blocked(nbr, occupied[b], pos[b], active[b], out[b]):
            _dfs_give_way(
                nbr,
                open_sides[b],
                occupied[b],
                pos[b],
                active[b],
                out[b],
                draws[b],
                yielded,
                jammed[b],
                kind[b],
                finished[b],
            )
    return out


@njit(cache=True)
def _dfs_episodes(
    state,
    t0,
    stop,
    goal,
    max_steps,
    coverage,
    history,
    record,
    mixed_keys,
    known,
    private,
    stack,
    depth,
    kind,
    finished,
    streak,
    low,
    stale,
):
    """Whole DFS episodes: each maze from step ``t0`` to its end or ``stop``; returns each one's last step."""
    (
        nbr,
        open_sides,
        pos,
        occupied,
        _,
        _,
        _,
        _,
        _,
        _,
        explored_count,
        _,
        explored_reachable,
        reachable_count,
        done,
        completed,
        steps,
        end_reason,
        failed,
        _,
    ) = state
    b_count, k = pos.shape
    draws_b = np.empty((k, 6), dtype=np.uint64)
    active_b, jammed_b, yielded = np.zeros(k, np.bool_), np.zeros(k, np.bool_), np.zeros(k, np.bool_)
    moved_b, new_cell_b, collided_b = np.zeros(k, np.bool_), np.zeros(k, np.bool_), np.zeros(k, np.bool_)
    out_b = np.empty(k, dtype=np.int64)
    allowed = np.zeros(6, dtype=np.bool_)
    free = np.zeros(6, dtype=np.bool_)
    last = np.full(b_count, t0, dtype=np.int64)
    for b in range(b_count):
        if done[b]:
            continue
        (
            open_b,
            pos_b,
            occupied_b,
            explored_b,
            visited_b,
            in_trip_b,
            bt_moves_b,
            bts_b,
            collisions_b,
            reachable_b,
            stall_b,
        ) = maze_views(state, b)
        failed_b, streak_b = failed[b], streak[b]
        stack_b, depth_b, kind_b, finished_b, key = stack[b], depth[b], kind[b], finished[b], mixed_keys[b]
        low_b, stale_b = low[b], stale[b]
        _agents_now(failed_b, streak_b, active_b, jammed_b)
        t = t0
        while t < stop:
            _dfs_choose(
                b,
                nbr,
                open_b,
                known,
                private,
                pos_b,
                occupied_b,
                active_b,
                failed_b,
                stack_b,
                depth_b,
                kind_b,
                finished_b,
                draws_b,
                out_b,
                allowed,
                free,
                key,
                t,
                True,
                low_b,
                stale_b,
            )
            if _anyone_blocked(nbr, occupied_b, pos_b, active_b, out_b):  # else the give-way rule changes nothing
                _draws_into(key, t, draws_b)
                _dfs_give_way(
                    nbr, open_b, occupied_b, pos_b, active_b, out_b, draws_b, yielded, jammed_b, kind_b, finished_b
                )
            t += 1
            found, found_reachable = step_maze(
                nbr,
                open_b,
                pos_b,
                occupied_b,
                explored_b,
                visited_b,
                in_trip_b,
                bt_moves_b,
                bts_b,
                collisions_b,
                reachable_b,
                out_b,
                active_b,
                moved_b,
                new_cell_b,
                collided_b,
                stall_b,
                t,
            )
            _count_jams(collided_b, streak_b, jammed_b)
            if end_step(
                b,
                t,
                t0,
                goal,
                max_steps,
                found,
                found_reachable,
                explored_count,
                explored_reachable,
                reachable_count,
                done,
                completed,
                steps,
                end_reason,
                coverage,
                history,
                record,
                pos_b,
            ):
                break
        last[b] = t
    return last


class _DFSBase(Explorer):
    """Depth-first search with an explicit per-agent stack of cells (see subclasses)."""

    private = True
    compiled_episodes = True
    compiled_code = "dfs_episodes"
    own_maps = True

    def reset(self, world: World, keys: np.ndarray) -> None:
        super().reset(world, keys)
        b, k = world.num_mazes, world.num_agents
        # Every push follows a successful move, so max_steps + 1 entries always suffice. Entries
        # above an agent's depth are never read: not zeroing them saves a 23 MB memset at G60.
        self.stack = np.empty((b, k, world.max_steps + 1), dtype=np.int32)
        self.stack[:, :, 0] = world.pos
        self.depth = np.ones((b, k), dtype=np.int64)
        self.kind = np.zeros((b, k), dtype=np.int8)
        self.finished = np.zeros((b, k), dtype=bool)
        self.low = np.ones((b, k), dtype=np.int64)  # shallowest depth since the last progress
        self.stale = np.zeros((b, k), dtype=np.int64)  # turns since then (DFS_RETREAT_STEPS)
        self.jam = JamTracker((b, k))

    def update(self, world: World, info: StepInfo) -> None:
        self.jam.update(info.collided)

    def act(self, world: World) -> np.ndarray:
        known, per_agent = agent_map_rows(world, self.private)
        draws = tie_keys(self.keys, world.t, (world.num_agents, 6))
        return _dfs_act(
            world.nbr,
            world.open_sides,
            known,
            per_agent,
            world.pos,
            world.occupied,
            world.active,
            world.failed,
            self.stack,
            self.depth,
            self.kind,
            self.finished,
            draws,
            self.jam.jammed,
            self.low,
            self.stale,
        )

    def run_until(self, world: World, stop: int) -> None:
        """Play every maze to its end or step ``stop`` in one kernel call (same moves as ``act``)."""
        run_compiled(
            world,
            stop,
            _dfs_episodes,
            splitmix64(self.keys),
            known_rows(world, self.private),
            self.private,
            self.stack,
            self.depth,
            self.kind,
            self.finished,
            self.jam.streak,
            self.low,
            self.stale,
        )


class DFSExplorer(_DFSBase):
    """``dfs``: each agent runs its own depth-first search on its own private map.

    DFS as in Putri et al. (2011) [putri2011implementation]: from the current cell,
    enter an open neighbour the agent has not stood on itself (the choice among
    several by seeded tie draws, preferring cells no agent stands on) and push it;
    when there is none, pop and walk back to the previous cell of the stack - the
    backtracking. An agent whose stack is empty again (back at its start with
    nothing left) is finished and stays. Agents share nothing: each may re-explore
    what others have explored; the episode ends when their union covers the maze.
    """

    name = "dfs"
    private = True


class CollabDFSExplorer(_DFSBase):
    """``collab-dfs``: distributed DFS on the shared map, each agent with its own stack.

    The distributed DFS of Makki & Havas (1996) [MAKKI19967] as the paper extends it:
    the same DFS as ``dfs``, but a cell explored by *any* agent is no target - an
    agent enters only open neighbours nobody has explored, and backtracks along its
    own stack when there are none. The stacks of different agents are then disjoint
    (each holds the cells its agent explored first), so two agents never want each
    other's cells in a backtrack.
    """

    name = "collab-dfs"
    private = False


def agent_map_rows(world: World, private: bool) -> tuple[np.ndarray, bool]:
    """``(known rows, one row per agent)`` a baseline decides from (SPEC section 10).

    ``dfs`` / ``bfs``: the private ``visited`` rows under every range. ``collab-*``: the
    shared ``explored`` with ``comm_range`` inf; with a finite range each agent's own merged
    map (``world.known``), read one row per agent - the private rule on that map, which is
    the collaborative rule restricted to what the agent's group has shared (``R = 0``: the
    private baseline itself).
    """
    if private or world.known is None:
        return known_rows(world, private), private
    return world.known.reshape(world.num_mazes * world.num_agents, world.num_cells), True


# -- BFS ---------------------------------------------------------------------------------
#: Columns of a BFS agent's travel leg ``leg[b, i]``: the path's length, how far along it
#: the agent is, the leg's target and start cell, the fewest moves left to the target so
#: far and the turns since that last fell (:data:`BFS_DEFER_STEPS`).
LEG_LEN, LEG_IDX, LEG_TARGET, LEG_FROM, LEG_BEST, LEG_STALE = range(6)
LEG_FIELDS = 6


@step_kernel
def _bfs_choose(
    b,
    nbr,
    cube,
    open_b,
    known,
    private,
    pos_b,
    occupied_b,
    active_b,
    failed_b,
    fresh_b,
    expanded_b,
    queue_b,
    head_b,
    tail_b,
    enqueued_b,
    path_b,
    leg_b,
    draws_b,
    out_b,
    g,
    parent,
    heap_key,
    heap_cell,
    blocked,
    order,
    key,
    t,
    lazy,
):
    """One BFS decision for every agent of maze ``b``, written to ``out_b`` (-1 = STAY), before
    the give-way rule; the arrays from ``g`` to ``order`` are scratch (``_bfs_scratch``).
    ``leg_b[i]``: agent ``i``'s travel leg (columns ``LEG_*``). With ``lazy``, an agent's tie
    draws are computed (from ``key``, step ``t``) only when they order two or more new cells."""
    k = pos_b.shape[0]
    for j in range(k):
        if failed_b[j]:
            blocked[pos_b[j]] = True
    for i in range(k):
        out_b[i] = -1
        if not active_b[i]:
            continue
        here = pos_b[i]
        row = b * k + i if private else b
        # Discovery: a cell seen for the first time enqueues its unknown open neighbours.
        if (private and not expanded_b[i, here]) or (not private and fresh_b[i]):
            expanded_b[i, here] = True
            fresh_b[i] = False
            wanted = 0
            for d in range(6):  # order[d]: the new cell behind side d, else -1
                order[d] = nbr[here, d] if _new_side(nbr, open_b, known, row, enqueued_b, i, here, d) else -1
                wanted += order[d] >= 0
            if wanted >= 2:  # the tie draws order them; one alone needs no order
                if lazy:  # (drawn here only when needed, as _draws_into would have: step t)
                    for e in range(6):
                        draws_b[i, e] = tie_draw(key, t, k * 6, i * 6 + e)
                _draw_order(draws_b, i, order)
            for j in range(6 if wanted else 0):
                if wanted >= 2:  # order now holds directions, in draw order
                    n = nbr[here, order[j]] if _new_side(nbr, open_b, known, row, enqueued_b, i, here, order[j]) else -1
                else:
                    n = order[j]
                if n >= 0:
                    enqueued_b[i, n] = True
                    queue_b[i, tail_b[i]] = n
                    tail_b[i] += 1
        if leg_b[i, LEG_STALE] >= BFS_DEFER_STEPS and tail_b[i] - head_b[i] >= 2:
            _defer_head(queue_b, i, head_b[i], tail_b[i])
            leg_b[i, LEG_STALE] = 0
        # The next target: the first queued cell still unknown (to me / to anyone).
        while head_b[i] < tail_b[i] and (known[row, queue_b[i, head_b[i]]] or blocked[queue_b[i, head_b[i]]]):
            head_b[i] += 1
        if head_b[i] == tail_b[i]:
            continue  # finished: stays
        target = queue_b[i, head_b[i]]
        new_target = leg_b[i, LEG_TARGET] != target
        # Follow the current leg; plan a new one when the target changed or we left it.
        if leg_b[i, LEG_IDX] < leg_b[i, LEG_LEN] and here == path_b[i, leg_b[i, LEG_IDX]]:
            leg_b[i, LEG_IDX] += 1
        on_leg = leg_b[i, LEG_TARGET] == target and leg_b[i, LEG_IDX] < leg_b[i, LEG_LEN]
        if on_leg:
            expected = leg_b[i, LEG_FROM] if leg_b[i, LEG_IDX] == 0 else path_b[i, leg_b[i, LEG_IDX] - 1]
            on_leg = here == expected
        if not on_leg:
            length = _next_door(nbr, open_b, known, row, here, target, blocked, path_b, i)
            if length == 0:
                length = _astar_path(
                    nbr,
                    cube,
                    open_b,
                    known,
                    row,
                    here,
                    target,
                    blocked,
                    g,
                    parent,
                    heap_key,
                    heap_cell,
                    path_b,
                    i,
                )
            if length <= 0:  # cannot be reached (cut off by a failed agent): drop it
                head_b[i] += 1
                leg_b[i, LEG_TARGET] = -1
                continue
            leg_b[i, LEG_LEN] = length
            leg_b[i, LEG_IDX] = 0
            leg_b[i, LEG_TARGET] = target
            leg_b[i, LEG_FROM] = here
        left = leg_b[i, LEG_LEN] - leg_b[i, LEG_IDX]
        if new_target or left < leg_b[i, LEG_BEST]:
            leg_b[i, LEG_BEST] = left
            leg_b[i, LEG_STALE] = 0
        else:
            leg_b[i, LEG_STALE] += 1
        out_b[i] = _direction(nbr, here, path_b[i, leg_b[i, LEG_IDX]])
    for j in range(k):
        if failed_b[j]:
            blocked[pos_b[j]] = False


@step_kernel
def _next_door(nbr, open_b, known, row, here, target, blocked, path_b, i):
    """``_astar_path``'s answer when ``target`` is an open, unblocked neighbour of ``here``
    (a fifth of the legs): 1, with ``path_b[i, 0] = target``; else 0 (search).

    A* expands ``here`` first; ``target`` enters the heap with f = 1 and every other
    neighbour with f >= 2, so ``target`` is popped next: the path is ``[target]``."""
    d = _direction(nbr, here, target)
    if d < 0 or not open_b[here, d] or blocked[target] or not known[row, here]:
        return 0
    path_b[i, 0] = target
    return 1


#: Turns without getting closer to its target after which a BFS agent puts that target at
#: the back of its queue and heads for the next one. Agents facing each other in a tree
#: corridor (one in a dead end, the other wanting into it, more queued behind) would
#: otherwise block each other forever: no side cell to give way into, no other route.
BFS_DEFER_STEPS = 16 * JAM_STEPS


@step_kernel
def _defer_head(queue_b, i, head, tail):
    """Move agent ``i``'s queued target ``queue_b[i, head]`` behind the others (to ``tail - 1``)."""
    first = queue_b[i, head]
    for j in range(head, tail - 1):
        queue_b[i, j] = queue_b[i, j + 1]
    queue_b[i, tail - 1] = first


@njit(cache=True)
def _bfs_scratch(n_cells, k):
    """Scratch of ``_bfs_choose``, allocated once per kernel call."""
    g, parent, _, heap_key, heap_cell = astar_scratch(n_cells)
    return (
        g,
        parent,
        heap_key,
        heap_cell,
        np.zeros(n_cells, dtype=np.bool_),
        np.empty(6, dtype=np.int64),
        np.zeros(k, dtype=np.bool_),
    )


@njit(cache=True)
def _bfs_act(
    nbr,
    cube,
    open_sides,
    known,
    private,
    pos,
    occupied,
    active,
    failed,
    fresh,
    expanded,
    queue,
    head,
    tail,
    enqueued,
    path,
    leg,
    draws,
    jammed,
):
    """One BFS decision for every agent; returns ``(B, k)`` directions (-1 = STAY)."""
    b_count, k = pos.shape
    out = np.full((b_count, k), -1, dtype=np.int64)
    g, parent, heap_key, heap_cell, blocked, order, yielded = _bfs_scratch(nbr.shape[0], k)
    for b in range(b_count):
        _bfs_choose(
            b,
            nbr,
            cube,
            open_sides[b],
            known,
            private,
            pos[b],
            occupied[b],
            active[b],
            failed[b],
            fresh[b],
            expanded[b],
            queue[b],
            head[b],
            tail[b],
            enqueued[b],
            path[b],
            leg[b],
            draws[b],
            out[b],
            g,
            parent,
            heap_key,
            heap_cell,
            blocked,
            order,
            np.uint64(0),
            0,
            False,
        )
        if _anyone_blocked(nbr, occupied[b], pos[b], active[b], out[b]):
            _give_way(nbr, open_sides[b], occupied[b], pos[b], active[b], out[b], draws[b], yielded, jammed[b])
    return out


@njit(cache=True)
def _bfs_episodes(
    state,
    t0,
    stop,
    goal,
    max_steps,
    coverage,
    history,
    record,
    mixed_keys,
    known,
    private,
    cube,
    fresh,
    expanded,
    queue,
    head,
    tail,
    enqueued,
    path,
    leg,
    streak,
):
    """Whole BFS episodes: each maze from step ``t0`` to its end or ``stop``; returns each one's last step."""
    (
        nbr,
        open_sides,
        pos,
        occupied,
        _,
        _,
        _,
        _,
        _,
        _,
        explored_count,
        _,
        explored_reachable,
        reachable_count,
        done,
        completed,
        steps,
        end_reason,
        failed,
        _,
    ) = state
    b_count, k = pos.shape
    g, parent, heap_key, heap_cell, blocked, order, yielded = _bfs_scratch(nbr.shape[0], k)
    draws_b = np.empty((k, 6), dtype=np.uint64)
    active_b, jammed_b = np.zeros(k, np.bool_), np.zeros(k, np.bool_)
    moved_b, new_cell_b, collided_b = np.zeros(k, np.bool_), np.zeros(k, np.bool_), np.zeros(k, np.bool_)
    out_b = np.empty(k, dtype=np.int64)
    last = np.full(b_count, t0, dtype=np.int64)
    for b in range(b_count):
        if done[b]:
            continue
        (
            open_b,
            pos_b,
            occupied_b,
            explored_b,
            visited_b,
            in_trip_b,
            bt_moves_b,
            bts_b,
            collisions_b,
            reachable_b,
            stall_b,
        ) = maze_views(state, b)
        failed_b, streak_b, fresh_b, expanded_b, queue_b = failed[b], streak[b], fresh[b], expanded[b], queue[b]
        head_b, tail_b, enqueued_b, path_b, leg_b = head[b], tail[b], enqueued[b], path[b], leg[b]
        key = mixed_keys[b]
        _agents_now(failed_b, streak_b, active_b, jammed_b)
        t = t0
        while t < stop:
            _bfs_choose(
                b,
                nbr,
                cube,
                open_b,
                known,
                private,
                pos_b,
                occupied_b,
                active_b,
                failed_b,
                fresh_b,
                expanded_b,
                queue_b,
                head_b,
                tail_b,
                enqueued_b,
                path_b,
                leg_b,
                draws_b,
                out_b,
                g,
                parent,
                heap_key,
                heap_cell,
                blocked,
                order,
                key,
                t,
                True,
            )
            if _anyone_blocked(nbr, occupied_b, pos_b, active_b, out_b):  # else the give-way rule changes nothing
                _draws_into(key, t, draws_b)
                _give_way(nbr, open_b, occupied_b, pos_b, active_b, out_b, draws_b, yielded, jammed_b)
            t += 1
            found, found_reachable = step_maze(
                nbr,
                open_b,
                pos_b,
                occupied_b,
                explored_b,
                visited_b,
                in_trip_b,
                bt_moves_b,
                bts_b,
                collisions_b,
                reachable_b,
                out_b,
                active_b,
                moved_b,
                new_cell_b,
                collided_b,
                stall_b,
                t,
            )
            for i in range(k):  # the explorer's update: collaborative discovery, jams
                fresh_b[i] |= new_cell_b[i]
            _count_jams(collided_b, streak_b, jammed_b)
            if end_step(
                b,
                t,
                t0,
                goal,
                max_steps,
                found,
                found_reachable,
                explored_count,
                explored_reachable,
                reachable_count,
                done,
                completed,
                steps,
                end_reason,
                coverage,
                history,
                record,
                pos_b,
            ):
                break
        last[b] = t
    return last


@step_kernel
def _new_side(nbr, open_b, known, row, enqueued_b, i, here, d):
    """True when side ``d`` of ``here`` opens into a cell agent ``i`` neither knows nor has queued."""
    n = nbr[here, d]
    return n >= 0 and open_b[here, d] and not known[row, n] and not enqueued_b[i, n]


@step_kernel
def _draw_order(draws_b, i, order):
    """Directions sorted by decreasing tie draw ``draws_b[i]`` (insertion sort of six)."""
    for d in range(6):
        order[d] = d
    for a in range(1, 6):
        j = a
        while j > 0 and draws_b[i, order[j]] > draws_b[i, order[j - 1]]:
            order[j], order[j - 1] = order[j - 1], order[j]
            j -= 1


class _BFSBase(Explorer):
    """Breadth-first search with physical travel between consecutive targets (see subclasses)."""

    private = True
    compiled_episodes = True
    compiled_code = "bfs_episodes"
    own_maps = True

    def reset(self, world: World, keys: np.ndarray) -> None:
        super().reset(world, keys)
        b, k, n = world.num_mazes, world.num_agents, world.num_cells
        self.cube = cube_coords(world.rows, world.cols).astype(np.int64)
        self.queue = np.zeros((b, k, n), dtype=np.int32)
        self.head = np.zeros((b, k), dtype=np.int64)
        self.tail = np.zeros((b, k), dtype=np.int64)
        self.enqueued = np.zeros((b, k, n), dtype=bool)
        self.enqueued[np.arange(b)[:, None], np.arange(k)[None, :], world.pos] = True
        self.expanded = np.zeros((b, k, n), dtype=bool)
        self.fresh = np.ones((b, k), dtype=bool)  # collab: the start cell is the agent's own discovery
        self.path = np.zeros((b, k, n), dtype=np.int64)
        self.leg = np.zeros((b, k, LEG_FIELDS), dtype=np.int64)
        self.leg[:, :, LEG_TARGET] = self.leg[:, :, LEG_FROM] = -1
        self.jam = JamTracker((b, k))

    def act(self, world: World) -> np.ndarray:
        known, per_agent = agent_map_rows(world, self.private)
        draws = tie_keys(self.keys, world.t, (world.num_agents, 6))
        return _bfs_act(
            world.nbr,
            self.cube,
            world.open_sides,
            known,
            per_agent,
            world.pos,
            world.occupied,
            world.active,
            world.failed,
            self.fresh,
            self.expanded,
            self.queue,
            self.head,
            self.tail,
            self.enqueued,
            self.path,
            self.leg,
            draws,
            self.jam.jammed,
        )

    def run_until(self, world: World, stop: int) -> None:
        """Play every maze to its end or step ``stop`` in one kernel call (same moves as ``act``)."""
        run_compiled(
            world,
            stop,
            _bfs_episodes,
            splitmix64(self.keys),
            known_rows(world, self.private),
            self.private,
            self.cube,
            self.fresh,
            self.expanded,
            self.queue,
            self.head,
            self.tail,
            self.enqueued,
            self.path,
            self.leg,
            self.jam.streak,
        )

    def update(self, world: World, info: StepInfo) -> None:
        # Collaborative discovery: only the agent that explores a cell first enqueues from it.
        self.fresh |= info.new_cell
        self.jam.update(info.collided)


class BFSExplorer(_BFSBase):
    """``bfs``: each agent visits cells in breadth-first order of its own private discovery.

    BFS as in Rahim et al. (2018) [Rahim_2018], walked by a robot: each agent keeps a
    FIFO queue. When it stands on a cell for the first time it enqueues that cell's
    open neighbours it has neither stood on nor queued (in seeded tie order). Its
    target is the first queued cell it has not stood on; it travels there along a
    shortest path through the cells it knows (its private known graph, A*), planned
    when the leg starts and re-planned only if it is pushed off it. An agent with an
    empty queue has covered everything reachable and stays. Nothing is shared.
    """

    name = "bfs"
    private = True


class CollabBFSExplorer(_BFSBase):
    """``collab-bfs``: BFS with the shared map; targets explored by others are skipped.

    The paper's collaborative extension of BFS (after Beamer et al. 2012
    [beamer2012direction]): as ``bfs``, but an agent enqueues the unexplored open
    neighbours of the cells *it* explores first, skips queued cells that anyone has
    explored meanwhile (also mid-leg: the leg is dropped), and travels along shortest
    paths of the *shared* known graph. An agent whose queue runs dry stays (and steps
    aside when it blocks someone, the give-way rule).
    """

    name = "collab-bfs"
    private = False


__all__ = ["DFSExplorer", "BFSExplorer", "CollabDFSExplorer", "CollabBFSExplorer", "STAY"]

"""Whole episodes of the frontier explorers in compiled code: nearest-frontier, pocket, minpos, hungarian.

:class:`~bamax.explorers.assisted.AssistedExplorer` decides with numpy every step and calls
its policy, which may be anything (a network, an adversary). For the fixed rules -
``nearest-frontier``'s first-unexplored rule and ``pocket``'s pocket-first rule - and the
explorer's default configuration (nearest assistance, no claims, default patience and
stall limit) ``AssistedExplorer.run_until`` plays whole episodes in one kernel call
instead (:func:`bamax.world.lockstep.run_compiled`): each maze's step runs the rules of
:mod:`bamax.explorers.assisted` in their order - policy turn or backtrack assistance,
idle turns, give-way, convoy - then the world's move loop (:func:`bamax.world.lockstep.step_maze`)
and the explorer's update (jams, idle counts, stall counter). ``minpos`` and ``hungarian``
share the kernel: their targets (:func:`bamax.search.minpos.minpos_maze`,
:func:`bamax.search.hungarian.hungarian_maze`) and A* first moves take the place of the
policy turn and the assistance. The results are the very same as
``act`` + ``World.step`` step by step (``tests/test_frontier_episodes.py`` holds it,
failures, caps and convoys included).

Tie draws are those of the Python path: the explorer's stream
``tie_keys(keys, t, (k, 6))`` for the first-unexplored rule, the assistance's direction
order and the give-way rule; the pocket rule's own stream at step ``t + 2**40``.

The backtrack assistance's searches are where the time goes; inside an episode they are
pruned by what earlier searches learnt (``bfs._nearest_unexplored``), with the same
answers. ``minpos``'s time is in its target searches (``minpos_maze``), compiled or not;
``hungarian``'s candidate searches are pruned the same way (``hungarian_maze``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from bamax.core.rng import splitmix64, tie_draw
from bamax.explorers.classical import _agents_now, _count_jams, _draws_into, _next_door
from bamax.explorers.give_way import _anyone_blocked, _give_way
from bamax.features.moves import NOTHING_AHEAD, _unexplored_count
from bamax.maze.hexgrid import cube_coords
from bamax.search.astar import _astar_first_move, _direction, astar_scratch
from bamax.search.bfs import _nearest_path, _nearest_unexplored
from bamax.search.frontier import FRONTIER, start_frontier, track_frontier
from bamax.search.hungarian import UNDECIDED, hungarian_forget, hungarian_maze, hungarian_scratch
from bamax.search.minpos import minpos_maze, minpos_scratch
from bamax.world.lockstep import end_step, maze_views, run_compiled, step_kernel, step_maze

#: The compiled decision rules: the assisted explorer's policies with one (``compiled_rule``
#: of a policy; None: Python only), ``minpos``'s and ``hungarian``'s targets.
FIRST_UNEXPLORED, POCKET, POCKET_LOOKAHEAD, MINPOS, HUNGARIAN = 0, 1, 2, 3, 4
#: ``ConvoyRule.path_len`` of a maze with no convoy path planned.
NO_PATH = -1
#: Step offset of a seeded policy's tie draws: a stream apart from the explorer's (``_SeededPolicy.draws``).
POLICY_STREAM = 1 << 40


def run_frontier_episodes(world, stop: int, keys, rule: int, jam, convoy, idle=None, patience: int = 0) -> None:
    """``run_until`` of the explorers compiled here: play every maze of ``world`` to its end or
    step ``stop`` with ``rule``, the explorer's ``JamTracker``, ``ConvoyRule`` and ``idle`` counts."""
    cube = cube_coords(world.rows, world.cols).astype(np.int64)
    idle = np.zeros(world.pos.shape, dtype=np.int64) if idle is None else idle
    run_compiled(
        world,
        stop,
        frontier_episodes,
        splitmix64(keys),
        rule,
        world.exists,
        cube,
        patience,
        convoy.limit,
        jam.streak,
        idle,
        convoy.stall,
        convoy.last_count,
        convoy.path,
        convoy.path_len,
        convoy.failed_seen,
        convoy.maze_convoy_steps,
    )


# -- the policy turn ---------------------------------------------------------------------
@step_kernel
def _first_unexplored_choice(draws_b, i, sides):
    """``first_unexplored_policy``: the open unexplored side with the largest ``(draw >> 1) + 1``
    (``_pick``'s score; equal scores: the lower direction, as ``argmax``)."""
    best, best_d = np.uint64(0), -1
    for d in range(6):
        score = (draws_b[i, d] >> np.uint64(1)) + np.uint64(1)
        if sides[d] and score > best:
            best, best_d = score, d
    return best_d


@step_kernel
def _pocket_rank(nbr, explored_b, exists_b, c, lookahead):
    """``pocket_policy.rank`` of the unexplored candidate cell ``c``: its pocket count times
    ``NOTHING_AHEAD + 1``, plus (``lookahead``) the fewest unexplored cells around any
    unexplored neighbour of ``c``, ``c`` not counted (``NOTHING_AHEAD`` when there is none)."""
    rank = _unexplored_count(nbr, explored_b, exists_b, c) * (NOTHING_AHEAD + 1)
    if not lookahead:
        return rank
    ahead = NOTHING_AHEAD
    for e in range(6):
        x = nbr[c, e]
        if x >= 0 and exists_b[x] and not explored_b[x]:
            ahead = min(ahead, _unexplored_count(nbr, explored_b, exists_b, x) - 1)
    return rank + ahead


@step_kernel
def _pocket_choice(nbr, explored_b, exists_b, here, sides, key, t, k, i, lookahead):
    """``pocket_policy``: the open unexplored side of lowest rank, then largest policy draw
    (the score ``(64 - rank) << 56 | draw >> 8``; equal scores: the lower direction)."""
    best, best_d = np.uint64(0), -1
    for d in range(6):
        if not sides[d]:
            continue
        rank = _pocket_rank(nbr, explored_b, exists_b, nbr[here, d], lookahead)
        draw = tie_draw(key, t + POLICY_STREAM, k * 6, i * 6 + d)
        score = (np.uint64(64 - rank) << np.uint64(56)) | (draw >> np.uint64(8))
        if score > best:
            best, best_d = score, d
    return best_d


# -- rules 1-3: policy turn, stuck rule, backtrack assistance ------------------------------
@step_kernel
def _ascending_order(draws_b, i, order):
    """``bfs.direction_orders``: directions by increasing draw ``draws_b[i]``, ties in
    direction order (a stable insertion sort of six)."""
    for d in range(6):
        order[d] = d
    for a in range(1, 6):
        j = a
        while j > 0 and draws_b[i, order[j]] < draws_b[i, order[j - 1]]:
            order[j], order[j - 1] = order[j - 1], order[j]
            j -= 1


@step_kernel
def _assisted_choose(
    nbr,
    open_b,
    explored_b,
    exists_b,
    pos_b,
    active_b,
    idle_b,
    patience,
    rule,
    key,
    t,
    draws_b,
    sides,
    order,
    blocked,
    seen,
    queue,
    first,
    depth,
    lower,
    goal_b,
    out_b,
    idle_turn_b,
):
    """``AssistedExplorer.act`` before give-way and convoy, for maze ``b``'s agents: the policy
    turn for a deciding agent (an open unexplored side, fewer than ``patience`` idle turns),
    else the first move toward the nearest unexplored cell; ``idle_turn_b``: a policy turn
    not spent on an open unexplored side (never, for these rules).

    The searches are pruned (``bfs._nearest_unexplored``, same answers): ``lower`` keeps
    what earlier searches of the episode learnt, and an agent assisted in the last step
    too knows an upper bound of its distance to the cell that search found, ``goal_b[i]``
    = ``(cell, distance, cell searched from, cell after the first move)``, while that cell
    is unexplored: one less if it made that move, one more if it stepped aside.
    """
    k = pos_b.shape[0]
    for i in range(k):
        out_b[i] = -1
        idle_turn_b[i] = False
        if not active_b[i]:
            goal_b[i, 0] = -1
            continue
        here = pos_b[i]
        any_side = False
        for d in range(6):
            m = nbr[here, d]
            sides[d] = (m >= 0) and open_b[here, d] and not explored_b[m]
            any_side |= sides[d]
        if any_side and idle_b[i] < patience:
            if rule == FIRST_UNEXPLORED:
                d = _first_unexplored_choice(draws_b, i, sides)
            else:
                d = _pocket_choice(nbr, explored_b, exists_b, here, sides, key, t, k, i, rule == POCKET_LOOKAHEAD)
            out_b[i] = d
            idle_turn_b[i] = not (d >= 0 and sides[d])
            goal_b[i, 0] = -1
        else:
            bound = -1
            if goal_b[i, 0] >= 0 and not explored_b[goal_b[i, 0]]:
                moved_on, stayed = here == goal_b[i, 3], here == goal_b[i, 2]
                bound = goal_b[i, 1] - 1 if moved_on else (goal_b[i, 1] if stayed else goal_b[i, 1] + 1)
            _ascending_order(draws_b, i, order)
            d, goal_b[i, 0], goal_b[i, 1] = _nearest_unexplored(
                nbr, open_b, explored_b, here, order, blocked, seen, queue, first, depth, lower, bound, True
            )
            goal_b[i, 2], goal_b[i, 3] = here, nbr[here, d] if d >= 0 else -1
            out_b[i] = d


# -- minpos --------------------------------------------------------------------------------
@step_kernel
def _minpos_moves(
    nbr,
    cube,
    open_b,
    explored,
    b,
    pos_b,
    active_b,
    blocked,
    links,
    memo,
    frontier,
    key,
    t,
    dist,
    queue,
    search,
    cells,
    target_b,
    g,
    parent,
    heap_key,
    heap_cell,
    path,
    out_b,
):
    """``MinPosExplorer.act`` before give-way and convoy, for maze ``b``: each active agent's
    MinPos target (``links``, ``memo`` and ``frontier``: the maze's ``start_frontier``, kept up
    to date here), then the first move of a shortest known path to it (A*)."""
    track_frontier(explored[b], pos_b, active_b, memo, frontier, links)
    minpos_maze(
        links,
        cube,
        explored[b],
        frontier,
        memo[FRONTIER],
        pos_b,
        active_b,
        key,
        t,
        dist,
        queue,
        search,
        cells,
        target_b,
    )
    for i in range(pos_b.shape[0]):
        out_b[i] = -1
        if target_b[i] < 0:
            continue
        if _next_door(nbr, open_b, explored, b, pos_b[i], target_b[i], blocked, path, 0):  # A*'s path, no search
            out_b[i] = _direction(nbr, pos_b[i], target_b[i])
        else:
            out_b[i] = _astar_first_move(
                nbr, cube, open_b, explored, b, pos_b[i], target_b[i], blocked, g, parent, heap_key, heap_cell, path
            )


# -- hungarian -----------------------------------------------------------------------------
@step_kernel
def _hungarian_moves(
    nbr,
    cube,
    open_b,
    explored,
    explored_count,
    b,
    pos_b,
    active_b,
    blocked,
    search,
    target_b,
    g,
    parent,
    heap_key,
    heap_cell,
    path,
    out_b,
):
    """``HungarianExplorer.act`` before give-way and convoy, for maze ``b``: the matched targets
    (``search``: :func:`~bamax.search.hungarian.hungarian_scratch`), then the first move of a
    shortest known path to each: the one all such paths share, else A*'s."""
    hungarian_maze(nbr, open_b, explored[b], explored_count, pos_b, active_b, blocked, *search, target_b, out_b)
    for i in range(pos_b.shape[0]):
        if out_b[i] == UNDECIDED:
            out_b[i] = _astar_first_move(
                nbr, cube, open_b, explored, b, pos_b[i], target_b[i], blocked, g, parent, heap_key, heap_cell, path
            )


# -- rule 5: the convoy ------------------------------------------------------------------
@njit(cache=True)
def _convoy_moves(
    nbr, open_b, explored_b, pos_b, active_b, blocked, n_failed, b, path, path_len, failed_seen, parent, queue, out_b
):
    """``ConvoyRule._convoy_moves`` for the stalled maze ``b``: (re-)plan the path when there is
    none or an agent failed since, then every active agent on it moves one cell forward,
    everyone else stays."""
    k = pos_b.shape[0]
    path_b = path[b]
    if path_len[b] == NO_PATH or n_failed != failed_seen[b]:
        path_len[b] = 0
        for i in range(k):  # the leader: the lowest-index active agent that reaches an unexplored cell
            if active_b[i]:
                path_len[b] = _nearest_path(nbr, open_b, explored_b, pos_b[i], blocked, parent, queue, path_b)
                if path_len[b] > 0:
                    break
        failed_seen[b] = n_failed
    for i in range(k):
        out_b[i] = -1
        if not active_b[i]:
            continue
        for j in range(path_len[b] - 1):
            if path_b[j] == pos_b[i]:
                out_b[i] = _direction(nbr, path_b[j], path_b[j + 1])
                break


# -- whole episodes ----------------------------------------------------------------------
@njit(cache=True)
def finish_step(
    nbr, open_b, explored_b, pos_b, occupied_b, visited_b, in_trip_b, bt_moves_b, bts_b, collisions_b,
    reachable_b, active_b, jammed_b, streak_b, idle_b, idle_turn_b, out_b, draws_b, yielded, moved_b,
    new_cell_b, collided_b, blocked, n_failed, b, t, t0, goal, max_steps, stall_limit, stall, last_count,
    path, path_len, failed_seen, convoy_steps, parent, queue, explored_count, explored_reachable,
    reachable_count, done, completed, steps, end_reason, coverage, history, record, stall_b,
):  # fmt: skip
    """The end of ``AssistedExplorer.act`` and its ``update`` for maze ``b``, shared by every
    assisted explorer's compiled episode: give-way and convoy on the chosen moves ``out_b``,
    the world's move loop to step ``t`` (with the maze's stall draws, ``stall_b``: a stalled
    move is no collision, so it ends a jam streak), then jams, idle counts and the convoy's
    stall counter (steps without a new cell: no relation to ``stall_b``). True if the maze ended."""
    if _anyone_blocked(nbr, occupied_b, pos_b, active_b, out_b):  # else the give-way rule changes nothing
        _give_way(nbr, open_b, occupied_b, pos_b, active_b, out_b, draws_b, yielded, jammed_b)
    if stall[b] >= stall_limit:
        _convoy_moves(
            nbr, open_b, explored_b, pos_b, active_b, blocked, n_failed, b, path, path_len, failed_seen, parent, queue,
            out_b,
        )  # fmt: skip
        convoy_steps[b] += 1
    found, found_reachable = step_maze(
        nbr, open_b, pos_b, occupied_b, explored_b, visited_b, in_trip_b, bt_moves_b, bts_b, collisions_b,
        reachable_b, out_b, active_b, moved_b, new_cell_b, collided_b, stall_b, t,
    )  # fmt: skip
    _count_jams(collided_b, streak_b, jammed_b)
    for i in range(pos_b.shape[0]):
        idle_b[i] = 0 if new_cell_b[i] else idle_b[i] + idle_turn_b[i]
    ended = end_step(
        b, t, t0, goal, max_steps, found, found_reachable, explored_count, explored_reachable, reachable_count,
        done, completed, steps, end_reason, coverage, history, record, pos_b,
    )  # fmt: skip
    if explored_count[b] > last_count[b]:  # ConvoyRule.update
        stall[b] = 0
        path_len[b] = NO_PATH
    else:
        stall[b] += 1
    last_count[b] = explored_count[b]
    return ended


@njit(cache=True)
def frontier_episodes(
    state,
    t0,
    stop,
    goal,
    max_steps,
    coverage,
    history,
    record,
    mixed_keys,
    rule,
    exists,
    cube,
    patience,
    stall_limit,
    streak,
    idle,
    stall,
    last_count,
    path,
    path_len,
    failed_seen,
    convoy_steps,
):
    """Whole episodes of a frontier explorer with the convoy rule (kernel of
    :func:`bamax.world.lockstep.run_compiled`): each maze from step ``t0`` to its end or ``stop``;
    returns each one's last step. ``rule``: an assisted explorer's policy (with ``patience``
    and ``idle`` counts), :data:`MINPOS` or :data:`HUNGARIAN` (``idle`` is not read). The
    explorer's state - jam ``streak``, ``idle``, the convoy's ``stall``, ``last_count``,
    ``path``, ``path_len``, ``failed_seen`` and per-maze ``convoy_steps`` - is updated in place."""
    (
        nbr,
        open_sides,
        pos,
        occupied,
        explored,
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
    n = nbr.shape[0]
    draws_b = np.empty((k, 6), dtype=np.uint64)
    active_b, jammed_b, yielded = np.zeros(k, np.bool_), np.zeros(k, np.bool_), np.zeros(k, np.bool_)
    moved_b, new_cell_b, collided_b = np.zeros(k, np.bool_), np.zeros(k, np.bool_), np.zeros(k, np.bool_)
    idle_turn_b = np.zeros(k, np.bool_)
    out_b, target_b = np.empty(k, dtype=np.int64), np.empty(k, dtype=np.int64)
    sides, order = np.zeros(6, np.bool_), np.empty(6, np.int64)
    blocked, seen = np.zeros(n, np.bool_), np.zeros(n, np.bool_)
    queue, first, parent = np.empty(n, np.int64), np.empty(n, np.int64), np.full(n, -2, np.int64)
    depth, lower, goal_b = np.empty(n, np.int64), np.zeros(n, np.int64), np.full((k, 4), -1, np.int64)
    dist, minpos_queue, search, frontier_cells = minpos_scratch(n, k)
    links = np.empty((n if rule == MINPOS else 1, 6), dtype=np.int32)  # (the other rules need none)
    frontier = np.empty(n if rule == MINPOS else 1, dtype=np.bool_)
    memo = np.zeros(2, dtype=np.int64)
    hungarian_search = hungarian_scratch(n if rule == HUNGARIAN else 1, k)  # (the other rules need none)
    g, a_parent, a_path, heap_key, heap_cell = astar_scratch(n)
    a_path = a_path.reshape(1, n)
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
        failed_b, streak_b, idle_b, exists_b, key = failed[b], streak[b], idle[b], exists[b], mixed_keys[b]
        _agents_now(failed_b, streak_b, active_b, jammed_b)
        lower[:] = 0  # what the searches learn holds while the failed agents stay as they are
        goal_b[:, 0] = -1
        if rule == HUNGARIAN:
            hungarian_forget(*hungarian_search[5:10])  # a new maze; failures change what the searches learnt
        n_failed = 0
        for j in range(k):  # failed agents' cells are walls for every search (nobody fails in here)
            if failed_b[j]:
                blocked[pos_b[j]] = True
                n_failed += 1
        if rule == MINPOS:
            start_frontier(nbr, open_b, explored_b, blocked, memo, frontier, links)
        t = t0
        while t < stop:
            _draws_into(key, t, draws_b)
            if rule == MINPOS:
                _minpos_moves(
                    nbr,
                    cube,
                    open_b,
                    explored,
                    b,
                    pos_b,
                    active_b,
                    blocked,
                    links,
                    memo,
                    frontier,
                    key,
                    t,
                    dist,
                    minpos_queue,
                    search,
                    frontier_cells,
                    target_b,
                    g,
                    a_parent,
                    heap_key,
                    heap_cell,
                    a_path,
                    out_b,
                )
            elif rule == HUNGARIAN:
                _hungarian_moves(
                    nbr,
                    cube,
                    open_b,
                    explored,
                    explored_count[b],
                    b,
                    pos_b,
                    active_b,
                    blocked,
                    hungarian_search,
                    target_b,
                    g,
                    a_parent,
                    heap_key,
                    heap_cell,
                    a_path,
                    out_b,
                )
            else:
                _assisted_choose(
                    nbr,
                    open_b,
                    explored_b,
                    exists_b,
                    pos_b,
                    active_b,
                    idle_b,
                    patience,
                    rule,
                    key,
                    t,
                    draws_b,
                    sides,
                    order,
                    blocked,
                    seen,
                    queue,
                    first,
                    depth,
                    lower,
                    goal_b,
                    out_b,
                    idle_turn_b,
                )
            t += 1
            ended = finish_step(
                nbr, open_b, explored_b, pos_b, occupied_b, visited_b, in_trip_b, bt_moves_b, bts_b, collisions_b,
                reachable_b, active_b, jammed_b, streak_b, idle_b, idle_turn_b, out_b, draws_b, yielded, moved_b,
                new_cell_b, collided_b, blocked, n_failed, b, t, t0, goal, max_steps, stall_limit, stall, last_count,
                path, path_len, failed_seen, convoy_steps, parent, queue, explored_count, explored_reachable,
                reachable_count, done, completed, steps, end_reason, coverage, history, record, stall_b,
            )  # fmt: skip
            if ended:
                break
        for j in range(k):
            if failed_b[j]:
                blocked[pos_b[j]] = False
        last[b] = t
    return last

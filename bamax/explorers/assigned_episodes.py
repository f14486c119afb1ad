"""Whole episodes of ``bamax``, ``pocket-assigned`` and ``random-assigned`` in compiled code.

The three methods are one explorer (:class:`~bamax.explorers.assisted.AssistedExplorer` with
``claims=True`` and ``assistance="assigned"``) with three scorers of a move: the move
scorer's network (:mod:`bamax.models.move_weights`, weights as numpy arrays), the pocket rule
(``pocket_policy.scores``) and a seeded random preference (``first_unexplored_policy.scores``).
``AssistedExplorer.run_until`` plays whole episodes of them in one kernel call
(:func:`bamax.world.lockstep.run_compiled`). Each maze's step runs, in the order of
``AssistedExplorer.act`` + ``update``:

1. **policy turn with claims** (``claimed_choices``): in index order, each deciding agent
   (active, an open side onto an unexplored cell, fewer than ``patience`` idle turns) takes
   its best-scored open unexplored side whose cell no lower-index agent chose this step; the
   score is computed only where two or more such sides are free (one free side is the
   choice whatever the scores); an agent with none free gets assistance instead;
2. **coordinated assistance** (``assigned_targets`` + ``astar.path_step``): the assisted
   agents' candidate frontier cells (:func:`bamax.search.candidates.candidates_maze`, cells
   next to a deciding agent cost :data:`~bamax.explorers.assisted.RESERVED_COST` more; the
   maze in full when it meets too many, as ``_full_costs``), SciPy's assignment
   (:func:`bamax.search.lsap.assign_into`, the same pairs), unmatched agents to their
   cheapest cell, then A*'s first move toward each target;
3. give-way, convoy, the world's move loop and the update (jams, idle counts, stall):
   :func:`bamax.explorers.frontier_episodes.finish_step`, shared with the frontier explorers.

The results are the very same as ``act`` + ``World.step`` step by step
(``tests/test_assigned_episodes.py``: many mazes, 1-8 agents, failures, caps, convoys).

Two hooks serve the training loop (:func:`play_assigned` is their Python entry point):

- **override** ``(B, 3)`` int64 rows ``(step, agent, move)`` (step -1: none): at that step, if
  that agent is deciding, it plays ``move`` when that side is free of claims (as
  ``OverridePolicy``, which scores it +inf before the claims);
- **recording**: every decision where a deciding agent has two or more open unexplored sides
  free of lower-index agents' claims, as ``(maze, step, agent, options (6,), features (6, F))``
  (``RecordingPolicy.record`` without its random subsampling).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from bamax.core.rng import splitmix64, tie_draw
from bamax.explorers.classical import _agents_now, _draws_into, _next_door
from bamax.explorers.frontier_episodes import POLICY_STREAM, _pocket_rank, finish_step
from bamax.features.moves import NUM_FEATURES, agent_features, feature_tables
from bamax.models.move_weights import MoveWeights, kernel_weights, move_q
from bamax.search.astar import _astar_first_move, _direction, astar_scratch
from bamax.search.bfs import _bfs_distances
from bamax.search.candidates import candidates_clear, candidates_maze, candidates_scratch
from bamax.search.frontier import FAR
from bamax.search.lsap import assign_into, assign_scratch
from bamax.world.lockstep import maze_views, run_compiled, step_kernel

#: The scorers of a move: the network, the pocket rule (with / without look-ahead), seeded draws.
NETWORK, POCKET_RULE, POCKET_ONE_STEP, RANDOM_RULE = 0, 1, 2, 3
#: Extra cost of a frontier cell next to a deciding agent (``assisted.RESERVED_COST``).
RESERVED_COST = 5
#: An override row that overrides nothing.
NO_OVERRIDE = (-1, -1, -1)


class Scorer(NamedTuple):
    """What scores a move in compiled episodes: ``kind`` (:data:`NETWORK`, ...) and, for the
    network, its weights (other kinds carry empty arrays)."""

    kind: int
    weights: MoveWeights


def rule_scorer(kind: int) -> Scorer:
    """A scorer without weights (the pocket rule, the random rule)."""
    empty2, empty1 = np.zeros((1, 1), dtype=np.float32), np.zeros(1, dtype=np.float32)
    return Scorer(kind, MoveWeights(empty2, empty1, empty2, empty1, empty2, empty1))


class Records(NamedTuple):
    """Recorded decisions, ordered by (step, maze, agent): ``maze``, ``step``, ``agent`` ``(n,)``
    int64, ``options`` ``(n, 6)`` bool, ``features`` ``(n, 6, F)`` float32."""

    maze: np.ndarray
    step: np.ndarray
    agent: np.ndarray
    options: np.ndarray
    features: np.ndarray


class Recorder:
    """Buffers the kernel writes decisions into, grown in Python between segments of play.

    (Plain arrays, not numba typed lists: building a typed list compiles code on every start of
    the process, about two seconds, whether anything is recorded or not.)
    """

    def __init__(self, capacity: int = 1024):
        self.meta = np.zeros((capacity, 3), dtype=np.int64)
        self.options = np.zeros((capacity, 6), dtype=np.bool_)
        self.features = np.zeros((capacity, 6, NUM_FEATURES), dtype=np.float32)
        self.count = np.zeros(1, dtype=np.int64)

    def reserve(self, rows: int) -> None:
        """Room for ``rows`` more decisions (the buffers at least double when they grow)."""
        n, capacity = int(self.count[0]), len(self.meta)
        if n + rows <= capacity:
            return
        size = max(2 * capacity, n + rows)
        for name in ("meta", "options", "features"):
            old = getattr(self, name)
            grown = np.zeros((size,) + old.shape[1:], dtype=old.dtype)
            grown[:n] = old[:n]
            setattr(self, name, grown)

    def add(self, maze, step: int, agent, options, features) -> None:
        """Append decisions recorded by the step-by-step path (``act`` at a failure step)."""
        self.reserve(len(maze))
        for row in range(len(maze)):
            _record(
                self.meta, self.options, self.features, self.count, maze[row], step, agent[row], options[row],
                features[row : row + 1],
            )  # fmt: skip

    def records(self) -> Records:
        """Everything recorded so far, ordered by (step, maze, agent)."""
        n = int(self.count[0])
        meta, options, features = self.meta[:n], self.options[:n], self.features[:n]
        order = np.lexsort((meta[:, 2], meta[:, 0], meta[:, 1]))
        return Records(meta[order, 0], meta[order, 1], meta[order, 2], options[order], features[order])


#: Decisions a recording segment of play may add at most (a maze records one per agent and step).
RECORD_ROWS_PER_SEGMENT = 1 << 16


def run_assigned_episodes(world, stop, keys, scorer: Scorer, jam, convoy, idle, patience, override=None, recorder=None):
    """``run_until`` of the assigned explorers: play every maze to its end or step ``stop``.

    With a ``recorder`` the episodes are played in segments of a few steps, the buffers grown
    before each to hold every decision it can record (pausing changes no move: the kernel's
    state between steps lives in the arrays passed in).
    """
    tables = feature_tables(world)
    if override is None:
        override = np.tile(np.array(NO_OVERRIDE, dtype=np.int64), (world.num_mazes, 1))
    override = np.ascontiguousarray(override, dtype=np.int64)
    if recorder is None:
        _run_segment(world, stop, keys, scorer, jam, convoy, idle, patience, override, tables, Recorder(0), False)
        return
    per_step = world.num_mazes * world.num_agents
    chunk = max(1, RECORD_ROWS_PER_SEGMENT // per_step)
    while world.t < stop and not world.done.all():
        segment_stop = min(stop, world.t + chunk)
        recorder.reserve(per_step * (segment_stop - world.t))
        _run_segment(world, segment_stop, keys, scorer, jam, convoy, idle, patience, override, tables, recorder, True)


def _run_segment(world, stop, keys, scorer, jam, convoy, idle, patience, override, tables, recorder, active):
    nbr, cube, patch, ring, _ = tables  # (the signal is 0: compiled episodes play the shared map)
    run_compiled(
        world,
        stop,
        assigned_episodes,
        splitmix64(keys),
        scorer.kind,
        *kernel_weights(scorer.weights),
        world.exists,
        cube,
        patch,
        ring,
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
        override,
        active,
        recorder.meta,
        recorder.options,
        recorder.features,
        recorder.count,
    )


# -- the policy turn with claims ---------------------------------------------------------
@step_kernel
def _rule_score(kind, nbr, explored_b, exists_b, here, d, key, t, k, i, draws_b):
    """``pocket_policy.scores`` (minus the rank plus the draw in [0, 0.5)) or
    ``first_unexplored_policy.scores`` (the explorer's draw), in float64 as numpy computes them."""
    if kind == RANDOM_RULE:
        return np.float64(draws_b[i, d] >> np.uint64(11))
    rank = _pocket_rank(nbr, explored_b, exists_b, nbr[here, d], kind == POCKET_RULE)
    draw = tie_draw(key, t + POLICY_STREAM, k * 6, i * 6 + d)
    return np.float64(draw >> np.uint64(11)) / np.float64(1 << 54) - np.float64(rank)


@njit(cache=True)
def _record(meta, options, features, count, b, t, i, free, scratch):
    """Append one decision to the recorder's buffers (room reserved by ``Recorder.reserve``)."""
    n = count[0]
    meta[n, 0], meta[n, 1], meta[n, 2] = b, t, i
    options[n, :] = free
    features[n, :, :] = scratch[0]
    count[0] = n + 1


@njit(cache=True)
def _claimed_turn(
    kind, weights, tables, nbr, open_b, explored_b, exists_b, occupied_b, pos_b, active_b, idle_b, patience,
    key, t, b, draws_b, override_b, recorder, sides, free, claimed, still, features, acc, h1, h2, out_b, idle_turn_b,
):  # fmt: skip
    """Rule 1 with claims (``claimed_choices``) for maze ``b``: ``out_b`` and ``still`` (deciding
    after the claims) of every agent, ``sides[i]`` its open unexplored sides; records the
    decisions with two or more free sides when ``recorder[0]``."""
    w1t, b1, w2t, b2, w3, b3 = weights
    cube, patch, ring = tables
    k = pos_b.shape[0]
    for i in range(k):
        out_b[i], idle_turn_b[i], still[i] = -1, False, False
        if not active_b[i]:
            continue
        here, n_sides, n_free = pos_b[i], 0, 0
        for d in range(6):
            m = nbr[here, d]
            sides[i, d] = (m >= 0) and open_b[here, d] and not explored_b[m]
            n_sides += sides[i, d]
            free[d] = sides[i, d] and not claimed[m]
            n_free += free[d]
        if n_sides == 0 or idle_b[i] >= patience or n_free == 0:
            continue  # not deciding, or every cell it could take is claimed: assisted
        still[i] = True
        move = override_b[2]
        forced = override_b[0] == t and override_b[1] == i and 0 <= move < 6 and free[move]
        scored = False
        if n_free >= 2 and (recorder[0] or kind == NETWORK) and not forced:
            agent_features(nbr, cube, patch, ring, 0.0, explored_b, exists_b, open_b, occupied_b, pos_b, i, features, 0)
            scored = True
        if n_free >= 2 and recorder[0]:
            if not scored:
                agent_features(
                    nbr, cube, patch, ring, 0.0, explored_b, exists_b, open_b, occupied_b, pos_b, i, features, 0
                )
            _record(recorder[1], recorder[2], recorder[3], recorder[4], b, t, i, free, features)
        best = -1
        if forced:
            best = move
        elif n_free == 1:
            for d in range(6):
                best = d if free[d] else best
        else:
            top = -np.inf
            for d in range(6):
                if not free[d]:
                    continue
                if kind == NETWORK:
                    score = np.float64(move_q(features[0, d], w1t, b1, w2t, b2, w3, b3, acc, h1, h2))
                else:
                    score = _rule_score(kind, nbr, explored_b, exists_b, here, d, key, t, k, i, draws_b)
                if best < 0 or score > top:
                    best, top = d, score
        out_b[i] = best
        claimed[nbr[here, best]] = True
        idle_turn_b[i] = not sides[i, best]
    for i in range(k):  # the claims hold for this step only
        if still[i]:
            claimed[nbr[pos_b[i], out_b[i]]] = False


# -- rule 3: coordinated assistance --------------------------------------------------------
@njit(cache=True)
def _full_columns(
    nbr, open_b, explored_b, pos_b, assisted, agents, blocked, reserved, mark, cells, dist, queue, matrix
):
    """``_full_costs``: every frontier cell not blocked (cell order) into ``cells`` and the
    assisted agents' costs (distance, ``FAR`` unreached, plus the reserve penalty) into
    ``matrix``; returns the number of cells."""
    n = nbr.shape[0]
    for c in range(n):
        if explored_b[c]:
            for d in range(6):
                m = nbr[c, d]
                if m >= 0 and open_b[c, d] and not explored_b[m]:
                    mark[m] = True
    count = 0
    for c in range(n):
        if mark[c]:
            mark[c] = False
            if not blocked[c]:
                cells[count] = c
                count += 1
    for a in range(agents):
        row = dist[0]
        row[:] = -1
        _bfs_distances(nbr, open_b, explored_b, pos_b[assisted[a]], blocked, row, queue[0], -1)
        for col in range(count):
            c = cells[col]
            matrix[a, col] = (FAR if row[c] < 0 else row[c]) + RESERVED_COST * reserved[c]
        row[:] = -1
    return count


@step_kernel
def _stop_bounds(explored_b, assisted, agents, reserved, memory, memory_dist, memory_n, bounds):
    """``bounds[i]``: an upper bound of the level at which assisted agent ``i``'s search meets
    ``agents`` unreserved frontier cells (-1: none known). Its search of the last step met
    ``memory[i, :memory_n[i]]`` (unreserved frontier cells, by distance ``memory_dist``); those
    still unexplored and unreserved are at most one step farther now (an agent moves at most
    one cell a step; the known graph only grows), so the ``agents``-th of them bounds it."""
    for i in range(assisted.shape[0]):
        bounds[i] = -1
        if not assisted[i]:
            continue
        valid = 0
        for e in range(memory_n[i]):
            c = memory[i, e]
            if not explored_b[c] and not reserved[c]:
                valid += 1
                if valid == agents:
                    bounds[i] = memory_dist[i, e] + 1
                    break


@step_kernel
def _remember(explored_b, assisted, reserved, dist, queue, reached, memory, memory_dist, memory_n):
    """Keep the first unreserved frontier cells each assisted agent's search met (in queue
    order, so by distance), for :func:`_stop_bounds` of the next step."""
    k = assisted.shape[0]
    for i in range(k):
        memory_n[i] = 0
        if not assisted[i]:
            continue
        for q in range(reached[i]):
            c = queue[i, q]
            if not explored_b[c] and not reserved[c]:
                memory[i, memory_n[i]] = c
                memory_dist[i, memory_n[i]] = dist[i, c]
                memory_n[i] += 1
                if memory_n[i] == k:
                    break


@njit(cache=True)
def _assigned_moves(
    nbr, cube, open_b, explored, b, pos_b, active_b, still, sides, blocked, reserved, candidates, lsap, astar,
    assisted, cells, mark, out_b,
):  # fmt: skip
    """``assigned_assistance`` for maze ``b``'s agents that are active but not deciding
    (``still``): the matched frontier cells, then A*'s first move toward each."""
    cost_b, columns_b, dist, queue, reached, flag, first, lower, bounds, memory, memory_dist, memory_n, which = (
        candidates
    )
    matrix, col4row, lsap_scratch = lsap
    g, parent, path, heap_key, heap_cell = astar
    k = pos_b.shape[0]
    agents = 0
    for i in range(k):
        assisted[i] = active_b[i] and not still[i]
        agents += assisted[i]
        if not assisted[i]:
            memory_n[i] = 0  # (its last search no longer bounds anything)
    if agents == 0:
        return
    explored_b = explored[b]
    for i in range(k):  # cells a deciding agent is next to cost more (it will likely take them)
        if still[i]:
            for d in range(6):
                if sides[i, d]:
                    reserved[nbr[pos_b[i], d]] = True
    _stop_bounds(explored_b, assisted, agents, reserved, memory, memory_dist, memory_n, bounds)
    width = min(nbr.shape[0], 8 * k * k + 16)
    count = candidates_maze(
        nbr, open_b, explored_b, pos_b, assisted, blocked, reserved, RESERVED_COST, width, True, cost_b, columns_b,
        dist, queue, reached, flag, first, lower, bounds, True,
    )  # fmt: skip
    _remember(explored_b, assisted, reserved, dist, queue, reached, memory, memory_dist, memory_n)
    full = count < 0
    a = 0  # which[:agents]: the assisted agents, in index order
    for i in range(k):
        if assisted[i]:
            which[a] = i
            a += 1
    if count > 0:
        for a in range(agents):
            for col in range(count):
                matrix[a, col] = cost_b[which[a], col]
                cells[col] = columns_b[col]
    elif full:
        candidates_clear(dist, queue, reached)
        count = _full_columns(
            nbr, open_b, explored_b, pos_b, which, agents, blocked, reserved, mark, cells, dist, queue, matrix
        )
    for i in range(k):
        if still[i]:
            for d in range(6):
                if sides[i, d]:
                    reserved[nbr[pos_b[i], d]] = False
    if count == 0:
        candidates_clear(dist, queue, reached)
        return
    assign_into(matrix[:agents, :count], col4row, lsap_scratch)
    for a in range(agents):
        col = col4row[a]
        if col < 0:  # more agents than cells: the unmatched head to their cheapest cell
            col = 0
            for c in range(1, count):
                col = c if matrix[a, c] < matrix[a, col] else col
        i, target = which[a], cells[col]
        if not full and dist[i, target] > 0 and first[i, target] >= 0:  # every shortest path starts so: A*'s too
            out_b[i] = first[i, target]
        elif _next_door(nbr, open_b, explored, b, pos_b[i], target, blocked, path, 0):  # A*'s path, no search
            out_b[i] = _direction(nbr, pos_b[i], target)
        else:
            out_b[i] = _astar_first_move(
                nbr, cube, open_b, explored, b, pos_b[i], target, blocked, g, parent, heap_key, heap_cell, path
            )
    candidates_clear(dist, queue, reached)


# -- whole episodes ----------------------------------------------------------------------
@njit(cache=True, nogil=True)  # rollouts play batches on several threads (learner/rollouts.py)
def assigned_episodes(
    state, t0, stop, goal, max_steps, coverage, history, record, mixed_keys, kind, w1, b1, w2, b2, w3, b3,
    exists, cube, patch, ring, patience, stall_limit, streak, idle, stall, last_count, path, path_len,
    failed_seen, convoy_steps, override, recording, rec_meta, rec_options, rec_features, rec_count,
):  # fmt: skip
    """Whole episodes of the assigned explorers (kernel of :func:`bamax.world.lockstep.run_compiled`):
    each maze from step ``t0`` to its end or ``stop``; returns each one's last step. The explorer's
    state (jam ``streak``, ``idle``, the convoy's arrays) is updated in place, as in
    :func:`bamax.explorers.frontier_episodes.frontier_episodes`."""
    (
        nbr, open_sides, pos, occupied, explored, _, _, _, _, _, explored_count, _, explored_reachable,
        reachable_count, done, completed, steps, end_reason, failed, _,
    ) = state  # fmt: skip
    b_count, k = pos.shape
    n = nbr.shape[0]
    weights, tables = (w1, b1, w2, b2, w3, b3), (cube, patch, ring)
    recorder = (recording, rec_meta, rec_options, rec_features, rec_count)
    draws_b = np.empty((k, 6), dtype=np.uint64)
    active_b, jammed_b, yielded = np.zeros(k, np.bool_), np.zeros(k, np.bool_), np.zeros(k, np.bool_)
    moved_b, new_cell_b, collided_b = np.zeros(k, np.bool_), np.zeros(k, np.bool_), np.zeros(k, np.bool_)
    idle_turn_b, still, assisted = np.zeros(k, np.bool_), np.zeros(k, np.bool_), np.zeros(k, np.bool_)
    out_b = np.empty(k, dtype=np.int64)
    sides, free = np.zeros((k, 6), np.bool_), np.zeros(6, np.bool_)
    blocked, claimed, reserved, mark = (
        np.zeros(n, np.bool_),
        np.zeros(n, np.bool_),
        np.zeros(n, np.bool_),
        np.zeros(n, np.bool_),
    )
    queue, parent, cells = np.empty(n, np.int64), np.full(n, -2, np.int64), np.empty(n, np.int64)
    features = np.zeros((1, 6, NUM_FEATURES), dtype=np.float32)
    h1, h2 = np.empty(w1.shape[1], dtype=np.float64), np.empty(w2.shape[1], dtype=np.float64)
    acc = np.empty(max(w1.shape[1], w2.shape[1]), dtype=np.float64)
    width = min(n, 8 * k * k + 16)
    c_dist, c_queue, c_reached, c_flag, c_first, lower, bounds = candidates_scratch(n, k)
    memory, memory_dist, memory_n = np.zeros((k, k), np.int64), np.zeros((k, k), np.int64), np.zeros(k, np.int64)
    candidates = (
        np.empty((k, width), np.int64),
        np.empty(width, np.int64),
        c_dist, c_queue, c_reached, c_flag, c_first, lower, bounds, memory, memory_dist, memory_n,
        np.empty(k, np.int64),
    )  # fmt: skip
    lsap = (np.empty((k, max(n, width)), np.float64), np.empty(k, np.int64), assign_scratch(k, max(n, k)))
    g, a_parent, a_path, heap_key, heap_cell = astar_scratch(n)
    astar = (g, a_parent, a_path.reshape(1, n), heap_key, heap_cell)
    last = np.full(b_count, t0, dtype=np.int64)
    for b in range(b_count):
        if done[b]:
            continue
        (
            open_b, pos_b, occupied_b, explored_b, visited_b, in_trip_b, bt_moves_b, bts_b, collisions_b, reachable_b,
            stall_b,
        ) = maze_views(state, b)  # fmt: skip
        failed_b, streak_b, idle_b, exists_b, key = failed[b], streak[b], idle[b], exists[b], mixed_keys[b]
        _agents_now(failed_b, streak_b, active_b, jammed_b)
        lower[:] = 0  # what the searches learn holds while the failed agents stay as they are
        memory_n[:] = 0
        n_failed = 0
        for j in range(k):  # failed agents' cells are walls for every search (nobody fails in here)
            if failed_b[j]:
                blocked[pos_b[j]] = True
                n_failed += 1
        t = t0
        while t < stop:
            _draws_into(key, t, draws_b)
            _claimed_turn(
                kind, weights, tables, nbr, open_b, explored_b, exists_b, occupied_b, pos_b, active_b, idle_b,
                patience, key, t, b, draws_b, override[b], recorder, sides, free, claimed, still, features, acc, h1,
                h2, out_b, idle_turn_b,
            )  # fmt: skip
            _assigned_moves(
                nbr, cube, open_b, explored, b, pos_b, active_b, still, sides, blocked, reserved, candidates, lsap,
                astar, assisted, cells, mark, out_b,
            )  # fmt: skip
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

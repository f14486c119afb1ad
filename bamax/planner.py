"""Graph search on the *known* graph: the backtrack planner of BAMAX and the frontier baselines.

The known graph of a maze is what the agents have revealed together: every explored
cell with its open sides (``World.known_open``). An unexplored cell adjacent to an
explored cell through such an open side is a **frontier target**: it can be reached,
but its own sides are unknown, so searches end there and never pass through it.

Everything here works on flat arrays (``hexgrid.neighbour_table``) with numba kernels,
so one call serves every agent of every maze of a lockstep :class:`~bamax.world.World`:

- :func:`nearest_unexplored_step`: the first move of a shortest path to the nearest
  unexplored cell (the paper's backtrack assistance; an early-exit BFS, which is A*
  with every target at once - a hex-distance heuristic does not help a multi-target
  search, and with unit edges BFS already expands the fewest cells).
- :func:`path_step`: the first move of a shortest known path to one given cell per
  agent (A* with the hex-distance heuristic), used by the BFS explorers' travel legs.
- :func:`known_distances` / :func:`known_distances_batch`: full BFS distances from
  source cells, for the frontier-assignment baselines (minpos, hungarian).
- :func:`frontier_mask`: the frontier cells of every maze.
- :func:`give_way`: the project's rule against agents blocking each other forever
  (idle blockers and cycles of wanted cells step aside), shared by every explorer.

Ties between equally short paths are broken deterministically: neighbours are expanded
in direction order ``0..5`` (or, at the source cell, in a per-agent seeded order when
``keys`` are given), and the first shortest path found wins.

Only the known state is read: ``open_sides`` of a cell is looked at only when that
cell is explored (the private variants pass an agent's own ``visited`` map instead).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .rng import tie_keys
from .world import step_kernel

STAY = -1
UNREACHABLE = -1


# -- kernels ---------------------------------------------------------------------------
@step_kernel
def _nearest_unexplored(nbr, open_sides, known, source, order, blocked, seen, queue, first, depth, lower, bound,
                        learn):
    """Nearest cell not in ``known`` from ``source``: ``(first move, that cell, its distance)``,
    ``(-1, -1, -1)`` if none.

    ``seen`` (all False on entry and on return), ``queue``, ``first`` and ``depth`` are scratch
    arrays of size N. ``blocked`` cells are neither entered nor targeted. Stopping at
    the first unknown cell *generated* is exact: cells leave the queue in order of
    distance, so the first unknown neighbour found is a nearest one. ``bound = -1`` and
    ``learn = False`` give this plain search (``lower`` is not read).

    Pruning, for searches repeated while a map fills in (compiled episodes): ``lower[x]``
    is a lower bound of cell ``x``'s distance to its nearest unknown cell and ``bound >= 0``
    an upper bound of the source's. A cell reached at distance ``j`` with
    ``j + lower[x] > bound`` lies on no shortest path to a nearest unknown cell and is not
    entered. Every cell on such a path keeps its distance and the first move it is reached
    by (the earliest in ``order`` among its shortest paths), so the answer is unchanged.
    With ``learn`` every cell entered at distance ``j`` gets ``lower >= distance - j`` (were
    it nearer an unknown cell, so would the source be). Exploring a cell or blocking one
    never brings an unknown cell nearer, so the bounds stay valid as the map fills in.
    """
    head, tail = 0, 0
    seen[source] = True
    move, found, distance = -1, -1, -1
    for j in range(6):
        d = order[j]
        n = nbr[source, d]
        if n < 0 or not open_sides[source, d] or seen[n] or blocked[n]:
            continue
        if not known[n]:
            move, found, distance = d, n, 1
            break
        if bound >= 0 and 1 + lower[n] > bound:
            continue
        seen[n] = True
        queue[tail] = n
        first[tail] = d
        depth[tail] = 1
        tail += 1
    while found < 0 and head < tail:
        c = queue[head]
        reach = depth[head] + 1
        for d in range(6):
            n = nbr[c, d]
            if n < 0 or not open_sides[c, d] or seen[n] or blocked[n]:
                continue
            if not known[n]:
                move, found, distance = first[head], n, reach
                break
            if bound >= 0 and reach + lower[n] > bound:
                continue
            seen[n] = True
            queue[tail] = n
            first[tail] = first[head]
            depth[tail] = reach
            tail += 1
        head += 1
    if learn:
        far = distance if found >= 0 else nbr.shape[0]  # nothing reachable: farther than any path
        lower[source] = max(lower[source], far)
        for q in range(tail):
            lower[queue[q]] = max(lower[queue[q]], far - depth[q] if found >= 0 else far)
    _clear(seen, queue, tail, source)
    return move, found, distance


@step_kernel
def _clear(seen, queue, tail, source):
    """Reset the scratch ``seen`` flags touched by one search (keeps a search O(visited))."""
    seen[source] = False
    for i in range(tail):
        seen[queue[i]] = False


@njit(cache=True)
def _nearest_batch(nbr, open_sides, known, pos, which, order, blocked):
    """``_nearest_unexplored`` for every agent ``(b, i)`` with ``which[b, i]``.

    ``known`` is ``(B, N)`` (shared map) or ``(B, k, N)`` flattened to ``(B*k, N)``
    by the caller when private maps are used (``private`` layout: row ``b*k+i``).
    """
    b_count, k = pos.shape
    n_cells = nbr.shape[0]
    out = np.full((b_count, k), -1, dtype=np.int64)
    seen = np.zeros(n_cells, dtype=np.bool_)
    queue, first, depth = np.empty(n_cells, np.int64), np.empty(n_cells, np.int64), np.empty(n_cells, np.int64)
    private = known.shape[0] == b_count * k and known.shape[0] != b_count
    for b in range(b_count):
        for i in range(k):
            if not which[b, i]:
                continue
            row = b * k + i if private else b
            out[b, i] = _nearest_unexplored(
                nbr, open_sides[b], known[row], pos[b, i], order[b, i], blocked[b], seen, queue, first, depth, depth,
                -1, False,
            )[0]
    return out


@njit(cache=True)
def _bfs_distances(nbr, open_sides, known, source, blocked, dist, queue, stop_after):
    """Fill ``dist`` (pre-set to -1) with known-graph distances from ``source``.

    Unknown cells get a distance (they are reachable targets) but are not expanded.
    With ``stop_after >= 0`` the search ends once that many unknown cells are reached
    (all frontier cells: farther explored cells then keep -1). Returns how many cells
    were queued: ``queue[:count]`` are exactly the cells given a distance.
    """
    found = 0
    dist[source] = 0
    queue[0] = source
    head, tail = 0, 1
    while head < tail:
        c = queue[head]
        head += 1
        if not known[c]:
            continue
        dc = dist[c] + 1
        for d in range(6):
            n = nbr[c, d]
            if n < 0 or not open_sides[c, d] or dist[n] >= 0 or blocked[n]:
                continue
            dist[n] = dc
            queue[tail] = n
            tail += 1
            if not known[n]:
                found += 1
                if found == stop_after:
                    return tail
    return tail


@njit(cache=True)
def _distances_batch(nbr, open_sides, known, sources, blocked, stop_after):
    """``(B, S, N)`` int32 distances from ``sources`` ``(B, S)`` (negative source: skipped)."""
    b_count, s_count = sources.shape
    n_cells = nbr.shape[0]
    out = np.full((b_count, s_count, n_cells), -1, dtype=np.int32)
    queue = np.empty(n_cells, dtype=np.int64)
    for b in range(b_count):
        for s in range(s_count):
            if sources[b, s] >= 0:
                _bfs_distances(nbr, open_sides[b], known[b], sources[b, s], blocked[b], out[b, s], queue, stop_after[b])
    return out


@step_kernel
def _astar_path(nbr, cube, open_sides, known, row, source, target, blocked, g, parent, heap_key, heap_cell, path,
                path_row):
    """Shortest path ``source -> target`` on the known map ``known[row]`` (A*, hex heuristic),
    written into ``path[path_row]`` (2-D arrays and row numbers: no views, no reference counting).

    Returns the number of moves ``L`` (``path[path_row, :L]`` are the cells after ``source``,
    ending at ``target``), 0 when ``source == target``, -1 when unreachable.
    ``target`` itself may be unknown (a frontier cell): it is entered, never expanded.
    The hex distance is consistent for unit edges, so the first time the target is
    popped its ``g`` is optimal. Scratch: ``g`` of size N+1 (from ``astar_scratch``: stamped,
    see below, never reset), ``parent`` of size N; ``heap_key`` of size 6N+1 (each cell is expanded at
    most once, so at most 6N+1 pushes) and ``heap_cell`` 6 longer (its last 6 entries hold the
    sides one expansion pushes).
    """
    if source == target:
        return 0
    # Heap key (f, then deeper first) = f * scale + (scale - 1 - g): scale is a power of two
    # above N, so a popped entry's g is read back with a mask instead of a division.
    scale = 1
    while scale <= nbr.shape[0]:
        scale <<= 1
    mask = scale - 1
    # Unsigned cell and row indices: numba then adds no negative-index fix-up per access.
    urow, utarget = np.uint64(row), np.uint64(target)
    spare = np.uint64(heap_cell.shape[0] - 6)
    tx, tz = cube[utarget, 0], cube[utarget, 2]
    # g is stamped: g[c] - base is this search's g of c. Each search raises base by scale > any g,
    # so whatever an older search left reads as a huge unsigned number ("not reached") and
    # nothing is reset afterwards. g[N] keeps the last base.
    n_cells = np.uint64(nbr.shape[0])
    base = g[n_cells] + scale
    g[n_cells] = base
    g[np.uint64(source)] = base
    parent[np.uint64(source)] = -1
    # The source is expanded first, without a push and pop: they leave the heap as empty as before.
    key, c, size = np.int64(mask), source, 0
    length = -1
    while True:
        uc = np.uint64(c)
        if c == target:
            length = g[uc] - base
            break
        gc = g[uc] - base
        # (else a stale entry, pushed with a larger g, or a frontier cell: not expanded)
        if mask - (key & mask) <= gc and known[urow, uc]:
            gc += 1
            # The sides to push, gathered without a branch per side (& evaluates every test; n = -1
            # reads cell 0, masked off; a cell this search has not reached has the largest unsigned
            # g) into the heap arrays' spare tail, then pushed in direction order: each side leads
            # to another cell, so the pushes change none of the tests.
            count = np.uint64(0)
            for d in range(6):
                n = nbr[uc, d]
                un = np.uint64(max(n, 0))
                ok = ((n >= 0) & open_sides[uc, d] & (not blocked[un]) & (known[urow, un] | (n == target))
                      & (np.uint64(g[un] - base) > np.uint64(gc)))
                heap_cell[spare + count] = n
                count += np.uint64(ok)
            for j in range(count):
                n = heap_cell[spare + j]
                un = np.uint64(n)
                g[un] = base + gc
                parent[un] = c
                # among equal f prefer the deeper cell (fewer expansions); ties stay deterministic
                f = gc + _hex_to(cube, un, tx, tz)
                size = _heap_push(heap_key, heap_cell, size, f * scale + mask - gc, n)
        if size == 0:
            break
        key, c, size = _heap_pop(heap_key, heap_cell, size)
    if length > 0:
        c = target
        for j in range(length - 1, -1, -1):
            path[path_row, j] = c
            c = parent[np.uint64(c)]
    return length


@step_kernel
def _direction(nbr, src, dst):
    """Direction from ``src`` to the adjacent cell ``dst``; -1 if not adjacent."""
    found = -1
    for d in range(5, -1, -1):  # no early exit: a branch it would mispredict
        found = d if nbr[src, d] == dst else found
    return found


@njit(cache=True)
def _astar_first_move(nbr, cube, open_sides, known, row, source, target, blocked, g, parent, heap_key, heap_cell,
                      path):
    """First move of a shortest path ``source -> target`` on ``known[row]``; -1 if none or already there."""
    length = _astar_path(nbr, cube, open_sides, known, row, source, target, blocked, g, parent, heap_key, heap_cell,
                         path, 0)
    if length <= 0:
        return -1
    return _direction(nbr, source, path[0, 0])


@step_kernel
def _hex_to(cube, a, tx, tz):
    """Hex distance from cell ``a`` to the cell with cube coordinates ``(tx, -tx - tz, tz)``
    (two of the three: cube coordinates sum to 0, so the middle difference is ``-(dx + dz)``)."""
    dx, dz = cube[a, 0] - tx, cube[a, 2] - tz
    return max(abs(dx), abs(dz), abs(dx + dz))


@step_kernel
def _heap_push(heap_key, heap_cell, size, key, cell):
    """Push onto a binary min-heap of int64 keys; returns the new size.

    The new entry climbs by moving parents down into the hole (no swaps): the same
    layout as swapping it up, so ties pop in the same order."""
    i = np.uint64(size)
    while i > 0:
        p = (i - np.uint64(1)) >> np.uint64(1)
        parent_key = heap_key[p]
        if parent_key <= key:
            break
        heap_key[i] = parent_key
        heap_cell[i] = heap_cell[p]
        i = p
    heap_key[i] = key
    heap_cell[i] = cell
    return size + 1


@step_kernel
def _heap_pop(heap_key, heap_cell, size):
    """Pop the smallest key: returns ``(key, cell, new size)``.

    The last entry sinks from the root by moving children up into the hole: the same
    layout as swapping it down."""
    key = heap_key[0]
    cell = heap_cell[0]
    size -= 1
    n = np.uint64(size)
    last_key = heap_key[n]
    last_cell = heap_cell[n]
    i = np.uint64(0)
    while True:
        child = (i << np.uint64(1)) + np.uint64(1)
        if child >= n:
            break
        child_key = heap_key[child]
        if child + np.uint64(1) < n and heap_key[child + np.uint64(1)] < child_key:
            child += np.uint64(1)
            child_key = heap_key[child]
        if last_key <= child_key:
            break
        heap_key[i] = child_key
        heap_cell[i] = heap_cell[child]
        i = child
    heap_key[i] = last_key
    heap_cell[i] = last_cell
    return key, cell, size


@njit(cache=True)
def astar_scratch(n_cells):
    """Scratch arrays of the A* kernels, reused across searches (``g`` starts all -1):
    ``g, parent, path, heap_key, heap_cell`` (sizes: see ``_astar_path``)."""
    return (
        np.full(n_cells + 1, -1, dtype=np.int64), np.empty(n_cells, dtype=np.int64), np.empty(n_cells, dtype=np.int64),
        np.empty(6 * n_cells + 1, dtype=np.int64), np.empty(6 * n_cells + 7, dtype=np.int64),
    )


@njit(cache=True)
def _path_step_batch(nbr, cube, open_sides, known, pos, target, blocked):
    """``_astar_first_move`` for every agent with ``target >= 0``; ``known`` rows as in ``_nearest_batch``."""
    b_count, k = pos.shape
    n_cells = nbr.shape[0]
    out = np.full((b_count, k), -1, dtype=np.int64)
    g, parent, path, heap_key, heap_cell = astar_scratch(n_cells)
    path = path.reshape(1, n_cells)
    private = known.shape[0] == b_count * k and known.shape[0] != b_count
    for b in range(b_count):
        for i in range(k):
            if target[b, i] < 0:
                continue
            row = b * k + i if private else b
            out[b, i] = _astar_first_move(
                nbr, cube, open_sides[b], known, row, pos[b, i], target[b, i], blocked[b],
                g, parent, heap_key, heap_cell, path,
            )
    return out


# -- the give-way rule (shared by every explorer that moves agents through each other) -----
@step_kernel
def _best_direction(draws, allowed):
    """Direction with the largest tie draw among ``allowed`` (6 bools); -1 if none."""
    best, best_d = np.uint64(0), -1
    for d in range(6):
        if allowed[d] and (best_d < 0 or draws[d] > best):
            best, best_d = draws[d], d
    return best_d


@njit(cache=True)
def _give_way(nbr, open_b, occupied_b, pos_b, active_b, out_b, draws_b, yielded_b, jammed_b):
    """Apply the give-way rule to one maze's chosen moves ``out_b`` (in place).

    ``yielded_b[i]`` is set for each agent that steps aside. In a cycle the members
    try in decreasing index order; the first that has a free cell steps aside.
    A ``jammed_b`` agent (blocked several steps running) whose wanted cell is held
    steps aside too - the last resort when a cycle is walled in by other agents.
    """
    k = pos_b.shape[0]
    if not _anyone_blocked(nbr, occupied_b, pos_b, active_b, out_b):
        return  # the common case, decided without allocating anything
    wanted = np.full(k, -1, dtype=np.int64)
    for i in range(k):
        if active_b[i] and out_b[i] >= 0:
            wanted[i] = nbr[pos_b[i], out_b[i]]
    blocker = np.full(k, -1, dtype=np.int64)
    for i in range(k):
        if wanted[i] < 0:
            continue
        for j in range(k):
            if j != i and pos_b[j] == wanted[i] and active_b[j]:
                blocker[i] = j
    idle_blocks = np.zeros(k, dtype=np.bool_)
    in_cycle = np.zeros(k, dtype=np.bool_)
    for i in range(k):
        j = blocker[i]
        if j < 0:
            continue
        if out_b[j] < 0:
            idle_blocks[j] = True
            continue
        c, steps = j, 0
        while c >= 0 and c != i and steps < k:
            c = blocker[c]
            steps += 1
        in_cycle[i] = c == i
    for g in range(k):
        if idle_blocks[g] or (jammed_b[g] and blocker[g] >= 0):
            _step_aside(g, nbr, open_b, occupied_b, pos_b, out_b, draws_b, wanted, yielded_b)
    done = np.zeros(k, dtype=np.bool_)  # cycles already broken (or tried)
    for top in range(k - 1, -1, -1):
        if not in_cycle[top] or done[top]:
            continue
        members = [top]
        c = blocker[top]
        while c != top:
            members.append(c)
            c = blocker[c]
        for c in members:
            done[c] = True
        members.sort()
        for m in range(len(members) - 1, -1, -1):
            if _step_aside(members[m], nbr, open_b, occupied_b, pos_b, out_b, draws_b, wanted, yielded_b):
                break


@step_kernel
def _anyone_blocked(nbr, occupied_b, pos_b, active_b, out_b):
    """Whether some active agent wants the cell of another active agent (else the rule does nothing).

    Only a wanted cell that is ``occupied_b`` is looked up among the agents: most steps
    nobody's is, and then the answer needs no pass over the other agents."""
    k = pos_b.shape[0]
    for i in range(k):
        if active_b[i] and out_b[i] >= 0:
            wanted = nbr[pos_b[i], out_b[i]]
            if wanted >= 0 and occupied_b[wanted]:
                for j in range(k):
                    if j != i and active_b[j] and pos_b[j] == wanted:
                        return True
    return False


@njit(cache=True)
def _step_aside(g, nbr, open_b, occupied_b, pos_b, out_b, draws_b, wanted, yielded_b):
    """Move agent ``g`` to a free cell, one nobody else wants if possible (by tie draws).

    False if every neighbour is walled or held."""
    k = pos_b.shape[0]
    here = pos_b[g]
    allowed = np.zeros(6, dtype=np.bool_)
    for d in range(6):
        n = nbr[here, d]
        ok = n >= 0 and open_b[here, d] and not occupied_b[n]
        if ok:
            for i in range(k):
                if i != g and wanted[i] == n:
                    ok = False
        allowed[d] = ok
    d = _best_direction(draws_b[g], allowed)
    if d < 0:  # no free cell nobody wants: settle for a free cell someone wants
        for e in range(6):
            n = nbr[here, e]
            allowed[e] = n >= 0 and open_b[here, e] and not occupied_b[n]
        d = _best_direction(draws_b[g], allowed)
    if d < 0:
        return False
    out_b[g] = d
    wanted[g] = nbr[here, d]
    yielded_b[g] = True
    return True


# -- public API ------------------------------------------------------------------------
def direction_orders(keys: np.ndarray | None, step: int, batch: int, agents: int) -> np.ndarray:
    """``(B, k, 6)`` int64 direction orders: ``0..5`` without keys, else a seeded permutation."""
    if keys is None:
        return np.broadcast_to(np.arange(6, dtype=np.int64), (batch, agents, 6)).copy()
    draws = tie_keys(np.asarray(keys, dtype=np.uint64), step, (agents, 6))
    return np.argsort(draws, axis=-1, kind="stable").astype(np.int64)


def known_rows(world, private: bool) -> np.ndarray:
    """The map searches treat as known: shared ``explored`` or private ``visited`` rows."""
    if private:
        return world.visited.reshape(world.num_mazes * world.num_agents, world.num_cells)
    return world.explored


def _blocked(world, blocked: np.ndarray | None) -> np.ndarray:
    if blocked is None:
        return np.zeros((world.num_mazes, world.num_cells), dtype=bool)
    return np.ascontiguousarray(blocked, dtype=bool)


def nearest_unexplored_step(
    world,
    which: np.ndarray,
    keys: np.ndarray | None = None,
    private: bool = False,
    blocked: np.ndarray | None = None,
) -> np.ndarray:
    """``(B, k)`` int64: first move toward the nearest unexplored cell, ``STAY`` (-1) otherwise.

    For each agent with ``which[b, i]``, a shortest path runs from its cell through
    explored cells of the known graph to the nearest unexplored cell; the result is
    its first direction. ``STAY`` where ``which`` is False or nothing unexplored is
    reachable. Other agents are not obstacles (the world counts a collision if one is
    in the way) unless their cells are passed in ``blocked`` ``(B, N)``: blocked cells
    are neither entered nor targeted.

    Ties: a BFS expanding neighbours in direction order ``0..5`` - at the agent's own
    cell in a seeded order drawn from ``keys`` (``tie_keys(keys, world.t, (k, 6))``)
    when given - returns the first nearest cell it reaches. With ``private`` the
    known graph is each agent's own map (``world.visited``) instead of the shared one.
    """
    which = np.asarray(which, dtype=bool).reshape(world.num_mazes, world.num_agents)
    order = direction_orders(keys, world.t, world.num_mazes, world.num_agents)
    return _nearest_batch(
        world.nbr, world.open_sides, known_rows(world, private), world.pos, which, order,
        _blocked(world, blocked),
    )


def path_step(
    world,
    target: np.ndarray,
    private: bool = False,
    blocked: np.ndarray | None = None,
) -> np.ndarray:
    """``(B, k)`` int64: first move of a shortest known path to ``target[b, i]`` (-1: none).

    A* with the hex-distance heuristic over the known graph (shared, or each agent's
    own with ``private``); the target may be a frontier cell. ``STAY`` where the target
    is negative, is the agent's own cell, or cannot be reached.
    """
    target = np.asarray(target, dtype=np.int64).reshape(world.num_mazes, world.num_agents)
    from .hexgrid import cube_coords

    cube = cube_coords(world.rows, world.cols).astype(np.int64)
    return _path_step_batch(
        world.nbr, cube, world.open_sides, known_rows(world, private), world.pos, target,
        _blocked(world, blocked),
    )


def known_distances(world, b: int, source_cells, blocked: np.ndarray | None = None) -> np.ndarray:
    """``(n_sources, N)`` int32 BFS distances on maze ``b``'s shared known graph (-1: unreachable).

    Unexplored cells behind known open sides get distances (they are reachable
    targets) but are never passed through; ``blocked`` ``(N,)`` cells are avoided.
    """
    sources = np.asarray(source_cells, dtype=np.int64).reshape(1, -1)
    mask = np.zeros((1, world.num_cells), bool) if blocked is None else np.asarray(blocked, bool).reshape(1, -1)
    never = np.full(1, -1, dtype=np.int64)
    return _distances_batch(world.nbr, world.open_sides[b : b + 1], world.explored[b : b + 1], sources, mask, never)[0]


def known_distances_batch(
    world, sources: np.ndarray, blocked: np.ndarray | None = None, frontier: np.ndarray | None = None
) -> np.ndarray:
    """``(B, S, N)`` int32 distances from ``sources`` ``(B, S)`` (negative: skipped, all -1).

    Given ``frontier`` ``(B, N)`` (:func:`frontier_mask`), each search stops once it has
    reached every frontier cell: the distances *to frontier cells* stay exact, those
    of explored cells beyond stay -1 (what the frontier baselines need, much cheaper).
    """
    sources = np.asarray(sources, dtype=np.int64).reshape(world.num_mazes, -1)
    if frontier is None:
        stop_after = np.full(world.num_mazes, -1, dtype=np.int64)
    else:
        stop_after = np.asarray(frontier, bool).sum(1).astype(np.int64)
    return _distances_batch(world.nbr, world.open_sides, world.explored, sources, _blocked(world, blocked), stop_after)


def frontier_mask(world) -> np.ndarray:
    """``(B, N)`` bool: unexplored cells adjacent to an explored cell through a known open side."""
    return _frontier_kernel(world.nbr, world.open_sides, world.explored)


@njit(cache=True)
def _frontier_kernel(nbr, open_sides, explored):
    b_count, n_cells = explored.shape
    out = np.zeros((b_count, n_cells), dtype=np.bool_)
    for b in range(b_count):
        for c in range(n_cells):
            if not explored[b, c]:
                continue
            for d in range(6):
                n = nbr[c, d]
                if n >= 0 and open_sides[b, c, d] and not explored[b, n]:
                    out[b, n] = True
    return out


@njit(cache=True)
def splitmix64_scalar(x):
    """:func:`bamax.rng.splitmix64` of one uint64, for use inside kernels (same values)."""
    z = x + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(cache=True)
def tie_draw(mixed_key, step, slots, slot):
    """``tie_keys(keys, step, (slots,)).reshape(B, -1)[b, slot]`` where ``mixed_key = splitmix64(keys[b])``.

    Lets a kernel draw only the tie values it needs instead of a full ``(B, slots)`` array.
    """
    counter = np.uint64(step) * np.uint64(slots + 1) + np.uint64(slot)
    return splitmix64_scalar(mixed_key ^ counter)


#: Consecutive blocked steps after which an agent counts as jammed (see :func:`give_way`).
JAM_STEPS = 3


def give_way(world, actions: np.ndarray, keys: np.ndarray, jammed: np.ndarray | None = None) -> np.ndarray:
    """``actions`` ``(B, k)`` with the give-way rule applied (a new array).

    1. An agent that stays (finished or idle) on a cell another agent wants to enter
       steps aside. 2. Agents whose wanted cells form a cycle (two facing each other
       in a corridor, three in a triangle): the highest-index member that can steps
       aside. Stepping aside = moving through an open side of one's own cell into a
       cell that is neither occupied nor wanted by another agent this step (failing
       that, any free cell), chosen by the largest ``tie_keys(keys, world.t, (k, 6))``
       draw; nobody moves if every neighbour is walled or held. Failed agents never move. 3. A ``jammed`` ``(B, k)`` agent
       (its moves failed ``JAM_STEPS`` steps running, see :class:`JamTracker`) whose
       wanted cell is held steps aside as well: a cycle walled in by other agents
       cannot step aside itself, but the seeded side-steps around it free a cell.
    """
    out = np.array(actions, dtype=np.int64).reshape(world.num_mazes, world.num_agents)
    draws = tie_keys(np.asarray(keys, dtype=np.uint64), world.t, (world.num_agents, 6))
    if jammed is None:
        jammed = np.zeros(out.shape, dtype=bool)
    _give_way_batch(world.nbr, world.open_sides, world.occupied, world.pos, world.active, out, draws, jammed)
    return out


class JamTracker:
    """Counts each agent's consecutive failed moves; ``jammed`` after ``JAM_STEPS``."""

    def __init__(self, shape):
        self.streak = np.zeros(shape, dtype=np.int64)

    def update(self, collided: np.ndarray) -> None:
        self.streak = np.where(collided, self.streak + 1, 0)

    @property
    def jammed(self) -> np.ndarray:
        return self.streak >= JAM_STEPS


@njit(cache=True)
def _give_way_batch(nbr, open_sides, occupied, pos, active, out, draws, jammed):
    yielded = np.zeros(pos.shape[1], dtype=np.bool_)
    for b in range(pos.shape[0]):
        _give_way(nbr, open_sides[b], occupied[b], pos[b], active[b], out[b], draws[b], yielded, jammed[b])


# -- whole paths for the convoy rule (bamax.explorers.assisted) ----------------------------
@njit(cache=True)
def _nearest_path(nbr, open_sides, known, source, blocked, parent, queue, path):
    """Shortest known path ``source -> nearest cell not in known``, written into ``path``.

    Returns the number of cells ``L`` in ``path[:L]`` (``path[0] = source``, ``path[L-1]``
    the unexplored target), 0 when no unexplored cell is reachable. Same search and
    tie order (directions ``0..5``) as :func:`_nearest_unexplored` without ``order``;
    ``blocked`` cells are neither entered nor targeted. ``parent`` (all -2 on entry and
    on return), ``queue``, ``path``: scratch of size N.
    """
    parent[source] = -1
    queue[0] = source
    head, tail, found = 0, 1, -1
    while head < tail and found < 0:
        c = queue[head]
        head += 1
        for d in range(6):
            n = nbr[c, d]
            if n < 0 or not open_sides[c, d] or parent[n] != -2 or blocked[n]:
                continue
            parent[n] = c
            queue[tail] = n
            tail += 1
            if not known[n]:
                found = n
                break
    length = 0
    if found >= 0:
        c = found
        while c >= 0:
            path[length] = c
            length += 1
            c = parent[c]
        path[:length] = path[:length][::-1].copy()
    for i in range(tail):
        parent[queue[i]] = -2
    return length


def nearest_unexplored_path(world, b: int, agent: int, blocked: np.ndarray | None = None) -> np.ndarray:
    """Cells of a shortest known path from agent ``agent``'s cell in maze ``b`` to the
    nearest unexplored cell (first entry: its own cell; last: the unexplored cell);
    empty when none is reachable. ``blocked`` ``(N,)`` cells are avoided (failed agents).
    Other agents are not obstacles: the convoy rule pushes them along the path.
    """
    n = world.num_cells
    mask = np.zeros(n, dtype=bool) if blocked is None else np.ascontiguousarray(blocked, dtype=bool).reshape(n)
    parent = np.full(n, -2, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    path = np.empty(n, dtype=np.int64)
    length = _nearest_path(world.nbr, world.open_sides[b], world.explored[b], int(world.pos[b, agent]),
                           mask, parent, queue, path)
    return path[:length].copy()

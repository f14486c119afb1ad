"""BFS on the *known* graph: the backtrack planner of BAMAX, distances, and frontier cells.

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
- :func:`nearest_unexplored_path`: the whole path, for the convoy rule.
- :func:`known_distances` / :func:`known_distances_batch`: full BFS distances from
  source cells, for the frontier-assignment baselines (minpos, hungarian).
- :func:`frontier_mask`: the frontier cells of every maze.

A path to one given cell is A*'s (:mod:`bamax.search.astar`).

Ties between equally short paths are broken deterministically: neighbours are expanded
in direction order ``0..5`` (or, at the source cell, in a per-agent seeded order when
``keys`` are given), and the first shortest path found wins.

Only the known state is read: ``open_sides`` of a cell is looked at only when that
cell is explored (the private variants pass an agent's own ``visited`` map instead).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from bamax.core.rng import tie_keys
from bamax.world.lockstep import World, step_kernel

STAY = -1
UNREACHABLE = -1


# -- kernels ---------------------------------------------------------------------------
@step_kernel
def _nearest_unexplored(nbr, open_sides, known, source, order, blocked, seen, queue, first, depth, lower, bound, learn):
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
                nbr,
                open_sides[b],
                known[row],
                pos[b, i],
                order[b, i],
                blocked[b],
                seen,
                queue,
                first,
                depth,
                depth,
                -1,
                False,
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


# -- public API ------------------------------------------------------------------------
def direction_orders(keys: np.ndarray | None, step: int, batch: int, agents: int) -> np.ndarray:
    """``(B, k, 6)`` int64 direction orders: ``0..5`` without keys, else a seeded permutation."""
    if keys is None:
        return np.broadcast_to(np.arange(6, dtype=np.int64), (batch, agents, 6)).copy()
    draws = tie_keys(np.asarray(keys, dtype=np.uint64), step, (agents, 6))
    return np.argsort(draws, axis=-1, kind="stable").astype(np.int64)


def known_rows(world: World, private: bool) -> np.ndarray:
    """The map searches treat as known: shared ``explored`` or private ``visited`` rows; with
    a finite communication range, "shared" is each agent's own merged map (``world.known``)."""
    if private:
        return world.visited.reshape(world.num_mazes * world.num_agents, world.num_cells)
    if world.known is not None:
        return world.known.reshape(world.num_mazes * world.num_agents, world.num_cells)
    return world.explored


def _blocked(world: World, blocked: np.ndarray | None) -> np.ndarray:
    if blocked is None:
        return np.zeros((world.num_mazes, world.num_cells), dtype=bool)
    return np.ascontiguousarray(blocked, dtype=bool)


def nearest_unexplored_step(
    world: World,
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
        world.nbr,
        world.open_sides,
        known_rows(world, private),
        world.pos,
        which,
        order,
        _blocked(world, blocked),
    )


def known_distances(world: World, b: int, source_cells: np.ndarray, blocked: np.ndarray | None = None) -> np.ndarray:
    """``(n_sources, N)`` int32 BFS distances on maze ``b``'s shared known graph (-1: unreachable).

    Unexplored cells behind known open sides get distances (they are reachable
    targets) but are never passed through; ``blocked`` ``(N,)`` cells are avoided.
    """
    return map_distances(world.nbr, world.open_sides[b], world.explored[b], source_cells, blocked)


def map_distances(
    nbr: np.ndarray, open_sides: np.ndarray, known: np.ndarray, source_cells: np.ndarray, blocked: np.ndarray | None
) -> np.ndarray:
    """:func:`known_distances` on one map given by its arrays (``open_sides`` ``(N, 6)``, ``known``
    ``(N,)``): a merge group's map with a finite communication range, or a maze's shared one."""
    sources = np.asarray(source_cells, dtype=np.int64).reshape(1, -1)
    n_cells = known.shape[0]
    mask = np.zeros((1, n_cells), bool) if blocked is None else np.asarray(blocked, bool).reshape(1, -1)
    never = np.full(1, -1, dtype=np.int64)
    return _distances_batch(nbr, open_sides[None], known[None], sources, mask, never)[0]


def known_distances_batch(
    world: World, sources: np.ndarray, blocked: np.ndarray | None = None, frontier: np.ndarray | None = None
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


def frontier_mask(world: World) -> np.ndarray:
    """``(B, N)`` bool: unexplored cells adjacent to an explored cell through a known open side."""
    return map_frontier(world.nbr, world.open_sides, world.explored)


def map_frontier(nbr: np.ndarray, open_sides: np.ndarray, known: np.ndarray) -> np.ndarray:
    """:func:`frontier_mask` of maps given by their arrays (``known`` ``(M, N)``: one map a row)."""
    return _frontier_kernel(nbr, np.ascontiguousarray(open_sides), np.ascontiguousarray(known))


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


def nearest_unexplored_path(
    world: World, b: int, agent: int, blocked: np.ndarray | None = None, explored: np.ndarray | None = None
) -> np.ndarray:
    """Cells of a shortest known path from agent ``agent``'s cell in maze ``b`` to the
    nearest unexplored cell (first entry: its own cell; last: the unexplored cell);
    empty when none is reachable. ``blocked`` ``(N,)`` cells are avoided (failed agents).
    Other agents are not obstacles: the convoy rule pushes them along the path.
    ``explored`` ``(N,)``: the map to search (default the shared ``world.explored[b]``).
    """
    n = world.num_cells
    mask = np.zeros(n, dtype=bool) if blocked is None else np.ascontiguousarray(blocked, dtype=bool).reshape(n)
    parent = np.full(n, -2, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    path = np.empty(n, dtype=np.int64)
    length = _nearest_path(
        world.nbr,
        world.open_sides[b],
        world.explored[b] if explored is None else np.ascontiguousarray(explored, dtype=bool),
        int(world.pos[b, agent]),
        mask,
        parent,
        queue,
        path,
    )
    return path[:length].copy()

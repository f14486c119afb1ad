"""A* on the *known* graph: the first move of a shortest path to one given cell per agent.

:func:`path_step` serves the BFS explorers' travel legs and every explorer that walks to an
assigned target (``minpos``, ``hungarian``, the coordinated assistance). The heuristic is
the hex distance (consistent for unit edges, so the first pop of the target is optimal);
ties between equally short paths go to the heap's order, which is fixed, so paths are
deterministic. The target itself may be unexplored (a frontier cell): it is entered, never
expanded. Kernels work on preallocated scratch (:func:`astar_scratch`) and write 2-D arrays
by row, so the compiled episodes call them without reference counting.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from bamax.search.bfs import _blocked, known_rows
from bamax.world.lockstep import World, step_kernel


@step_kernel
def _astar_path(
    nbr, cube, open_sides, known, row, source, target, blocked, g, parent, heap_key, heap_cell, path, path_row
):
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
                ok = (
                    (n >= 0)
                    & open_sides[uc, d]
                    & (not blocked[un])
                    & (known[urow, un] | (n == target))
                    & (np.uint64(g[un] - base) > np.uint64(gc))
                )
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
def _astar_first_move(nbr, cube, open_sides, known, row, source, target, blocked, g, parent, heap_key, heap_cell, path):
    """First move of a shortest path ``source -> target`` on ``known[row]``; -1 if none or already there."""
    length = _astar_path(
        nbr, cube, open_sides, known, row, source, target, blocked, g, parent, heap_key, heap_cell, path, 0
    )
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
        np.full(n_cells + 1, -1, dtype=np.int64),
        np.empty(n_cells, dtype=np.int64),
        np.empty(n_cells, dtype=np.int64),
        np.empty(6 * n_cells + 1, dtype=np.int64),
        np.empty(6 * n_cells + 7, dtype=np.int64),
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
                nbr,
                cube,
                open_sides[b],
                known,
                row,
                pos[b, i],
                target[b, i],
                blocked[b],
                g,
                parent,
                heap_key,
                heap_cell,
                path,
            )
    return out


def path_step(
    world: World,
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
    from bamax.maze.hexgrid import cube_coords

    cube = cube_coords(world.rows, world.cols).astype(np.int64)
    return _path_step_batch(
        world.nbr,
        cube,
        world.open_sides,
        known_rows(world, private),
        world.pos,
        target,
        _blocked(world, blocked),
    )

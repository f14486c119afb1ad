"""The maze generators as they were before they were compiled: the test oracle of "bit for bit".

A copy of the Python/numpy/scipy code of ``bamax.maze`` (generator, families, the blob
shape, start cells) at version 0.2.0, kept readable and unchanged so that
``tests/test_maze_compiled.py`` can hold the compiled generators to exactly its walls,
masks and start cells, and ``benchmarks/maze_speed.py`` can time "before". Each
function's docstring in ``bamax.maze`` states the algorithm; this file only restates it.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import minimum_spanning_tree

from bamax.maze.hexgrid import NUM_DIRECTIONS, neighbour_table
from bamax.maze.shapes import shape_mask

FORWARD_DIRECTIONS = (0, 4, 5)
MAZE_STREAM, STARTS_STREAM, SHAPE_STREAM = 0, 1, 2
FAMILIES = ("paper", "perfect", "braid", "rooms", "open")


def opposite(direction):
    return (direction + 3) % 6


def reference_maze(family: str, rows: int, cols: int, seed: int, shape: str = "rect", mask=None):
    """``(walls (rows, cols) uint8, mask (rows, cols) bool)`` of the maze, as 0.2.0 made it."""
    if mask is None:
        mask = blob_mask(rows, cols, seed) if shape == "blob" else shape_mask(shape, rows, cols, seed)
    exists = np.asarray(mask, dtype=bool).reshape(-1)
    nbr = shape_neighbours(rows, cols, exists)
    rng = np.random.default_rng([seed, MAZE_STREAM])
    carve = {"paper": paper, "perfect": wilson_tree, "braid": braid, "rooms": rooms, "open": open_family}[family]
    is_open = carve(nbr, exists, rng)
    bits = (~is_open).astype(np.uint8) << np.arange(NUM_DIRECTIONS, dtype=np.uint8)
    return bits.sum(1, dtype=np.uint8).reshape(rows, cols), np.asarray(mask, dtype=bool)


def reference_starts(rows: int, cols: int, seed: int, num_agents: int, mask=None) -> np.ndarray:
    order = np.random.default_rng([seed, STARTS_STREAM]).permutation(rows * cols)
    if mask is not None:
        order = order[np.asarray(mask, dtype=bool).reshape(-1)[order]]
    return order[:num_agents].astype(np.int32)


def shape_neighbours(rows, cols, exists):
    nbr = neighbour_table(rows, cols)
    if exists is None or exists.all():
        return nbr
    keep = (nbr >= 0) & exists[np.maximum(nbr, 0)] & exists[:, None]
    return np.where(keep, nbr, -1).astype(np.int32)


def blob_mask(rows, cols, seed):
    n = rows * cols
    target = max(2, round(0.6 * n))
    nbr = neighbour_table(rows, cols)
    rng = np.random.default_rng([int(seed), SHAPE_STREAM])
    inside = np.zeros(n, dtype=bool)
    queued = np.zeros(n, dtype=bool)
    border: list[int] = []
    centre = (rows // 2) * cols + cols // 2
    queued[centre] = True
    border.append(centre)
    draws = rng.random(target)
    for i in range(target):
        j = int(draws[i] * len(border))
        cell = border[j]
        border[j] = border[-1]
        border.pop()
        inside[cell] = True
        for other in nbr[cell]:
            if other >= 0 and not queued[other]:
                queued[other] = True
                border.append(int(other))
    return inside.reshape(rows, cols)


# -- paper -----------------------------------------------------------------------------------
def paper(nbr, exists, rng):
    is_open = np.zeros(nbr.shape, dtype=bool)
    tree_row, tree_col = random_spanning_tree(nbr, rng)
    open_edges(nbr, is_open, tree_row, tree_col)
    need = np.minimum(3, (nbr >= 0).sum(1))
    for cell in rng.permutation(len(is_open)):
        missing = need[cell] - is_open[cell].sum()
        if missing <= 0:
            continue
        closed = np.nonzero(~is_open[cell] & (nbr[cell] >= 0))[0]
        for d in rng.permutation(closed)[:missing]:
            is_open[cell, d] = True
            is_open[nbr[cell, d], opposite(d)] = True
    return is_open


def shape_edges(nbr):
    cells, dirs = [], []
    for d in FORWARD_DIRECTIONS:
        inside = np.nonzero(nbr[:, d] >= 0)[0]
        cells.append(inside)
        dirs.append(np.full(len(inside), d))
    return np.concatenate(cells), np.concatenate(dirs)


def random_spanning_tree(nbr, rng, first=None):
    u, d = shape_edges(nbr)
    v = nbr[u, d]
    n = len(nbr)
    weights = rng.permutation(len(u)).astype(np.float64) + 1.0
    if first is not None:
        weights = weights + np.where(first, 0.0, float(len(u)))
    tree = minimum_spanning_tree(coo_matrix((weights, (u, v)), shape=(n, n))).tocoo()
    return tree.row, tree.col


def open_edges(nbr, is_open, a, b):
    hit = nbr[a] == b[:, None]
    d = hit.argmax(1)
    is_open[a, d] = True
    is_open[b, opposite(d)] = True


# -- perfect and braid -----------------------------------------------------------------------
def wilson_tree(nbr, exists, rng):
    is_open = np.zeros(nbr.shape, dtype=bool)
    cells = np.nonzero(exists)[0]
    choices = [[int(m) for m in row if m >= 0] for row in nbr.tolist()]
    in_tree = np.zeros(len(nbr), dtype=bool)
    order = rng.permutation(cells)
    in_tree[order[0]] = True
    exit_to = np.full(len(nbr), -1, dtype=np.int64)
    draws, used = rng.random(4096), 0
    for start in order[1:].tolist():
        cell = start
        while not in_tree[cell]:
            if used == len(draws):
                draws, used = rng.random(4096), 0
            options = choices[cell]
            exit_to[cell] = options[int(draws[used] * len(options))]
            used += 1
            cell = exit_to[cell]
        cell = start
        while not in_tree[cell]:
            in_tree[cell] = True
            nxt = exit_to[cell]
            d = int(np.nonzero(nbr[cell] == nxt)[0][0])
            is_open[cell, d] = True
            is_open[nxt, opposite(d)] = True
            cell = nxt
    return is_open


def braid(nbr, exists, rng):
    is_open = wilson_tree(nbr, exists, rng)
    for cell in rng.permutation(np.nonzero(exists)[0]).tolist():
        if is_open[cell].sum() != 1:
            continue
        closed = np.nonzero(~is_open[cell] & (nbr[cell] >= 0))[0]
        if not len(closed):
            continue
        dead = [d for d in closed if is_open[nbr[cell, d]].sum() == 1]
        pool = dead if dead else closed
        d = int(pool[int(rng.integers(len(pool)))])
        is_open[cell, d] = True
        is_open[nbr[cell, d], opposite(d)] = True
    return is_open


# -- rooms -----------------------------------------------------------------------------------
def rooms(nbr, exists, rng):
    room = room_layout(nbr, exists, rng, 40, 2)
    u, d = shape_edges(nbr)
    v = nbr[u, d]
    inside = (room[u] >= 0) & (room[u] == room[v])
    is_open = np.zeros(nbr.shape, dtype=bool)
    a, b = random_spanning_tree(nbr, rng, first=inside)
    open_edges(nbr, is_open, a, b)
    is_open[u[inside], d[inside]] = True
    is_open[v[inside], opposite(d[inside])] = True
    return is_open


def room_layout(nbr, exists, rng, cells_per_room, radius):
    cells = np.nonzero(exists)[0]
    centres = rng.choice(cells, size=max(1, round(len(cells) / cells_per_room)), replace=False)
    owner = np.full(len(nbr), -1, dtype=np.int64)
    dist = np.full(len(nbr), -1, dtype=np.int64)
    queue: deque[int] = deque()
    for i, c in enumerate(centres.tolist()):
        owner[c], dist[c] = i, 0
        queue.append(c)
    while queue:
        cell = queue.popleft()
        if dist[cell] >= radius:
            continue
        for other in nbr[cell].tolist():
            if other >= 0 and owner[other] < 0:
                owner[other], dist[other] = owner[cell], dist[cell] + 1
                queue.append(other)
    return owner


def reference_layout(rows, cols, seed, shape="rect", mask=None):
    """``rooms``' room number per cell, as 0.2.0's ``RoomsGenerator.layout`` gave it."""
    if mask is None:
        mask = blob_mask(rows, cols, seed) if shape == "blob" else shape_mask(shape, rows, cols, seed)
    exists = np.asarray(mask, dtype=bool).reshape(-1)
    nbr = shape_neighbours(rows, cols, exists)
    return room_layout(nbr, exists, np.random.default_rng([seed, MAZE_STREAM]), 40, 2)


# -- open ------------------------------------------------------------------------------------
def open_family(nbr, exists, rng):
    u, d = shape_edges(nbr)
    v = nbr[u, d]
    is_open = np.zeros(nbr.shape, dtype=bool)
    a, b = random_spanning_tree(nbr, rng)
    open_edges(nbr, is_open, a, b)
    spare = np.nonzero(~is_open[u, d])[0]
    walled = int(np.floor(0.15 * len(spare)))
    opened = rng.permutation(spare)[walled:]
    is_open[u[opened], d[opened]] = True
    is_open[v[opened], opposite(d[opened])] = True
    return is_open

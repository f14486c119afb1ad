"""The paper's maze generator, and the base class of every family (SPEC sections 2 and 9).

:class:`MazeGenerator` (family ``paper``) draws a random spanning tree of the shape's cells
(its edges, :func:`open_spanning_tree`) and then opens more sides until every cell has
``min(3, in-shape neighbours)`` open sides; the other families (:mod:`bamax.maze.families`)
subclass it and replace ``carve``. A maze is a pure function of
``(family, shape, rows, cols, seed)``: the maze draws from ``[seed, _MAZE_STREAM]``, the
start cells from their own stream (:func:`bamax.maze.types.start_cells`).

The carving runs in numba kernels that draw from :mod:`bamax.maze.pcg`, a compiled copy
of ``numpy.random.default_rng([seed, _MAZE_STREAM])``: every draw (``permutation``,
``random``, ``integers``, ``choice``) is the one numpy's ``Generator`` would make, so the
mazes are bit for bit those of the numpy/scipy code they replace (kept as the test oracle
``tests/maze_reference.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from bamax.core.errors import MazeError
from bamax.maze.hexgrid import neighbour_table
from bamax.maze.pcg import int_words, permutation, seeded_state, shuffle, stream_state
from bamax.maze.shapes import CUSTOM, RECT, check_mask, check_shape, shape_mask
from bamax.maze.types import _STARTS_STREAM, MAX_SEED, PAPER, Maze, check_agents, check_seed, shape_neighbours

#: Directions whose neighbour has a larger flat index: each undirected edge once.
FORWARD_DIRECTIONS = (0, 4, 5)
#: Stream tag of the maze of a seed (the starts draw from their own, ``types._STARTS_STREAM``).
_MAZE_STREAM = 0


class MazeGenerator:
    """Family ``paper``, the paper's mazes: ``MazeGenerator(rows, cols)(seed) -> Maze``.

    Algorithm (a pure function of ``(shape, rows, cols, seed)``, explicit seeded RNG;
    "in-shape" edges join two existing cells, on ``rect`` every in-grid edge):

    1. **Random spanning tree.** Every in-shape edge gets a distinct random weight (a
       permutation); the minimum spanning tree of those weights (unique, since weights
       are distinct) is opened. This connects every cell with no cycles.
    2. **Extra openings.** Visiting cells in a random order, a cell with fewer than
       ``min(3, in-shape neighbours)`` open sides opens randomly chosen closed in-shape
       sides until it has enough; each opening also opens the neighbour's matching
       side, so walls stay symmetric. This realises the paper's "more than two sides
       are left open" and gives the mazes loops, so several routes exist.

    Rules (tested): connected, symmetric, ``min(3, in-shape neighbours)`` open sides.

    This class is also the base of every family (:mod:`bamax.maze.families`): it draws the
    shape's mask, builds the shape's neighbour table and the wall bytes; a family
    overrides :meth:`carve` (and ``name``). The maze it returns is trusted: the rules are
    the generator's promise (held by the property tests), so only a maze read from a
    file is validated (:meth:`bamax.maze.Maze.from_dict`).
    """

    name = PAPER

    def __init__(self, rows: int, cols: int, shape: str = RECT, mask: np.ndarray | None = None):
        check_shape(rows, cols)
        self.rows, self.cols = int(rows), int(cols)
        if mask is not None:
            mask = check_mask(mask)
            if mask.shape != (self.rows, self.cols):
                raise MazeError(f"the mask is {mask.shape[0]}x{mask.shape[1]}, the grid {self.rows}x{self.cols}")
            shape = CUSTOM if shape == RECT else shape
        self.shape, self._mask = shape, mask
        if mask is None:
            shape_mask(shape, self.rows, self.cols, 0)  # an unknown or unfitting shape fails now
        # Every shape but blob has one mask for all seeds: its neighbour table is built once.
        self._fixed: tuple[np.ndarray, np.ndarray] | None = None
        if mask is not None or shape != "blob":
            fixed = self.mask_of(0)
            self._fixed = fixed, shape_neighbours(self.rows, self.cols, fixed.reshape(-1))

    def mask_of(self, seed: int) -> np.ndarray:
        """The ``(rows, cols)`` mask of the maze of ``seed`` (only ``blob`` depends on it)."""
        if self._mask is not None:
            return self._mask
        if self._fixed is not None:
            return self._fixed[0]
        return shape_mask(self.shape, self.rows, self.cols, seed)

    def shape_of(self, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """The mask of the maze of ``seed`` and the shape's ``(N, 6)`` neighbour table."""
        if self._fixed is not None:
            return self._fixed
        mask = self.mask_of(seed)
        return mask, shape_neighbours(self.rows, self.cols, mask.reshape(-1))

    def __call__(self, seed: int) -> Maze:
        seed = check_seed(seed)
        mask, nbr = self.shape_of(seed)
        is_open = self.carve(nbr, mask.reshape(-1), stream_state(seed, _MAZE_STREAM))
        walls = walls_from_open(is_open, self.rows, self.cols)
        return Maze.trusted(self.rows, self.cols, walls, seed, self.name, self.shape, mask, is_open)

    def carve(self, nbr: np.ndarray, exists: np.ndarray, state: np.ndarray) -> np.ndarray:
        """``(N, 6)`` bool open sides of a new maze on the shape's neighbour table ``nbr``;
        ``state`` is the maze's random stream (:func:`bamax.maze.pcg.stream_state`)."""
        return carve_paper(nbr, state)


@njit(cache=True)
def carve_paper(nbr, state):
    """The paper's maze: a random spanning tree, then the extra openings (class docstring)."""
    is_open = np.zeros(nbr.shape, dtype=np.bool_)
    u, d = shape_edges(nbr)
    open_spanning_tree(nbr, is_open, u, d, np.zeros(0, dtype=np.bool_), state)
    open_extra_sides(nbr, is_open, state)
    return is_open


def paper_mazes(rows: int, cols: int, seeds: np.ndarray, num_agents: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Many ``rect`` paper mazes and their start cells in one compiled call.

    Returns ``open_sides`` ``(M, N, 6)`` bool, ``walls`` ``(M, N)`` uint8 and ``starts``
    ``(M, k)`` int64 of the ``M`` seeds: bit for bit ``MazeGenerator(rows, cols)(seed)``'s
    ``open_sides`` and ``walls`` and ``start_cells(rows, cols, seed, k)`` (a test holds it).
    For ``bamax.vector_env``'s auto-resets, where a Python call, a ``Generator`` state and a
    :class:`Maze` per maze cost more than carving it.
    """
    check_shape(rows, cols)
    seeds = np.asarray(seeds)
    if seeds.ndim != 1 or not np.issubdtype(seeds.dtype, np.integer):
        raise MazeError(f"seeds must be a 1-D integer array, got {seeds.dtype} {seeds.shape}")
    if seeds.size and (seeds.min() < 0 or seeds.max() > MAX_SEED):
        check_seed(int(seeds.min() if seeds.min() < 0 else seeds.max()))  # names the bad seed
    check_agents(num_agents, rows * cols)
    return _paper_mazes(neighbour_table(rows, cols), seeds.astype(np.int64), int(num_agents))


@njit(cache=True)
def _paper_mazes(nbr, seeds, num_agents):
    """:func:`paper_mazes`' kernel: :func:`paper_maze_into` per seed."""
    count, n = len(seeds), len(nbr)
    is_open = np.zeros((count, n, 6), dtype=np.bool_)
    walls = np.empty((count, n), dtype=np.uint8)
    starts = np.empty((count, num_agents), dtype=np.int64)
    u, d = shape_edges(nbr)
    for j in range(count):
        paper_maze_into(nbr, u, d, seeds[j], is_open[j], walls[j], starts[j])
    return is_open, walls, starts


@njit(cache=True)
def paper_maze_into(nbr, u, d, seed, is_open, walls, starts):
    """The ``rect`` paper maze of ``seed`` written into given rows, for kernels that start new
    episodes in place: ``is_open`` ``(N, 6)`` its open sides, ``walls`` ``(N,)`` its wall bytes,
    ``starts`` ``(k,)`` its first ``k`` start cells. ``u, d = shape_edges(nbr)``, computed once
    per grid. ``carve_paper`` on the seed's maze stream, then the permutation of its starts
    stream, as ``MazeGenerator(rows, cols)(seed)`` and ``start_cells`` draw them."""
    for cell in range(len(nbr)):  # element loops: slice assignments cost seconds to compile
        for side in range(6):
            is_open[cell, side] = False
    words = np.empty(4, dtype=np.uint32)
    pair = np.empty(2, dtype=np.int64)
    pair[0], pair[1] = seed, _MAZE_STREAM
    state = seeded_state(int_words(pair, words))
    open_spanning_tree(nbr, is_open, u, d, np.zeros(0, dtype=np.bool_), state)
    open_extra_sides(nbr, is_open, state)
    bits = _walls(is_open)
    for cell in range(len(nbr)):
        walls[cell] = bits[cell]
    pair[1] = _STARTS_STREAM
    order = permutation(seeded_state(int_words(pair, words)), len(nbr))
    for i in range(len(starts)):
        starts[i] = order[i]


@njit(cache=True)
def open_extra_sides(nbr, is_open, state):
    """Step 2: cells in random order (all grid cells) open random closed sides up to
    ``min(3, in-shape neighbours)``; the closed sides are shuffled whole (numpy's
    ``permutation(closed)[:missing]``), so the draws are those of the numpy code."""
    closed = np.empty(6, dtype=np.int64)
    for cell in permutation(state, len(nbr)):
        neighbours, have, count = 0, 0, 0
        for d in range(6):
            if nbr[cell, d] >= 0:
                neighbours += 1
                if is_open[cell, d]:
                    have += 1
                else:
                    closed[count] = d
                    count += 1
        missing = min(3, neighbours) - have
        if missing <= 0:
            continue
        shuffle(state, closed[:count])
        for i in range(missing):
            open_side(nbr, is_open, cell, closed[i])


@njit(cache=True)
def open_side(nbr, is_open, cell, d):
    """Open side ``d`` of ``cell`` and the matching side of its neighbour (walls stay symmetric)."""
    is_open[cell, d] = True
    is_open[nbr[cell, d], (d + 3) % 6] = True


@njit(cache=True)
def shape_edges(nbr):
    """Every in-shape edge once, as ``(cells, directions)``: direction E, then SW, then SE,
    cells ascending within each (the edge order the weights are drawn in)."""
    count = 0
    for d in (0, 4, 5):
        for cell in range(len(nbr)):
            if nbr[cell, d] >= 0:
                count += 1
    cells = np.empty(count, dtype=np.int64)
    dirs = np.empty(count, dtype=np.int64)
    e = 0
    for d in (0, 4, 5):
        for cell in range(len(nbr)):
            if nbr[cell, d] >= 0:
                cells[e], dirs[e] = cell, d
                e += 1
    return cells, dirs


@njit(cache=True)
def open_spanning_tree(nbr, is_open, u, d, first, state):
    """Open the minimum spanning tree of the edges ``(u, d)`` under random distinct weights.

    Edge ``e`` weighs ``permutation(E)[e]``, plus ``E`` unless ``first[e]`` (``first``
    empty: no edge is first), so ``first`` edges are taken before all others. Distinct
    weights make the tree unique, so Kruskal's algorithm here opens exactly the tree
    that scipy's ``minimum_spanning_tree`` found in the numpy code.
    """
    num_edges = len(u)
    weight = permutation(state, num_edges)
    by_weight = np.full(2 * num_edges, -1, dtype=np.int64)
    for e in range(num_edges):
        late = len(first) == 0 or not first[e]
        by_weight[weight[e] + (num_edges if late else 0)] = e
    root = np.arange(len(nbr))  # union-find forest, union by size, path halving
    size = np.ones(len(nbr), dtype=np.int64)
    missing = 0  # tree edges still to find: one less than the cells of the shape
    for cell in range(len(nbr)):
        for side in range(6):
            if nbr[cell, side] >= 0:
                missing += 1
                break
    missing -= 1
    for k in range(2 * num_edges):
        e = by_weight[k]
        if e < 0:
            continue
        if missing == 0:
            break  # the tree is complete: every later edge would close a loop
        a, b = u[e], nbr[u[e], d[e]]
        while root[a] != a:
            root[a] = root[root[a]]
            a = root[a]
        while root[b] != b:
            root[b] = root[root[b]]
            b = root[b]
        if a != b:
            if size[a] < size[b]:
                a, b = b, a
            root[b] = a
            size[a] += size[b]
            missing -= 1
            open_side(nbr, is_open, u[e], d[e])


@njit(cache=True)
def _walls(is_open):
    walls = np.empty(len(is_open), dtype=np.uint8)
    for cell in range(len(is_open)):
        bits = 0
        for d in range(6):
            if not is_open[cell, d]:
                bits |= 1 << d
        walls[cell] = bits
    return walls


def walls_from_open(is_open: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """``(N, 6)`` open sides -> ``(rows, cols)`` wall bytes."""
    return _walls(is_open).reshape(rows, cols)

"""The paper's maze generator, and the base class of every family (SPEC sections 2 and 9).

:class:`MazeGenerator` (family ``paper``) draws a random spanning tree of the shape's cells
(its edges, :func:`random_spanning_tree`) and then opens more sides until every cell has
``min(3, in-shape neighbours)`` open sides; the other families (:mod:`bamax.maze.families`)
subclass it and replace ``open_sides``. A maze is a pure function of
``(family, shape, rows, cols, seed)``: the maze draws from ``[seed, _MAZE_STREAM]``, the
start cells from their own stream (:func:`bamax.maze.types.start_cells`).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import minimum_spanning_tree

from bamax.core.errors import MazeError
from bamax.maze.hexgrid import NUM_DIRECTIONS, opposite
from bamax.maze.shapes import CUSTOM, RECT, check_mask, check_shape, shape_mask
from bamax.maze.types import PAPER, Maze, check_seed, shape_neighbours

#: Directions whose neighbour has a larger flat index: each undirected edge once.
FORWARD_DIRECTIONS = (0, 4, 5)
#: Stream tag of the maze of a seed (the starts draw from their own, ``types._STARTS_STREAM``).
_MAZE_STREAM = 0


def walls_from_open(is_open: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """``(N, 6)`` open sides -> ``(rows, cols)`` wall bytes."""
    bits = (~is_open).astype(np.uint8) << np.arange(NUM_DIRECTIONS, dtype=np.uint8)
    return bits.sum(1, dtype=np.uint8).reshape(rows, cols)


class MazeGenerator:
    """Family ``paper``, the paper's mazes: ``MazeGenerator(rows, cols)(seed) -> Maze``.

    Algorithm (a pure function of ``(shape, rows, cols, seed)``, explicit ``numpy`` RNG;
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
    overrides :meth:`carve` (and ``name``).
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

    def mask_of(self, seed: int) -> np.ndarray:
        """The ``(rows, cols)`` mask of the maze of ``seed`` (only ``blob`` depends on it)."""
        return self._mask if self._mask is not None else shape_mask(self.shape, self.rows, self.cols, seed)

    def __call__(self, seed: int) -> Maze:
        seed = check_seed(seed)
        mask = self.mask_of(seed)
        exists = mask.reshape(-1)
        nbr = shape_neighbours(self.rows, self.cols, exists)
        rng = np.random.default_rng([seed, _MAZE_STREAM])
        is_open = self.carve(nbr, exists, rng)
        walls = walls_from_open(is_open, self.rows, self.cols)
        return Maze(self.rows, self.cols, walls, seed, self.name, self.shape, mask)

    def carve(self, nbr: np.ndarray, exists: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """``(N, 6)`` bool open sides of a new maze on the shape's neighbour table ``nbr``."""
        is_open = np.zeros(nbr.shape, dtype=bool)
        tree_row, tree_col = random_spanning_tree(nbr, rng)
        open_edges(nbr, is_open, tree_row, tree_col)
        self._open_extra_sides(nbr, is_open, rng)
        return is_open

    @staticmethod
    def _open_extra_sides(nbr: np.ndarray, is_open: np.ndarray, rng: np.random.Generator) -> None:
        need = np.minimum(3, (nbr >= 0).sum(1))
        for cell in rng.permutation(len(is_open)):
            missing = need[cell] - is_open[cell].sum()
            if missing <= 0:
                continue
            closed = np.nonzero(~is_open[cell] & (nbr[cell] >= 0))[0]
            for d in rng.permutation(closed)[:missing]:
                is_open[cell, d] = True
                is_open[nbr[cell, d], opposite(d)] = True


def shape_edges(nbr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every in-shape edge once, as ``(cells, directions)`` (forward directions E, SW, SE)."""
    cells, dirs = [], []
    for d in FORWARD_DIRECTIONS:
        inside = np.nonzero(nbr[:, d] >= 0)[0]
        cells.append(inside)
        dirs.append(np.full(len(inside), d))
    return np.concatenate(cells), np.concatenate(dirs)


def random_spanning_tree(
    nbr: np.ndarray, rng: np.random.Generator, first: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Edges ``(a, b)`` of the minimum spanning tree under random distinct edge weights.

    ``first`` ``(E,)`` bool: edges weighted below all others (taken first, as Kruskal would).
    """
    u, d = shape_edges(nbr)
    v = nbr[u, d]
    n = len(nbr)
    weights = rng.permutation(len(u)).astype(np.float64) + 1.0
    if first is not None:
        weights = weights + np.where(first, 0.0, float(len(u)))
    tree = minimum_spanning_tree(coo_matrix((weights, (u, v)), shape=(n, n))).tocoo()
    return tree.row, tree.col


def open_edges(nbr: np.ndarray, is_open: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:
    """Open the sides joining adjacent cells ``a[i]`` and ``b[i]`` (both ways)."""
    hit = nbr[a] == b[:, None]
    d = hit.argmax(1)
    is_open[a, d] = True
    is_open[b, opposite(d)] = True

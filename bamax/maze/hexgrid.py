"""Hexagonal grid geometry: pointy-top cells in odd-r offset layout (SPEC section 1).

A cell is ``(row, col)`` with row 0 at the top; odd rows are shifted right by half a
cell. Internally cells are flat indices ``row * cols + col`` so that every per-cell
quantity is a plain numpy array; :func:`neighbour_table` gives the six neighbours of
every cell at once (``-1`` where the side faces outside the grid).

Directions, in SPEC order: ``0 E, 1 NE, 2 NW, 3 W, 4 SW, 5 SE``; the opposite of
``d`` is ``(d + 3) % 6``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

DIRECTION_NAMES = ("E", "NE", "NW", "W", "SW", "SE")
NUM_DIRECTIONS = 6

#: ``OFFSETS[row % 2, d] = (d_row, d_col)``: the SPEC's neighbour table.
OFFSETS = np.array(
    [
        [(0, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0)],  # even rows
        [(0, 1), (-1, 1), (-1, 0), (0, -1), (1, 0), (1, 1)],  # odd rows
    ],
    dtype=np.int64,
)
OFFSETS.setflags(write=False)


def opposite(direction: int | np.ndarray) -> int | np.ndarray:
    """The direction that points back: side ``d`` of a cell faces side ``(d+3)%6``."""
    return (direction + 3) % 6


def neighbour(row: int, col: int, direction: int) -> tuple[int, int]:
    """The ``(row, col)`` one step from ``(row, col)`` in ``direction`` (may be off-grid)."""
    d_row, d_col = OFFSETS[row & 1, direction]
    return row + int(d_row), col + int(d_col)


@lru_cache(maxsize=64)
def neighbour_table(rows: int, cols: int) -> np.ndarray:
    """``(rows*cols, 6)`` int32: flat index of each cell's neighbour per direction, -1 off-grid.

    Precomputed once per grid shape (cached, read-only) because every step rule,
    planner and observation looks neighbours up through it.
    """
    r, c = np.divmod(np.arange(rows * cols), cols)
    offsets = OFFSETS[r & 1]  # (N, 6, 2)
    nr = r[:, None] + offsets[..., 0]
    nc = c[:, None] + offsets[..., 1]
    inside = (nr >= 0) & (nr < rows) & (nc >= 0) & (nc < cols)
    table = np.where(inside, nr * cols + nc, -1).astype(np.int32)
    table.setflags(write=False)
    return table


@lru_cache(maxsize=64)
def cube_coords(rows: int, cols: int) -> np.ndarray:
    """``(rows*cols, 3)`` int32 cube coordinates ``(x, y, z)`` with ``x + y + z = 0``."""
    r, c = np.divmod(np.arange(rows * cols), cols)
    x = c - (r - (r & 1)) // 2
    z = r
    cube = np.stack([x, -x - z, z], axis=1).astype(np.int32)
    cube.setflags(write=False)
    return cube


def hex_distance(a: np.ndarray, b: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """Grid (wall-free) hex distance between flat cell indices ``a`` and ``b`` (broadcasts).

    It never exceeds the maze distance, so it is an admissible A* heuristic.
    """
    cube = cube_coords(rows, cols)
    return np.abs(cube[a] - cube[b]).max(axis=-1)


def direction_to(rows: int, cols: int, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Direction from each ``src`` cell to the adjacent ``dst`` cell, or -1 if not adjacent."""
    nbr = neighbour_table(rows, cols)[src]  # (..., 6)
    hit = nbr == np.asarray(dst)[..., None]
    return np.where(hit.any(-1), hit.argmax(-1), -1)


def to_rowcol(index: np.ndarray | int, cols: int) -> np.ndarray:
    """Flat index (any shape) -> array of shape ``(..., 2)`` of ``(row, col)``."""
    r, c = np.divmod(np.asarray(index), cols)
    return np.stack([r, c], axis=-1)


def to_index(rowcol: np.ndarray, cols: int) -> np.ndarray:
    """Array of ``(..., 2)`` ``(row, col)`` -> flat index."""
    rowcol = np.asarray(rowcol)
    return rowcol[..., 0] * cols + rowcol[..., 1]

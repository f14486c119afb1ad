"""Maze shapes (SPEC section 9): which cells of the ``rows x cols`` bounding grid exist.

A shape is a ``(rows, cols)`` bool **mask** (True = the cell exists). Every shape is a
pure function of ``(name, rows, cols, seed)`` (only ``blob`` uses the seed) and is
*valid*: at least two cells, connected through hex adjacency (SPEC section 1).

=========  =================================================================================
name       cells
=========  =================================================================================
rect       every cell of the grid (the paper's mazes)
hexagon    a regular hexagonal board: the cells within hex distance ``R`` of the centre
           cell, ``R`` the largest radius that fits the grid (needs 3x3)
ring       the hexagon with a hexagonal hole: distance ``R//2 < d <= R`` (needs 3x3)
lshape     the grid less its top-right quadrant (``r < rows//2`` and ``c >= cols - cols//2``;
           needs 2x2)
blob       a random connected blob of ``max(2, round(0.6 * cells))`` cells grown from the
           centre (Eden growth: each step adds a uniformly drawn cell of the blob's border),
           drawn from the maze seed
custom     any mask given by the user (:func:`load_mask_file`: text ``#``/``.`` or a PNG)
=========  =================================================================================

The number of cells of a built-in shape depends only on ``(name, rows, cols)``, so a
team size that fits one maze of a shape fits them all.
"""

from __future__ import annotations

from collections import deque
from pathlib import Path

import numpy as np
from numba import njit

from bamax.core.errors import MazeError
from bamax.maze.hexgrid import cube_coords, neighbour_table
from bamax.maze.pcg import next_double, stream_state

SHAPES = ("rect", "hexagon", "ring", "lshape", "blob")
#: The paper's shape, the default of every maze: every cell of the grid.
RECT = "rect"
CUSTOM = "custom"
BLOB_FRACTION = 0.6
#: Stream tag of the blob's random growth (the maze and starts use tags 0 and 1).
_SHAPE_STREAM = 2


def check_shape_name(name: str) -> str:
    if name not in SHAPES:
        raise MazeError(f"unknown shape {name!r}; choose from: {', '.join(SHAPES)} (or --mask FILE)")
    return name


def shape_mask(name: str, rows: int, cols: int, seed: int = 0) -> np.ndarray:
    """``(rows, cols)`` bool mask of the built-in shape ``name`` (read-only)."""
    check_shape_name(name)
    builders = {"rect": _rect, "hexagon": _hexagon, "ring": _ring, "lshape": _lshape}
    mask = _blob(rows, cols, seed) if name == "blob" else builders[name](rows, cols)
    mask.setflags(write=False)
    return mask


def shape_fits(name: str, rows: int, cols: int) -> bool:
    """Whether the built-in shape can be drawn in a ``rows x cols`` grid."""
    try:
        shape_mask(name, rows, cols, 0)
    except MazeError:
        return False
    return True


def cell_count(name: str, rows: int, cols: int) -> int:
    """Cells of the built-in shape on this grid (the same for every seed)."""
    return int(shape_mask(name, rows, cols, 0).sum())


def _rect(rows: int, cols: int) -> np.ndarray:
    return np.ones((rows, cols), dtype=bool)


def _hex_ball(rows: int, cols: int, shape: str) -> tuple[np.ndarray, int]:
    """Hex distance of every cell to the centre cell and the largest radius that fits."""
    cube = cube_coords(rows, cols).astype(np.int64)
    centre = (rows // 2) * cols + cols // 2
    dist = np.abs(cube - cube[centre]).max(1)
    radius = 0
    while (dist <= radius + 1).sum() == 3 * (radius + 1) * (radius + 2) + 1:
        radius += 1
    if radius < 1:
        raise MazeError(f"shape {shape} needs a grid of at least 3x3, got {rows}x{cols}")
    return dist.reshape(rows, cols), radius


def _hexagon(rows: int, cols: int) -> np.ndarray:
    dist, radius = _hex_ball(rows, cols, "hexagon")
    return dist <= radius


def _ring(rows: int, cols: int) -> np.ndarray:
    dist, radius = _hex_ball(rows, cols, "ring")
    return (dist <= radius) & (dist > radius // 2)


def _lshape(rows: int, cols: int) -> np.ndarray:
    if rows < 2 or cols < 2:
        raise MazeError(f"shape lshape needs a grid of at least 2x2, got {rows}x{cols}")
    mask = np.ones((rows, cols), dtype=bool)
    mask[: rows // 2, cols - cols // 2 :] = False
    return mask


def _blob(rows: int, cols: int, seed: int) -> np.ndarray:
    n = rows * cols
    if n < 2:
        raise MazeError(f"shape blob needs at least 2 cells, got {rows}x{cols}")
    target = max(2, round(BLOB_FRACTION * n))  # Python's round: halves to even
    state = stream_state(int(seed), _SHAPE_STREAM)
    return _grow_blob(neighbour_table(rows, cols), (rows // 2) * cols + cols // 2, target, state).reshape(rows, cols)


@njit(cache=True)
def _grow_blob(nbr, centre, target, state):
    """Eden growth from ``centre``: ``target`` times, the border cell at ``int(u * len(border))``
    (``u`` the next double) joins the blob and is replaced in the border list by its last
    entry; the cell's new neighbours are appended in direction order."""
    inside = np.zeros(len(nbr), dtype=np.bool_)
    queued = np.zeros(len(nbr), dtype=np.bool_)
    border = np.empty(len(nbr), dtype=np.int64)
    border[0], size = centre, 1
    queued[centre] = True
    for _ in range(target):
        j = int(next_double(state) * size)
        cell = border[j]
        border[j] = border[size - 1]
        size -= 1
        inside[cell] = True
        for d in range(6):
            other = nbr[cell, d]
            if other >= 0 and not queued[other]:
                queued[other] = True
                border[size] = other
                size += 1
    return inside


# -- validation and files -------------------------------------------------------------------
def check_mask(mask: np.ndarray, what: str = "mask") -> np.ndarray:
    """A valid shape mask (bool, read-only copy) or a :class:`MazeError` saying why not."""
    mask = np.array(mask, dtype=bool)
    if mask.ndim != 2 or 0 in mask.shape:
        raise MazeError(f"{what} must be a non-empty 2-D grid of cells")
    count = int(mask.sum())
    if count == 0:
        raise MazeError(f"{what} is empty: it has no cells")
    if count == 1:
        raise MazeError(f"{what} has only one cell; a maze needs at least two")
    parts = mask_components(mask)
    if parts > 1:
        raise MazeError(f"{what} is disconnected: its cells form {parts} separate parts (hex adjacency)")
    mask.setflags(write=False)
    return mask


def mask_components(mask: np.ndarray) -> int:
    """How many connected parts the mask's cells form (hex adjacency, SPEC section 1)."""
    rows, cols = mask.shape
    nbr = neighbour_table(rows, cols)
    flat = mask.reshape(-1)
    label = np.full(flat.size, -1, dtype=np.int64)
    parts = 0
    for start in np.nonzero(flat)[0]:
        if label[start] >= 0:
            continue
        label[start] = parts
        queue = deque([int(start)])
        while queue:
            cell = queue.popleft()
            for other in nbr[cell]:
                if other >= 0 and flat[other] and label[other] < 0:
                    label[other] = parts
                    queue.append(int(other))
        parts += 1
    return parts


def load_mask_file(path: str | Path) -> np.ndarray:
    """A custom shape from a file: ``.png`` (pixels brighter than half are cells, one pixel
    per cell) or text (one line per row, ``#``/``1`` a cell, ``.``/``0`` none)."""
    path = Path(path)
    if not path.is_file():
        raise MazeError(f"cannot read mask file {path}: no such file")
    mask = _read_png_mask(path) if path.suffix.lower() == ".png" else _read_text_mask(path)

    if max(mask.shape) > MAX_SIDE:
        raise MazeError(
            f"mask file {path} is {mask.shape[0]}x{mask.shape[1]} cells (one pixel or character "
            f"per cell); at most {MAX_SIDE}x{MAX_SIDE} are allowed"
        )
    return check_mask(mask, f"mask file {path}")


def _read_text_mask(path: Path) -> np.ndarray:
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise MazeError(f"cannot read mask file {path}: {getattr(exc, 'strerror', None) or 'not text'}") from None
    lines = [line.strip() for line in text.splitlines()]
    while lines and not lines[-1]:
        lines.pop()
    if not lines:
        raise MazeError(f"mask file {path} is empty: it has no cells")
    widths = {len(line) for line in lines}
    if len(widths) != 1:
        raise MazeError(f"mask file {path}: every row must have the same length (got {sorted(widths)})")
    values = {"#": True, "1": True, ".": False, "0": False}
    for r, line in enumerate(lines):
        bad = next((ch for ch in line if ch not in values), None)
        if bad is not None:
            raise MazeError(f"mask file {path} row {r}: {bad!r} is not a cell ('#' or '1') or none ('.' or '0')")
    return np.array([[values[ch] for ch in line] for line in lines], dtype=bool)


def _read_png_mask(path: Path) -> np.ndarray:
    import imageio.v3 as iio

    try:
        image = np.asarray(iio.imread(path, plugin="pillow"))
    except Exception:  # noqa: BLE001 - any decoder error is a bad file
        raise MazeError(f"mask file {path} is not a readable PNG image") from None
    if image.ndim == 3:
        image = image[..., :3].mean(-1) if image.shape[-1] >= 3 else image[..., 0]
    if image.ndim != 2:
        raise MazeError(f"mask file {path} is not a 2-D image")
    top = 65535 if image.dtype == np.uint16 else (1 if image.dtype == bool else 255)
    return image.astype(np.float64) > top / 2


def mask_to_text(mask: np.ndarray) -> str:
    """The text mask format: ``#`` for a cell, ``.`` for none, one line per row."""
    return "".join("".join("#" if v else "." for v in row) + "\n" for row in np.asarray(mask, bool))


MAX_SIDE = 200


def check_shape(rows: int, cols: int) -> None:
    """Reject grid shapes the project does not support (SPEC: 1..200 each, > 1 cell)."""
    for name, value in (("rows", rows), ("cols", cols)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise MazeError(f"{name} must be an integer, got {value!r}")
        if not 1 <= value <= MAX_SIDE:
            raise MazeError(f"{name} must be between 1 and {MAX_SIDE}, got {value}")
    if rows * cols < 2:
        raise MazeError("a maze needs more than one cell (got 1x1)")

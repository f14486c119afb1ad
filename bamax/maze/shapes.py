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
from bamax.maze.names import SHAPE_NAMES
from bamax.maze.pcg import next_double, stream_state

SHAPES = SHAPE_NAMES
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
def check_mask(mask: object, what: str = "mask") -> np.ndarray:
    """A valid shape mask (bool, read-only copy) or a :class:`MazeError` saying why not.

    Only bool or integer 0/1 arrays are masks: ``np.array(["0", "1"], bool)`` would make
    every non-empty string a cell, and a float or object array is a caller's mistake.
    """
    mask = _as_bool_grid(mask, what)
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


def _as_bool_grid(mask: object, what: str) -> np.ndarray:
    """``mask`` as a bool array if it is bool or integer 0/1, else a :class:`MazeError`."""
    try:
        array = np.asarray(mask)
    except (TypeError, ValueError):  # ragged nested lists
        raise MazeError(f"{what} must be a 2-D grid of 0/1 or bool values") from None
    if array.dtype == bool:
        return np.array(array, dtype=bool)
    if not np.issubdtype(array.dtype, np.integer):
        raise MazeError(f"{what} must hold bool or 0/1 integer values, got dtype {array.dtype}")
    if array.size and not np.isin(array, (0, 1)).all():
        raise MazeError(f"{what} must hold only 0 and 1")
    return array.astype(bool)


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
    per cell) or text (one line per row, ``#``/``1`` a cell, ``.``/``0`` none).

    The file is untrusted (:mod:`bamax.core.untrusted`): a folder, a FIFO or a file over
    :data:`~bamax.core.untrusted.MAX_MASK_BYTES` is refused before it is read, and an
    image's size is checked from its header before a pixel is decoded."""
    from bamax.core.untrusted import MAX_MASK_BYTES, check_readable, read_bytes

    path = check_readable(path, "mask file")
    data = read_bytes(path, "mask file", MAX_MASK_BYTES)
    mask = _read_png_mask(path, data) if path.suffix.lower() == ".png" else _read_text_mask(path, data)
    _check_mask_side(path, mask.shape)
    return check_mask(mask, f"mask file {path}")


def _check_mask_side(path: Path, shape: tuple[int, ...]) -> None:
    if max(shape) > MAX_SIDE:
        raise MazeError(
            f"mask file {path} is {shape[0]}x{shape[1]} cells (one pixel or character "
            f"per cell); at most {MAX_SIDE}x{MAX_SIDE} are allowed"
        )


def _read_text_mask(path: Path, data: bytes) -> np.ndarray:
    """Text rows of ``#``/``1`` and ``.``/``0``; a UTF-8 byte-order mark is dropped."""
    from bamax.core.untrusted import decode_text

    text = decode_text(data, f"mask file {path}")
    lines = [line.strip() for line in text.splitlines()]
    while lines and not lines[-1]:
        lines.pop()
    if not lines:
        raise MazeError(f"mask file {path} is empty: it has no cells")
    _check_mask_side(path, (len(lines), max(len(line) for line in lines)))
    widths = {len(line) for line in lines}
    if len(widths) != 1:
        shown = sorted(widths)[:6]
        raise MazeError(f"mask file {path}: every row must have the same length (got {shown})")
    values = {"#": True, "1": True, ".": False, "0": False}
    for r, line in enumerate(lines):
        bad = next((ch for ch in line if ch not in values), None)
        if bad is not None:
            raise MazeError(f"mask file {path} row {r}: {bad!r} is not a cell ('#' or '1') or none ('.' or '0')")
    return np.array([[values[ch] for ch in line] for line in lines], dtype=bool)


def _read_png_mask(path: Path, data: bytes) -> np.ndarray:
    """One frame of a PNG, its size read from the header before any pixel is decoded.

    Pillow's own decompression-bomb limit is lowered for this read only (to a few times
    the largest mask) and its warning is raised as an error, so a huge or animated image
    costs neither memory nor a line on the terminal.
    """
    import io
    import warnings

    from PIL import Image

    limit = 4 * MAX_SIDE * MAX_SIDE
    saved = Image.MAX_IMAGE_PIXELS
    try:
        Image.MAX_IMAGE_PIXELS = limit
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(io.BytesIO(data), formats=["PNG"]) as opened:
                width, height = opened.size
                _check_mask_side(path, (height, width))
                frames = getattr(opened, "n_frames", 1)
                if frames != 1:
                    raise MazeError(f"mask file {path} is an animated image ({frames} frames); give one frame")
                image: Image.Image = opened
                if image.mode.startswith("I"):  # 16-bit grey
                    image = image.convert("I")
                elif image.mode not in _PLAIN_MODES:  # palette and the rest: as colours
                    image = image.convert("RGBA")
                mode, pixels = image.mode, np.asarray(image)
    except MazeError:
        raise
    except (Image.DecompressionBombError, Image.DecompressionBombWarning):
        raise MazeError(
            f"mask file {path} is an image of more than {limit} pixels (from its header); "
            f"a mask has at most {MAX_SIDE}x{MAX_SIDE}, one pixel per cell"
        ) from None
    except Exception:  # noqa: BLE001 - any decoder error is a bad file
        raise MazeError(f"mask file {path} is not a readable PNG image") from None
    finally:
        Image.MAX_IMAGE_PIXELS = saved
    return _bright(path, pixels, mode)


#: Pillow modes whose pixels are read as they are (others are converted first).
_PLAIN_MODES = ("1", "L", "LA", "RGB", "RGBA")


def _bright(path: Path, image: np.ndarray, mode: str) -> np.ndarray:
    """Pixels brighter than half of their mode's range (colour: the mean of R, G, B)."""
    if image.ndim == 3:
        image = image[..., :3].mean(-1) if image.shape[-1] >= 3 else image[..., 0]
    if image.ndim != 2:
        raise MazeError(f"mask file {path} is not a 2-D image")
    top = 1 if mode == "1" else (65535 if mode.startswith("I") else 255)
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

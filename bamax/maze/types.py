"""Hexagonal mazes: :class:`Maze`, the rules every maze obeys, the ``bamax-maze/2`` file, start cells.

A maze is a ``rows x cols`` array of wall bytes: bit ``d`` of ``walls[r, c]`` set means
a wall on side ``d`` (SPEC section 1's direction order), a **shape** (the mask of cells
that exist, :mod:`bamax.maze.shapes`) and a **family** (the generator's rules,
:mod:`bamax.maze.families`). Every maze, generated or loaded, satisfies SPEC sections 2
and 9 (:func:`validate_walls`): sides facing outside the grid or a missing cell are walls, a
missing cell is walled all round, walls are symmetric and the open sides connect every cell
of the shape. Family ``paper`` (the default) also gives each cell at least
``min(3, in-shape neighbours)`` open sides.

Mazes are made by :func:`bamax.maze.generate_maze` ``(rows, cols, seed, family=, shape=, mask=)``,
the one entry point every command (and the trainer) calls. Files: ``bamax-maze/2`` is
written; ``bamax-maze/1`` (shape ``rect``, family ``paper``) is still read.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

import numpy as np

from bamax.core.errors import MazeError
from bamax.maze.hexgrid import NUM_DIRECTIONS, neighbour_table, opposite
from bamax.maze.names import FAMILY_NAMES as NAMES_OF_FAMILIES
from bamax.maze.pcg import permutation, stream_state
from bamax.maze.shapes import CUSTOM, RECT, SHAPES, check_mask, check_shape, shape_mask

MAZE_FORMAT = "bamax-maze/2"
#: Formats the reader accepts (a ``/1`` file is family ``paper``, shape ``rect``).
READ_FORMATS = ("bamax-maze/1", MAZE_FORMAT)
#: The paper's family, the default of every maze (and of a ``/1`` file).
PAPER = "paper"
#: Stream tag of the starts of a seed (the maze draws from its own, ``generator._MAZE_STREAM``).
_STARTS_STREAM = 1
ALL_WALLS = (1 << NUM_DIRECTIONS) - 1
#: The families a maze file may name (:data:`bamax.maze.families.FAMILIES`; the reader sits
#: below the generators, so the names come from :mod:`bamax.maze.names`).
FAMILY_NAMES = NAMES_OF_FAMILIES
#: Largest seed: seeds feed numpy's int64 arrays (``vector_env``'s ``maze_seeds``).
MAX_SEED = 2**63 - 1


def check_seed(seed: int) -> int:
    """Seeds are integers ``0..2**63 - 1`` (they feed ``numpy.random.SeedSequence`` and int64 arrays)."""
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise MazeError(f"seed must be a non-negative integer, got {repr(seed)[:60]}")
    if seed > MAX_SEED:
        raise MazeError(f"seed must be at most 2**63 - 1, got {seed}")
    return int(seed)


@dataclass(frozen=True, eq=False)
class Maze:
    """One maze: wall bytes ``(rows, cols)`` uint8, its seed, family, shape and cell mask.

    ``mask`` ``(rows, cols)`` bool says which cells exist (default: all, shape ``rect``).
    ``num_cells`` is the bounding grid's ``rows * cols`` (the length of every per-cell
    array); ``cell_count`` is N of SPEC section 9, the cells that exist.
    """

    rows: int
    cols: int
    walls: np.ndarray
    seed: int | None = None
    family: str = PAPER
    shape: str = RECT
    mask: np.ndarray | None = None
    open_sides: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        walls = np.ascontiguousarray(self.walls, dtype=np.uint8)
        walls.setflags(write=False)
        object.__setattr__(self, "walls", walls)
        mask = np.ones(walls.shape, dtype=bool) if self.mask is None else np.array(self.mask, dtype=bool)
        mask.setflags(write=False)
        object.__setattr__(self, "mask", mask)
        bits = (walls.reshape(-1, 1) >> np.arange(NUM_DIRECTIONS, dtype=np.uint8)) & 1
        open_sides = bits == 0
        open_sides.setflags(write=False)
        object.__setattr__(self, "open_sides", open_sides)

    @classmethod
    def trusted(
        cls,
        rows: int,
        cols: int,
        walls: np.ndarray,
        seed: int | None,
        family: str,
        shape: str,
        mask: np.ndarray,
        open_sides: np.ndarray,
    ) -> Maze:
        """A generator's own maze, built without re-deriving what it already holds.

        ``walls`` ``(rows, cols)`` uint8, ``mask`` ``(rows, cols)`` bool (shared, made
        read-only) and ``open_sides`` ``(N, 6)`` bool must agree (the generator's promise,
        held by the property tests); files go through :meth:`from_dict`, which validates.
        """
        maze = object.__new__(cls)
        for array in (walls, mask, open_sides):
            array.setflags(write=False)
        fields: dict[str, object] = dict(rows=rows, cols=cols, walls=walls, seed=seed, family=family, shape=shape)
        fields.update(mask=mask, open_sides=open_sides)
        for name, value in fields.items():
            object.__setattr__(maze, name, value)
        return maze

    @property
    def num_cells(self) -> int:
        """Cells of the bounding grid (``rows * cols``), existing or not."""
        return self.rows * self.cols

    @property
    def exists(self) -> np.ndarray:
        """``(rows * cols,)`` bool: the flat cell mask."""
        assert self.mask is not None  # __post_init__ always sets it
        return self.mask.reshape(-1)

    @property
    def cell_count(self) -> int:
        """N: the cells of the shape (what coverage counts)."""
        assert self.mask is not None  # __post_init__ always sets it
        return int(self.mask.sum())

    @property
    def start_seed(self) -> int:
        """The seed the starts are drawn from: the maze's own, or 0 for a seedless file."""
        return 0 if self.seed is None else self.seed

    def starts(self, num_agents: int) -> np.ndarray:
        """The ``k`` seeded start cells of this maze (SPEC sections 3 and 9)."""
        return start_cells(self.rows, self.cols, self.start_seed, num_agents, self.mask)

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, Maze)
            and (self.rows, self.cols, self.seed, self.family, self.shape)
            == (other.rows, other.cols, other.seed, other.family, other.shape)
            and np.array_equal(self.walls, other.walls)
            and np.array_equal(cast(np.ndarray, self.mask), cast(np.ndarray, other.mask))
        )

    # -- file format -------------------------------------------------------------
    def _head(self) -> dict:
        head = {"format": MAZE_FORMAT, "rows": self.rows, "cols": self.cols}
        if self.seed is not None:
            head["seed"] = self.seed
        head.update(family=self.family, shape=self.shape)
        return head

    def to_dict(self) -> dict:
        data = self._head()
        data["walls"] = self.walls.tolist()
        assert self.mask is not None  # __post_init__ always sets it
        data["mask"] = self.mask.astype(np.uint8).tolist()
        return data

    def to_json(self) -> str:
        """Canonical text: the same maze always gives the same bytes (one row per line)."""
        walls = ",\n  ".join(json.dumps(row) for row in self.walls.tolist())
        assert self.mask is not None  # __post_init__ always sets it
        mask = ",\n  ".join(json.dumps(row) for row in self.mask.astype(np.uint8).tolist())
        return (
            json.dumps(self._head())[:-1] + ',\n "walls": [\n  ' + walls + '\n ],\n "mask": [\n  ' + mask + "\n ]\n}\n"
        )

    def save(self, path: str | Path) -> None:
        from bamax.core.files import atomic_write_text

        atomic_write_text(path, self.to_json())

    @classmethod
    def from_dict(cls, data: object) -> Maze:
        """Build and validate a maze from parsed JSON; any broken rule is a :class:`MazeError`.

        Every field's type is checked before it is used, the ``family`` must be one the
        package knows (:data:`FAMILY_NAMES`) and the ``shape`` label must describe the mask
        (:func:`check_shape_label`): a file cannot make a report print a label its cells deny.
        """
        if not isinstance(data, dict):
            raise MazeError("maze file must hold a JSON object")
        missing = [key for key in ("format", "rows", "cols", "walls") if key not in data]
        if missing:
            raise MazeError(f"maze file lacks key(s): {', '.join(missing)}")
        if not isinstance(data["format"], str) or data["format"] not in READ_FORMATS:
            shown = repr(data["format"])[:60]
            raise MazeError(f"maze format must be one of {', '.join(map(repr, READ_FORMATS))}, got {shown}")
        rows, cols = data["rows"], data["cols"]
        check_shape(rows, cols)
        seed = data.get("seed")
        if seed is not None:
            check_seed(seed)
        array = _int_grid(data["walls"], rows, cols, "walls", ALL_WALLS)
        family, shape, mask = PAPER, RECT, None
        if data["format"] != READ_FORMATS[0]:
            lacking = [key for key in ("family", "shape", "mask") if key not in data]
            if lacking:
                raise MazeError(f"a {MAZE_FORMAT} file needs key(s): {', '.join(lacking)}")
            family, shape = _name(data["family"], "family"), _name(data["shape"], "shape")
            if family not in FAMILY_NAMES:
                raise MazeError(f"unknown maze family {family!r}; choose from: {', '.join(FAMILY_NAMES)}")
            mask = check_mask(_int_grid(data["mask"], rows, cols, "mask", 1).astype(bool), "maze mask")
        validate_walls(array, mask, min_open=family == PAPER)
        if mask is not None:  # the label last: a broken maze is named for what breaks it
            check_shape_label(shape, mask, 0 if seed is None else seed)
        return cls(rows, cols, array, seed, family, shape, mask)

    @classmethod
    def load(cls, path: str | Path) -> Maze:
        """Read and validate a maze file (untrusted: :mod:`bamax.core.untrusted` reads it)."""
        from bamax.core.untrusted import MAX_MAZE_BYTES, read_json

        return cls.from_dict(read_json(path, "maze file", MAX_MAZE_BYTES))


def _name(value: object, what: str) -> str:
    if not isinstance(value, str) or not value or len(value) > 40:
        raise MazeError(f"maze {what} must be a name (a string of 1 to 40 characters), got {repr(value)[:60]}")
    return value


def check_shape_label(shape: str, mask: np.ndarray, seed: int) -> None:
    """A maze file's ``shape`` must be what its mask is: a built-in shape's label only on
    that shape's cells (``blob``: the blob of the file's seed), ``custom`` on any mask."""
    if shape == CUSTOM:
        return
    if shape not in SHAPES:
        raise MazeError(f"unknown maze shape {shape!r}; choose from: {', '.join(SHAPES)}, {CUSTOM}")
    rows, cols = mask.shape
    try:
        expected = shape_mask(shape, rows, cols, seed)
    except MazeError:
        raise MazeError(f"maze shape {shape!r} does not fit a {rows}x{cols} grid") from None
    if not np.array_equal(expected, mask):
        differ = int((expected != mask).sum())
        raise MazeError(
            f"maze shape {shape!r} contradicts the mask: {differ} cell(s) differ from the {shape} shape "
            f"of a {rows}x{cols} grid (label a custom mask 'custom')"
        )


def _int_grid(value: object, rows: int, cols: int, what: str, top: int) -> np.ndarray:
    """A ``rows x cols`` JSON list of integers ``0..top`` as a uint8 array."""
    if not isinstance(value, list) or len(value) != rows:
        raise MazeError(f"{what} must be a list of {rows} rows")
    for r, row in enumerate(value):
        if not isinstance(row, list) or len(row) != cols:
            raise MazeError(f"{what} row {r} must be a list of {cols} integers")
        for c, item in enumerate(row):
            if isinstance(item, bool) or not isinstance(item, int):
                shown = repr(item)[:60]
                raise MazeError(f"{what.rstrip('s')} value at ({r}, {c}) must be an integer, got {shown}")
            if not 0 <= item <= top:
                raise MazeError(f"{what.rstrip('s')} value at ({r}, {c}) must be 0..{top}, got {item}")
    return np.array(value, dtype=np.uint8).reshape(rows, cols)


def shape_neighbours(rows: int, cols: int, exists: np.ndarray | None) -> np.ndarray:
    """``(N, 6)`` neighbour table of the shape: -1 where a side faces outside or a missing
    cell, and all -1 for a missing cell (the plain grid table for ``rect``)."""
    nbr = neighbour_table(rows, cols)
    if exists is None or exists.all():
        return nbr
    exists = np.asarray(exists, dtype=bool).reshape(-1)
    keep = (nbr >= 0) & exists[np.maximum(nbr, 0)] & exists[:, None]
    return np.where(keep, nbr, -1).astype(np.int32)


def validate_walls(walls: np.ndarray, mask: np.ndarray | None = None, min_open: bool = True) -> None:
    """Check every rule of SPEC sections 2 and 9; raise :class:`MazeError` naming the first
    broken one. ``min_open``: the paper family's ``min(3, in-shape neighbours)`` rule."""
    rows, cols = walls.shape
    check_shape(rows, cols)
    exists = np.ones(rows * cols, dtype=bool) if mask is None else np.asarray(mask, dtype=bool).reshape(-1)
    grid = neighbour_table(rows, cols)
    nbr = shape_neighbours(rows, cols, exists)
    flat = walls.reshape(-1).astype(np.int64)
    if (flat < 0).any() or (flat > ALL_WALLS).any():
        raise MazeError("wall values must be 0..63")
    is_open = ((flat[:, None] >> np.arange(NUM_DIRECTIONS)) & 1) == 0
    bad = np.argwhere(is_open & (nbr < 0))
    if len(bad):
        cell, d = bad[0]
        where = divmod(int(cell), cols)
        if not exists[cell]:
            raise MazeError(
                f"cell {where} is outside the mask but open on side {d} (a missing cell is walled all round)"
            )
        if grid[cell, d] >= 0:
            raise MazeError(f"cell {where} is open on side {d}, toward a missing cell (walls contradict the mask)")
        raise MazeError(f"cell {where} is open on side {d}, which faces outside the grid")
    inside_cells, inside_dirs = np.nonzero(nbr >= 0)
    other = nbr[inside_cells, inside_dirs]
    mismatch = is_open[inside_cells, inside_dirs] != is_open[other, opposite(inside_dirs)]
    if mismatch.any():
        i = int(np.argmax(mismatch))
        raise MazeError(
            f"walls are not symmetric: side {inside_dirs[i]} of cell {divmod(int(inside_cells[i]), cols)} "
            f"disagrees with side {opposite(int(inside_dirs[i]))} of cell {divmod(int(other[i]), cols)}"
        )
    if min_open:
        need = np.minimum(3, (nbr >= 0).sum(1))
        short = np.nonzero(is_open.sum(1) < need)[0]
        if len(short):
            cell = int(short[0])
            raise MazeError(f"cell {divmod(cell, cols)} has {int(is_open[cell].sum())} open sides, needs {need[cell]}")
    if _component_count(is_open, nbr, exists) != 1:
        raise MazeError("maze is not connected: some cells cannot be reached from others")


def _component_count(is_open: np.ndarray, nbr: np.ndarray, exists: np.ndarray | None = None) -> int:
    """Connected parts of the existing cells through open sides."""
    from scipy.sparse import coo_matrix  # only when a maze is checked: no scipy at start-up
    from scipy.sparse.csgraph import connected_components

    cells, dirs = np.nonzero(is_open & (nbr >= 0))
    n = len(nbr)
    graph = coo_matrix((np.ones(len(cells)), (cells, nbr[cells, dirs])), shape=(n, n))
    count, label = connected_components(graph, directed=False)
    if exists is None:
        return count
    return len(np.unique(label[exists]))


def check_agents(num_agents: int, num_cells: int) -> int:
    """Agent counts are 1..cells: every agent needs a start cell of its own."""
    if isinstance(num_agents, bool) or not isinstance(num_agents, (int, np.integer)):
        raise MazeError(f"agent count must be an integer, got {num_agents!r}")
    if not 1 <= num_agents <= num_cells:
        raise MazeError(f"agent count must be between 1 and the number of cells ({num_cells}), got {num_agents}")
    return int(num_agents)


def start_cells(rows: int, cols: int, seed: int, num_agents: int, mask: np.ndarray | None = None) -> np.ndarray:
    """``(k,)`` distinct flat start cells, a pure function of ``(mask, rows, cols, seed, k)``.

    They are the first ``k`` existing cells of a seeded permutation of the grid's cells,
    so the starts of ``k`` agents are a prefix of those of ``k + 1`` (and on ``rect``
    they are what they were before shapes existed).
    """
    check_shape(rows, cols)
    order = permutation(stream_state(check_seed(seed), _STARTS_STREAM), rows * cols)
    if mask is not None:
        order = order[np.asarray(mask, dtype=bool).reshape(-1)[order]]
    check_agents(num_agents, len(order))
    return order[:num_agents].astype(np.int32)

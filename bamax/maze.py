"""Hexagonal mazes: the generator, the rules every maze obeys, and the ``bamax-maze/1`` file.

A maze is a ``rows x cols`` array of wall bytes: bit ``d`` of ``walls[r, c]`` set means
a wall on side ``d`` (SPEC section 1's direction order). Every maze, generated or
loaded, satisfies SPEC section 2: sides facing outside are walls, walls are symmetric,
the open sides connect every cell, and each cell has at least
``min(3, in-grid neighbours)`` open sides.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree

from .errors import MazeError
from .hexgrid import NUM_DIRECTIONS, neighbour_table, opposite

MAZE_FORMAT = "bamax-maze/1"
MAX_SIDE = 200
ALL_WALLS = (1 << NUM_DIRECTIONS) - 1
#: Directions whose neighbour has a larger flat index: each undirected edge once.
FORWARD_DIRECTIONS = (0, 4, 5)
#: Stream tags so the maze and the starts of one seed use independent streams.
_MAZE_STREAM, _STARTS_STREAM = 0, 1


def check_shape(rows: int, cols: int) -> None:
    """Reject grid shapes the project does not support (SPEC: 1..200 each, > 1 cell)."""
    for name, value in (("rows", rows), ("cols", cols)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise MazeError(f"{name} must be an integer, got {value!r}")
        if not 1 <= value <= MAX_SIDE:
            raise MazeError(f"{name} must be between 1 and {MAX_SIDE}, got {value}")
    if rows * cols < 2:
        raise MazeError("a maze needs more than one cell (got 1x1)")


def check_seed(seed: int) -> int:
    """Seeds are non-negative integers (they feed ``numpy.random.SeedSequence``)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise MazeError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed)


@dataclass(frozen=True, eq=False)
class Maze:
    """One maze: its shape, wall bytes ``(rows, cols)`` uint8 and (optionally) its seed."""

    rows: int
    cols: int
    walls: np.ndarray
    seed: int | None = None
    open_sides: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        walls = np.ascontiguousarray(self.walls, dtype=np.uint8)
        walls.setflags(write=False)
        object.__setattr__(self, "walls", walls)
        bits = (walls.reshape(-1, 1) >> np.arange(NUM_DIRECTIONS, dtype=np.uint8)) & 1
        open_sides = bits == 0
        open_sides.setflags(write=False)
        object.__setattr__(self, "open_sides", open_sides)

    @property
    def num_cells(self) -> int:
        return self.rows * self.cols

    @property
    def start_seed(self) -> int:
        """The seed the starts are drawn from: the maze's own, or 0 for a seedless file."""
        return 0 if self.seed is None else self.seed

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, Maze)
            and (self.rows, self.cols, self.seed) == (other.rows, other.cols, other.seed)
            and np.array_equal(self.walls, other.walls)
        )

    # -- file format -------------------------------------------------------------
    def to_dict(self) -> dict:
        data = {"format": MAZE_FORMAT, "rows": self.rows, "cols": self.cols}
        data["walls"] = self.walls.tolist()
        if self.seed is not None:
            data["seed"] = self.seed
        return data

    def to_json(self) -> str:
        """Canonical text: the same maze always gives the same bytes (one row per line)."""
        head = {"format": MAZE_FORMAT, "rows": self.rows, "cols": self.cols}
        if self.seed is not None:
            head["seed"] = self.seed
        rows = ",\n  ".join(json.dumps(row) for row in self.walls.tolist())
        return json.dumps(head)[:-1] + ',\n "walls": [\n  ' + rows + "\n ]\n}\n"

    def save(self, path: str | Path) -> None:
        from .io import atomic_write_text

        atomic_write_text(path, self.to_json())

    @classmethod
    def from_dict(cls, data: object) -> Maze:
        """Build and validate a maze from parsed JSON; any broken rule is a :class:`MazeError`."""
        if not isinstance(data, dict):
            raise MazeError("maze file must hold a JSON object")
        missing = [key for key in ("format", "rows", "cols", "walls") if key not in data]
        if missing:
            raise MazeError(f"maze file lacks key(s): {', '.join(missing)}")
        if data["format"] != MAZE_FORMAT:
            raise MazeError(f"maze format must be {MAZE_FORMAT!r}, got {data['format']!r}")
        rows, cols = data["rows"], data["cols"]
        check_shape(rows, cols)
        seed = data.get("seed")
        if seed is not None:
            check_seed(seed)
        walls = data["walls"]
        if not isinstance(walls, list) or len(walls) != rows:
            raise MazeError(f"walls must be a list of {rows} rows")
        for r, row in enumerate(walls):
            if not isinstance(row, list) or len(row) != cols:
                raise MazeError(f"walls row {r} must be a list of {cols} integers")
            for c, value in enumerate(row):
                if isinstance(value, bool) or not isinstance(value, int):
                    raise MazeError(f"wall value at ({r}, {c}) must be an integer, got {value!r}")
                if not 0 <= value <= ALL_WALLS:
                    raise MazeError(f"wall value at ({r}, {c}) must be 0..63, got {value}")
        array = np.array(walls, dtype=np.uint8).reshape(rows, cols)
        validate_walls(array)
        return cls(rows, cols, array, seed)

    @classmethod
    def load(cls, path: str | Path) -> Maze:
        try:
            text = Path(path).read_text()
        except OSError as exc:
            raise MazeError(f"cannot read maze file {path}: {exc.strerror or exc}") from None
        except UnicodeDecodeError:
            raise MazeError(f"maze file {path} is not text (not UTF-8 JSON)") from None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise MazeError(f"maze file {path} is not valid JSON: {exc.msg} (line {exc.lineno})") from None
        return cls.from_dict(data)


def validate_walls(walls: np.ndarray) -> None:
    """Check every rule of SPEC section 2; raise :class:`MazeError` naming the first broken one."""
    rows, cols = walls.shape
    check_shape(rows, cols)
    nbr = neighbour_table(rows, cols)
    flat = walls.reshape(-1).astype(np.int64)
    if (flat < 0).any() or (flat > ALL_WALLS).any():
        raise MazeError("wall values must be 0..63")
    is_open = ((flat[:, None] >> np.arange(NUM_DIRECTIONS)) & 1) == 0
    outside = nbr < 0
    bad = np.argwhere(is_open & outside)
    if len(bad):
        cell, d = bad[0]
        raise MazeError(f"cell {divmod(int(cell), cols)} is open on side {d}, which faces outside the grid")
    inside_cells, inside_dirs = np.nonzero(~outside)
    other = nbr[inside_cells, inside_dirs]
    mismatch = is_open[inside_cells, inside_dirs] != is_open[other, opposite(inside_dirs)]
    if mismatch.any():
        i = int(np.argmax(mismatch))
        raise MazeError(
            f"walls are not symmetric: side {inside_dirs[i]} of cell {divmod(int(inside_cells[i]), cols)} "
            f"disagrees with side {opposite(int(inside_dirs[i]))} of cell {divmod(int(other[i]), cols)}"
        )
    need = np.minimum(3, (~outside).sum(1))
    short = np.nonzero(is_open.sum(1) < need)[0]
    if len(short):
        cell = int(short[0])
        raise MazeError(f"cell {divmod(cell, cols)} has {int(is_open[cell].sum())} open sides, needs {need[cell]}")
    if _component_count(is_open, nbr) != 1:
        raise MazeError("maze is not connected: some cells cannot be reached from others")


def _component_count(is_open: np.ndarray, nbr: np.ndarray) -> int:
    cells, dirs = np.nonzero(is_open)
    n = len(nbr)
    graph = coo_matrix((np.ones(len(cells)), (cells, nbr[cells, dirs])), shape=(n, n))
    return connected_components(graph, directed=False)[0]


class MazeGenerator:
    """Makes the maze of a seed: ``MazeGenerator(rows, cols)(seed) -> Maze``.

    Algorithm (a pure function of ``(rows, cols, seed)``, explicit ``numpy`` RNG):

    1. **Random spanning tree.** Every in-grid edge gets a distinct random weight (a
       permutation); the minimum spanning tree of those weights (unique, since weights
       are distinct) is opened. This connects every cell with no cycles.
    2. **Extra openings.** Visiting cells in a random order, a cell with fewer than
       ``min(3, in-grid neighbours)`` open sides opens randomly chosen closed in-grid
       sides until it has enough; each opening also opens the neighbour's matching
       side, so walls stay symmetric. This realises the paper's "more than two sides
       are left open" and gives the mazes loops, so several routes exist.
    """

    def __init__(self, rows: int, cols: int):
        check_shape(rows, cols)
        self.rows, self.cols = int(rows), int(cols)
        self._nbr = neighbour_table(self.rows, self.cols)
        cells, dirs = [], []
        for d in FORWARD_DIRECTIONS:
            inside = np.nonzero(self._nbr[:, d] >= 0)[0]
            cells.append(inside)
            dirs.append(np.full(len(inside), d))
        self._edge_cell = np.concatenate(cells)
        self._edge_dir = np.concatenate(dirs)

    def __call__(self, seed: int) -> Maze:
        seed = check_seed(seed)
        rng = np.random.default_rng([seed, _MAZE_STREAM])
        n = self.rows * self.cols
        is_open = np.zeros((n, NUM_DIRECTIONS), dtype=bool)
        u = self._edge_cell
        v = self._nbr[u, self._edge_dir]
        weights = rng.permutation(len(u)).astype(np.float64) + 1.0
        tree = minimum_spanning_tree(coo_matrix((weights, (u, v)), shape=(n, n))).tocoo()
        self._open_edges(is_open, tree.row, tree.col)
        self._open_extra_sides(is_open, rng)
        bits = (~is_open).astype(np.uint8) << np.arange(NUM_DIRECTIONS, dtype=np.uint8)
        return Maze(self.rows, self.cols, bits.sum(1, dtype=np.uint8).reshape(self.rows, self.cols), seed)

    def _open_edges(self, is_open: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:
        hit = self._nbr[a] == b[:, None]
        d = hit.argmax(1)
        is_open[a, d] = True
        is_open[b, opposite(d)] = True

    def _open_extra_sides(self, is_open: np.ndarray, rng: np.random.Generator) -> None:
        need = np.minimum(3, (self._nbr >= 0).sum(1))
        for cell in rng.permutation(len(is_open)):
            missing = need[cell] - is_open[cell].sum()
            if missing <= 0:
                continue
            closed = np.nonzero(~is_open[cell] & (self._nbr[cell] >= 0))[0]
            for d in rng.permutation(closed)[:missing]:
                is_open[cell, d] = True
                is_open[self._nbr[cell, d], opposite(d)] = True


def generate_maze(rows: int, cols: int, seed: int) -> Maze:
    """The maze of ``(rows, cols, seed)``."""
    return MazeGenerator(rows, cols)(seed)


def start_cells(rows: int, cols: int, seed: int, num_agents: int) -> np.ndarray:
    """``(k,)`` distinct flat start cells, a pure function of ``(rows, cols, seed, k)``.

    They are the first ``k`` cells of a seeded permutation, so the starts of ``k``
    agents are a prefix of those of ``k + 1``.
    """
    check_shape(rows, cols)
    n = rows * cols
    check_agents(num_agents, n)
    rng = np.random.default_rng([check_seed(seed), _STARTS_STREAM])
    return rng.permutation(n)[:num_agents].astype(np.int32)


def check_agents(num_agents: int, num_cells: int) -> int:
    """Agent counts are 1..cells: every agent needs a start cell of its own."""
    if isinstance(num_agents, bool) or not isinstance(num_agents, (int, np.integer)):
        raise MazeError(f"agent count must be an integer, got {num_agents!r}")
    if not 1 <= num_agents <= num_cells:
        raise MazeError(f"agent count must be between 1 and the number of cells ({num_cells}), got {num_agents}")
    return int(num_agents)

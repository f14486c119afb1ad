"""Maze families (SPEC section 9): the generators' rules, one generator class each.

Every family works on every shape (:mod:`bamax.maze.shapes`) and promises a connected shape
and symmetric walls; a maze is a pure function of ``(family, shape, rows, cols, seed)``.
Each family's docstring states its algorithm and the rules its property tests check.

==========  ==================================================================================
family      character
==========  ==================================================================================
paper       the paper's mazes (:class:`bamax.maze.MazeGenerator`): spanning tree plus openings
            until each cell has ``min(3, in-shape neighbours)`` open sides; dead ends are rare
perfect     a uniform spanning tree (Wilson's algorithm): no loops, many dead ends
braid       ``perfect`` with every dead end removed: loops everywhere, no dead ends
rooms       open rooms joined by doors to tree-like corridors
open        a spanning tree plus all but 15% of the other sides open: few walls
==========  ==================================================================================

:func:`make_generator` builds one: ``make_generator("perfect", 20, 20, "ring")(seed)``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from bamax.core.errors import MazeError
from bamax.maze.generator import MazeGenerator, open_side, open_spanning_tree, shape_edges
from bamax.maze.pcg import bounded, choice_indices, next_double, shuffle, skip_doubles, stream_state
from bamax.maze.shapes import RECT
from bamax.maze.types import PAPER, Maze

#: Wilson's walk draws its doubles in blocks of this many (the numpy code's ``rng.random(4096)``);
#: the unused rest of the last block is skipped, so the draws after it stay where they were.
_DRAW_BLOCK = 4096


class PerfectGenerator(MazeGenerator):
    """Family ``perfect``: a **uniform** random spanning tree of the shape (Wilson 1996).

    Algorithm: put a random existing cell in the tree. For every other existing cell, in
    random order, that is not in the tree yet: walk at random (each step to a uniformly
    drawn in-shape neighbour, remembering only the *last* exit taken from each cell, which
    erases loops) until the walk hits the tree; then add the loop-erased path, opening
    the sides along it. Every spanning tree of the shape is equally likely.

    Rules (tested): connected; exactly ``cells - 1`` open edges (a tree, no loops).
    """

    name = "perfect"

    def carve(self, nbr: np.ndarray, exists: np.ndarray, state: np.ndarray) -> np.ndarray:
        return wilson_tree(nbr, np.flatnonzero(exists), state)


@njit(cache=True)
def wilson_tree(nbr, cells, state):
    """``(N, 6)`` open sides of a uniform spanning tree of ``cells`` (ascending flat indices).

    Each step's neighbour is ``options[int(u * len(options))]`` for the next double ``u``,
    the options being the cell's in-shape neighbours in direction order.
    """
    is_open = np.zeros(nbr.shape, dtype=np.bool_)
    in_tree = np.zeros(len(nbr), dtype=np.bool_)
    exit_dir = np.full(len(nbr), -1, dtype=np.int64)
    options = np.empty(6, dtype=np.int64)
    order = cells.copy()
    shuffle(state, order)  # numpy's permutation(cells)
    in_tree[order[0]] = True
    used = 0
    for start in order[1:]:
        cell = start
        while not in_tree[cell]:
            if used == _DRAW_BLOCK:
                used = 0
            count = 0
            for d in range(6):
                if nbr[cell, d] >= 0:
                    options[count] = d
                    count += 1
            exit_dir[cell] = options[int(next_double(state) * count)]
            used += 1
            cell = nbr[cell, exit_dir[cell]]
        cell = start
        while not in_tree[cell]:
            in_tree[cell] = True
            open_side(nbr, is_open, cell, exit_dir[cell])
            cell = nbr[cell, exit_dir[cell]]
    skip_doubles(state, _DRAW_BLOCK - used)
    return is_open


class BraidGenerator(MazeGenerator):
    """Family ``braid``: a ``perfect`` maze with its dead ends removed (a "braid" maze).

    Algorithm: carve a uniform spanning tree (:class:`PerfectGenerator`), then visit the
    existing cells in random order; a cell with one open side (a dead end) that has
    another in-shape neighbour opens one more side - toward a neighbouring dead end if
    there is one (that removes two dead ends at once), else toward a random closed
    in-shape neighbour. Openings only add sides, so a cell never becomes a dead end again.

    Rules (tested): connected; every cell has at least ``min(2, in-shape neighbours)``
    open sides (only a cell with a single in-shape neighbour can be a dead end).
    """

    name = "braid"

    def carve(self, nbr: np.ndarray, exists: np.ndarray, state: np.ndarray) -> np.ndarray:
        cells = np.flatnonzero(exists)
        is_open = wilson_tree(nbr, cells, state)
        remove_dead_ends(nbr, is_open, cells, state)
        return is_open


@njit(cache=True)
def _open_count(is_open, cell):
    count = 0
    for d in range(6):
        count += is_open[cell, d]
    return count


@njit(cache=True)
def remove_dead_ends(nbr, is_open, cells, state):
    """Braid's second step (class docstring); the side is ``pool[integers(len(pool))]``,
    the pool in direction order."""
    closed = np.empty(6, dtype=np.int64)
    dead = np.empty(6, dtype=np.int64)
    order = cells.copy()
    shuffle(state, order)  # numpy's permutation(cells)
    for cell in order:
        if _open_count(is_open, cell) != 1:
            continue
        num_closed, num_dead = 0, 0
        for d in range(6):
            if nbr[cell, d] >= 0 and not is_open[cell, d]:
                closed[num_closed] = d
                num_closed += 1
                if _open_count(is_open, nbr[cell, d]) == 1:
                    dead[num_dead] = d
                    num_dead += 1
        if num_closed == 0:
            continue
        if num_dead:
            d = dead[bounded(state, num_dead - 1)]
        else:
            d = closed[bounded(state, num_closed - 1)]
        open_side(nbr, is_open, cell, d)


class RoomsGenerator(MazeGenerator):
    """Family ``rooms``: open rooms, joined through doors by tree-like corridors.

    Algorithm:

    1. **Rooms.** ``max(1, round(cells / 40))`` room centres are drawn among the
       existing cells; a breadth-first search from all centres at once gives each cell
       its nearest centre (ties to the centre reached first). The cells within
       distance :attr:`ROOM_RADIUS` (2) of their centre form that centre's room (at most
       19 cells, connected through its BFS tree); every other cell is corridor.
    2. **Open rooms.** Every side between two cells of one room is opened.
    3. **Doors and corridors.** A random spanning tree of the graph whose nodes are the
       rooms (each contracted to one node) and the corridor cells is opened (Kruskal on
       random weights, room-internal edges first). Each opened edge that leaves a room
       is a door; corridor cells form tree-like passages between rooms. The only loops
       are inside rooms.

    Rules (tested, via :meth:`layout`): connected; every side inside a room is open;
    contracting each room to one node leaves a tree (``units - 1`` open edges between
    different units, a unit being a room or a corridor cell).
    """

    name = "rooms"
    ROOM_RADIUS = 2
    CELLS_PER_ROOM = 40

    def carve(self, nbr: np.ndarray, exists: np.ndarray, state: np.ndarray) -> np.ndarray:
        cells = np.flatnonzero(exists)
        return carve_rooms(nbr, cells, self._room_count(len(cells)), self.ROOM_RADIUS, state)

    def _room_count(self, cells: int) -> int:
        return max(1, round(cells / self.CELLS_PER_ROOM))  # Python's round: halves to even

    def layout(self, seed: int) -> np.ndarray:
        """``(N,)`` room number of each cell of the maze of ``seed`` (-1: corridor or missing)."""
        from bamax.maze.generator import _MAZE_STREAM

        mask, nbr = self.shape_of(seed)
        cells = np.flatnonzero(mask)
        state = stream_state(seed, _MAZE_STREAM)
        return room_layout(nbr, cells, self._room_count(len(cells)), self.ROOM_RADIUS, state)


@njit(cache=True)
def room_layout(nbr, cells, rooms, radius, state):
    """Room number per cell (-1 corridor/missing): cells within ``radius`` of their nearest
    of ``rooms`` centres, drawn as numpy's ``choice(cells, rooms, replace=False)``."""
    centres = cells[choice_indices(state, len(cells), rooms)]
    owner = np.full(len(nbr), -1, dtype=np.int64)
    dist = np.full(len(nbr), -1, dtype=np.int64)
    queue = np.empty(len(nbr), dtype=np.int64)
    tail = 0
    for i in range(len(centres)):
        owner[centres[i]], dist[centres[i]] = i, 0
        queue[tail] = centres[i]
        tail += 1
    head = 0
    while head < tail:
        cell = queue[head]
        head += 1
        if dist[cell] >= radius:
            continue
        for d in range(6):
            other = nbr[cell, d]
            if other >= 0 and owner[other] < 0:
                owner[other], dist[other] = owner[cell], dist[cell] + 1
                queue[tail] = other
                tail += 1
    return owner


@njit(cache=True)
def carve_rooms(nbr, cells, rooms, radius, state):
    """Rooms' steps 1-3 (class docstring): the layout, the tree with room edges first, the rooms opened."""
    room = room_layout(nbr, cells, rooms, radius, state)
    u, d = shape_edges(nbr)
    inside = np.empty(len(u), dtype=np.bool_)
    for e in range(len(u)):
        inside[e] = room[u[e]] >= 0 and room[u[e]] == room[nbr[u[e], d[e]]]
    is_open = np.zeros(nbr.shape, dtype=np.bool_)
    open_spanning_tree(nbr, is_open, u, d, inside, state)
    for e in range(len(u)):
        if inside[e]:
            open_side(nbr, is_open, u[e], d[e])
    return is_open


class OpenGenerator(MazeGenerator):
    """Family ``open``: few walls - a random spanning tree plus most other sides open.

    Algorithm: open a random spanning tree (as step 1 of ``paper``), then close exactly
    ``floor(0.15 * (E - (cells - 1)))`` of the other ``E - (cells - 1)`` in-shape edges,
    drawn uniformly, and open the rest. The tree keeps it connected.

    Rules (tested): connected; exactly ``floor(0.15 * (E - cells + 1))`` walls between
    existing cells.
    """

    name = "open"
    WALL_FRACTION = 0.15

    def carve(self, nbr: np.ndarray, exists: np.ndarray, state: np.ndarray) -> np.ndarray:
        return carve_open(nbr, self.WALL_FRACTION, state)


@njit(cache=True)
def carve_open(nbr, wall_fraction, state):
    """Open's algorithm (class docstring): the walled edges are the first
    ``floor(fraction * spare)`` of a permutation of the spare edges (in edge order)."""
    u, d = shape_edges(nbr)
    is_open = np.zeros(nbr.shape, dtype=np.bool_)
    open_spanning_tree(nbr, is_open, u, d, np.zeros(0, dtype=np.bool_), state)
    spare = np.empty(len(u), dtype=np.int64)
    count = 0
    for e in range(len(u)):
        if not is_open[u[e], d[e]]:
            spare[count] = e
            count += 1
    spare = spare[:count]
    shuffle(state, spare)  # numpy's permutation(spare)
    for e in spare[int(np.floor(wall_fraction * count)) :]:
        open_side(nbr, is_open, u[e], d[e])
    return is_open


FAMILY_CLASSES = {
    cls.name: cls for cls in (MazeGenerator, PerfectGenerator, BraidGenerator, RoomsGenerator, OpenGenerator)
}
FAMILIES = tuple(FAMILY_CLASSES)


def check_family(name: str) -> str:
    if name not in FAMILY_CLASSES:
        raise MazeError(f"unknown maze family {name!r}; choose from: {', '.join(FAMILIES)}")
    return name


def make_generator(
    family: str = PAPER, rows: int = 10, cols: int = 10, shape: str = RECT, mask: np.ndarray | None = None
) -> MazeGenerator:
    """The generator of ``family`` on ``shape`` (or the custom ``mask``) of a ``rows x cols`` grid."""
    return FAMILY_CLASSES[check_family(family)](rows, cols, shape, mask)


def generate_maze(
    rows: int, cols: int, seed: int, family: str = PAPER, shape: str = RECT, mask: np.ndarray | None = None
) -> Maze:
    """The maze of ``(family, shape, rows, cols, seed)``; ``mask`` gives a custom shape."""

    return make_generator(family, rows, cols, shape, mask)(seed)

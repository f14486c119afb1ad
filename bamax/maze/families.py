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

from collections import deque

import numpy as np

from bamax.core.errors import MazeError
from bamax.maze.generator import MazeGenerator, open_edges, random_spanning_tree, shape_edges
from bamax.maze.hexgrid import opposite
from bamax.maze.shapes import RECT
from bamax.maze.types import PAPER, Maze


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

    def carve(self, nbr, exists, rng):
        return wilson_tree(nbr, exists, rng)


def wilson_tree(nbr: np.ndarray, exists: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """``(N, 6)`` open sides of a uniform spanning tree of the cells ``exists``."""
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

    def carve(self, nbr, exists, rng):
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

    def carve(self, nbr, exists, rng):
        room = room_layout(nbr, exists, rng, self.CELLS_PER_ROOM, self.ROOM_RADIUS)
        u, d = shape_edges(nbr)
        v = nbr[u, d]
        inside = (room[u] >= 0) & (room[u] == room[v])
        is_open = np.zeros(nbr.shape, dtype=bool)
        a, b = random_spanning_tree(nbr, rng, first=inside)
        open_edges(nbr, is_open, a, b)
        is_open[u[inside], d[inside]] = True
        is_open[v[inside], opposite(d[inside])] = True
        return is_open

    def layout(self, seed: int) -> np.ndarray:
        """``(N,)`` room number of each cell of the maze of ``seed`` (-1: corridor or missing)."""
        from bamax.maze.generator import _MAZE_STREAM
        from bamax.maze.types import shape_neighbours

        exists = self.mask_of(seed).reshape(-1)
        nbr = shape_neighbours(self.rows, self.cols, exists)
        rng = np.random.default_rng([seed, _MAZE_STREAM])
        return room_layout(nbr, exists, rng, self.CELLS_PER_ROOM, self.ROOM_RADIUS)


def room_layout(
    nbr: np.ndarray, exists: np.ndarray, rng: np.random.Generator, cells_per_room: int, radius: int
) -> np.ndarray:
    """Room number per cell (-1 corridor/missing): cells within ``radius`` of their
    nearest of ``max(1, round(cells / cells_per_room))`` random centres."""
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

    def carve(self, nbr, exists, rng):
        u, d = shape_edges(nbr)
        v = nbr[u, d]
        is_open = np.zeros(nbr.shape, dtype=bool)
        a, b = random_spanning_tree(nbr, rng)
        open_edges(nbr, is_open, a, b)
        spare = np.nonzero(~is_open[u, d])[0]
        walled = int(np.floor(self.WALL_FRACTION * len(spare)))
        opened = rng.permutation(spare)[walled:]
        is_open[u[opened], d[opened]] = True
        is_open[v[opened], opposite(d[opened])] = True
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

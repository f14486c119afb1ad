"""The paper's six sub-states of an agent's observation, built for all agents at once.

For every agent of every maze of a :class:`~bamax.world.World` (SPEC: ``rows x cols`` maps
in the odd-r offset layout, drawn as the plain ``(row, col)`` array, odd rows not shifted):

==========  ==================  ===========================================================
channel     paper               value per cell
==========  ==================  ===========================================================
0           ``s_exp``           1 where the cell is explored (shared map)
1           ``s_unexp``         1 where the cell is not explored yet
2           ``s_agents-pos``    1 on this agent's own cell
3           ``s_other-pos``     1 on the cells of the other agents
4..9        ``s_walls``         channel ``4 + d``: 1 where an **explored** cell has a wall
                                on side ``d`` (SPEC direction order E, NE, NW, W, SW, SE)
==========  ==================  ===========================================================

**Walls encoding (a choice the paper leaves open).** A hex cell has six sides, one pixel
cannot hold them, so the walls image has six channels, one per side direction. This is
lossless (the cell's known wall byte is the channels read as bits), keeps the walls image
on the same ``rows x cols`` grid as the other four images (so one Image Reshape Layer
resizes all of them alike), and an unknown cell (not explored) has all six channels 0.

The sixth sub-state, ``s_local-obs``, is 18 numbers: for each direction ``d`` in SPEC
order, ``[wall on side d, another agent on that neighbour, that neighbour explored]``
(indices ``d``, ``6 + d``, ``12 + d``). A side facing outside the grid is a wall with no
agent and "explored" 1 (there is nothing there to explore).

**Shapes (SPEC section 9).** A cell outside the maze's shape is shown as the outside of
the grid is: explored (nothing to explore there) with all six walls, in the images and
in the local observation alike (:func:`seen_cells`).

**Extended local observation (this project's option, not the paper's).** With
``extended=True`` six more numbers follow: for each direction ``d``, how many in-grid
neighbours of that neighbour are unexplored (0..6; 0 off-grid) -- what an agent needs to
tell an isolated unexplored pocket (take it now, or someone must come back for it) from
the mouth of a large unexplored region. docs/learner.md gives the measurements.

A compact form (:class:`CompactState`: explored bits, known wall bytes, agent cells) is
what the replay buffer stores; :func:`images` turns any batch of it into the ten images.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NUM_IMAGE_CHANNELS = 10
NUM_SHARED_CHANNELS = 8  # explored, unexplored, six walls: the same for every agent of a maze
LOCAL_OBS_SIZE = 18
EXTENDED_LOCAL_OBS_SIZE = 24
LOCAL_OBS_SIZES = {"paper": LOCAL_OBS_SIZE, "extended": EXTENDED_LOCAL_OBS_SIZE}
CHANNELS = ("explored", "unexplored", "own", "other") + tuple(f"wall_{d}" for d in ("E", "NE", "NW", "W", "SW", "SE"))
_BITS = (1 << np.arange(6)).astype(np.uint8)


@dataclass
class CompactState:
    """What an observation is made of, per row: ``n`` states of one grid shape.

    ``explored (n, N) bool``, ``walls (n, N) uint8`` (wall bits of explored cells, 0
    elsewhere), ``pos (n, k)`` every agent's cell, ``agent (n,)`` whose view it is.
    """

    explored: np.ndarray
    walls: np.ndarray
    pos: np.ndarray
    agent: np.ndarray


def maze_wall_bytes(world) -> np.ndarray:
    """``(B, N) uint8``: the true wall bytes (never shown whole: see :func:`known_walls`)."""
    return np.stack([np.asarray(m.walls, dtype=np.uint8).reshape(-1) for m in world.mazes])


def seen_cells(world) -> np.ndarray:
    """``(B, N) bool``: explored cells and the cells outside the shape (nothing to explore)."""
    return world.explored if world.exists.all() else world.explored | ~world.exists


def known_walls(world, wall_bytes: np.ndarray | None = None) -> np.ndarray:
    """``(B, N) uint8``: wall bits of explored cells (what the agents have seen), else 0
    (a missing cell: all six walls).

    ``wall_bytes`` (:func:`maze_wall_bytes`, computed once per world) saves rebuilding them.
    """
    walls = maze_wall_bytes(world) if wall_bytes is None else wall_bytes
    return np.where(seen_cells(world), walls, 0).astype(np.uint8)


def local_observation(world, extended: bool = False) -> np.ndarray:
    """``(B, k, 18) float32``: per direction, wall / other agent there / neighbour explored.

    ``extended``: ``(B, k, 24)``, plus per direction the unexplored neighbours of that neighbour.
    """
    b_index = np.arange(world.num_mazes)[:, None]
    here = world.pos  # (B, k)
    nbr = world.nbr[here]  # (B, k, 6), -1 off-grid
    safe = np.where(nbr >= 0, nbr, 0)
    inside = (nbr >= 0) & world.exists[b_index[..., None], safe]  # a missing cell is outside
    seen = seen_cells(world)
    wall = ~world.open_sides[b_index, here]  # own cell is explored: its sides are known
    agent_there = world.occupied[b_index[..., None], safe] & inside
    explored = world.explored[b_index[..., None], safe] | ~inside
    parts = [wall, agent_there, explored]
    if extended:
        second = world.nbr[safe]  # (B, k, 6, 6)
        b_second = np.arange(world.num_mazes)[:, None, None, None]
        unexplored = (second >= 0) & ~seen[b_second, np.maximum(second, 0)]
        parts.append(np.where(inside, unexplored.sum(-1), 0))
    return np.concatenate(parts, axis=-1).astype(np.float32)


def compact_state(world) -> CompactState:
    """Every agent's state of the world, ``B * k`` rows in (maze, agent) order."""
    b, k = world.num_mazes, world.num_agents
    return CompactState(
        explored=np.repeat(seen_cells(world), k, axis=0),
        walls=np.repeat(known_walls(world), k, axis=0),
        pos=np.repeat(world.pos, k, axis=0),
        agent=np.tile(np.arange(k), b),
    )


def shared_images(explored: np.ndarray, walls: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """``(n, 8, rows, cols) float32``: explored, unexplored and the six wall channels."""
    n = explored.shape[0]
    out = np.empty((n, NUM_SHARED_CHANNELS, rows * cols), dtype=np.float32)
    out[:, 0] = explored
    out[:, 1] = ~explored
    out[:, 2:] = (walls[:, None, :] & _BITS[None, :, None]) > 0
    return out.reshape(n, NUM_SHARED_CHANNELS, rows, cols)


def images(state: CompactState, rows: int, cols: int) -> np.ndarray:
    """``(n, 10, rows, cols) float32``: the five image sub-states of each row's agent."""
    n, k = state.pos.shape
    shared = shared_images(state.explored, state.walls, rows, cols).reshape(n, 8, -1)
    out = np.zeros((n, NUM_IMAGE_CHANNELS, rows * cols), dtype=np.float32)
    out[:, 0:2] = shared[:, 0:2]
    out[:, 4:] = shared[:, 2:]
    row = np.arange(n)
    own = state.pos[row, state.agent]
    out[row, 2, own] = 1.0
    others = np.arange(k)[None, :] != state.agent[:, None]
    out[np.repeat(row, k - 1), 3, state.pos[others]] = 1.0
    return out.reshape(n, NUM_IMAGE_CHANNELS, rows, cols)

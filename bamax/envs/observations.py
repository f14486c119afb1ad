"""What the environments show: observation modes, the global state, action masks.

:mod:`bamax.envs.pettingzoo_env` (PettingZoo) and :mod:`bamax.envs.gym_env` (Gymnasium) share these
builders. Every builder reads one maze of a :class:`~bamax.world.World` and returns one
entry per agent. Only what the team has seen is shown: walls of explored cells (an
unexplored cell reads as "no walls, not explored"). With a finite communication range
(``comm_range=R``, SPEC section 10) "the team" is the agent itself and those it has merged
maps with: each agent's ``explored``, walls and the maps of every mode come from its own map
(``World.known``); positions (``agent_positions``, the ``others`` channels) stay every agent's
true cell, as the move rule lets every agent see them, and the action mask is the open sides
of the agent's own cell, which every map holds. Maps are ``rows x cols`` arrays in
the odd-r offset layout (odd rows are shifted half a cell right on the hexagon grid;
the array does not shift them).

Observation modes (``obs_type``)
--------------------------------
``"dict"``
    ``explored`` ``(rows, cols)`` int8 (1 = some agent has stood there), ``walls``
    ``(rows, cols)`` uint8 wall bits (bit ``d`` = wall on side ``d``) of explored cells,
    ``wall_sides`` ``(rows, cols, 6)`` int8 the same walls as one 0/1 flag per side (what
    a network should read: the bitmask is a code, not a magnitude), ``position`` ``(2,)``
    int64 ``[row, col]``, ``agent_positions`` ``(k, 2)`` int64 (row ``i`` = ``agent_i``),
    ``action_mask`` ``(6,)`` int8, ``cells`` ``(rows, cols)`` int8 (1 = the cell exists: the
    maze's shape; all 1 for ``rect``).
``"image"``
    PettingZoo-classic: ``{"observation": (C, rows, cols) float32 in [0, 1],
    "action_mask": (6,) int8}`` with the channels of :data:`IMAGE_CHANNELS`.
``"ego"``
    The ``image`` map re-centred on the agent, in axial hex coordinates so that a step
    in direction ``d`` is the same pixel offset everywhere (odd-r rows are not):
    ``{"observation": (9, 2*rows - 1, W) float32, "action_mask"}``, ``W = 2*(cols - 1 +
    (rows - 1) // 2) + 1``; pixel ``(rows - 1 + dz, W // 2 + dx)`` is the cell at axial
    offset ``(dx, dz)`` from the agent (``z`` = row, ``x = col - (row - row % 2) // 2``;
    E is ``dx = +1``, SE ``dz = +1``, SW ``dx = -1, dz = +1``). Channels:
    :data:`EGO_CHANNELS` (``exists`` is 0 outside the grid). What a network needs to
    learn one rule for every position: the recipe of docs/train-your-own.md uses it.
``"paper"``
    The paper's six sub-states, exactly as the learner builds them
    (:mod:`bamax.features.observation`): ``images`` ``(10, rows, cols)`` float32 (explored,
    unexplored, own position, other positions, six wall sides), ``local`` ``(18,)``
    float32 (per direction: wall, another agent there, neighbour explored), plus
    ``action_mask``.

``action_mask[d]`` is 1 when side ``d`` of the agent's cell is open (a wall test only:
an open side may lead to an occupied cell, which is a collision).
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from bamax.core.errors import BamaxError

OBS_TYPES = ("dict", "image", "ego", "paper")
SIDES = ("E", "NE", "NW", "W", "SW", "SE")
#: Channels of the ``image`` observation, in order.
IMAGE_CHANNELS = ("explored",) + tuple(f"wall_{s}" for s in SIDES) + ("self", "others", "exists")
#: Channels of the ``ego`` observation (the agent is always the centre pixel).
EGO_CHANNELS = ("explored",) + tuple(f"wall_{s}" for s in SIDES) + ("others", "exists")
#: Channels of the global state (:func:`state`), before one channel per agent.
STATE_CHANNELS = ("explored",) + tuple(f"wall_{s}" for s in SIDES) + ("exists",)
_BITS = (1 << np.arange(6)).astype(np.uint8)


def check_obs_type(obs_type: object) -> str:
    if obs_type not in OBS_TYPES:
        raise BamaxError(f"obs_type must be one of {', '.join(map(repr, OBS_TYPES))}, got {obs_type!r}")
    return obs_type


# -- spaces ------------------------------------------------------------------------------
def observation_space(obs_type: str, rows: int, cols: int, num_agents: int) -> spaces.Dict:
    """The (per-agent) observation space of ``obs_type``; build it once and keep it."""
    mask = spaces.Box(0, 1, (6,), np.int8)
    if obs_type == "image":
        return spaces.Dict({"observation": image_space(rows, cols), "action_mask": mask})
    if obs_type == "ego":
        return spaces.Dict({"observation": ego_space(rows, cols), "action_mask": mask})
    if obs_type == "paper":
        from bamax.features.observation import LOCAL_OBS_SIZE, NUM_IMAGE_CHANNELS

        return spaces.Dict(
            {
                "images": spaces.Box(0.0, 1.0, (NUM_IMAGE_CHANNELS, rows, cols), np.float32),
                "local": spaces.Box(0.0, 1.0, (LOCAL_OBS_SIZE,), np.float32),
                "action_mask": mask,
            }
        )
    cell_high = np.array([rows - 1, cols - 1], dtype=np.int64)
    return spaces.Dict(
        {
            "explored": spaces.Box(0, 1, (rows, cols), np.int8),
            "walls": spaces.Box(0, 63, (rows, cols), np.uint8),
            "wall_sides": spaces.Box(0, 1, (rows, cols, 6), np.int8),
            "position": spaces.Box(np.zeros(2, np.int64), cell_high, (2,), np.int64),
            "agent_positions": spaces.Box(
                np.zeros((num_agents, 2), np.int64),
                np.broadcast_to(cell_high, (num_agents, 2)).copy(),
                (num_agents, 2),
                np.int64,
            ),
            "action_mask": mask,
            "cells": spaces.Box(0, 1, (rows, cols), np.int8),
        }
    )


def image_space(rows: int, cols: int) -> spaces.Box:
    return spaces.Box(0.0, 1.0, (len(IMAGE_CHANNELS), rows, cols), np.float32)


def ego_shape(rows: int, cols: int) -> tuple[int, int]:
    """``(height, width)`` of the ``ego`` window: every cell fits, whatever the agent's cell."""
    return 2 * rows - 1, 2 * (cols - 1 + (rows - 1) // 2) + 1


def ego_space(rows: int, cols: int) -> spaces.Box:
    return spaces.Box(0.0, 1.0, (len(EGO_CHANNELS), *ego_shape(rows, cols)), np.float32)


def state_space(rows: int, cols: int, num_agents: int) -> spaces.Box:
    return spaces.Box(0.0, 1.0, (len(STATE_CHANNELS) + num_agents, rows, cols), np.float32)


# -- per-maze views ------------------------------------------------------------------------
def wall_bytes(maze) -> np.ndarray:
    """``(N,)`` uint8 true wall bytes of a maze."""
    return np.asarray(maze.walls, dtype=np.uint8).reshape(-1)


def cells_exist(maze) -> np.ndarray:
    """``(N,)`` bool: the cells of the maze's shape (every cell of a rectangular maze)."""
    mask = getattr(maze, "mask", None)
    if mask is None:
        return np.ones(maze.rows * maze.cols, dtype=bool)
    return np.asarray(mask, dtype=bool).reshape(-1)


def side_flags(walls: np.ndarray) -> np.ndarray:
    """``(..., 6)`` bool: bit ``d`` of each wall byte."""
    return (np.asarray(walls, dtype=np.uint8)[..., None] & _BITS) > 0


def action_masks(world, maze_index: int = 0) -> np.ndarray:
    """``(k, 6)`` bool: open sides of each agent's cell."""
    return world.open_sides[maze_index][world.pos[maze_index]]


def observations(obs_type: str, world, maze, agents: list[int], maze_index: int = 0) -> list:
    """One observation per agent index in ``agents`` (the current state of the maze).

    With a finite ``comm_range`` (``world.known`` set) each agent's observation is built from
    its own map: the same builders on ``world.as_seen_by(i)``, whose ``explored`` is agent
    ``i``'s map (one builder call per agent: every mode reads the map only through
    ``explored``, so one code path serves both conditions). With ``inf`` nothing changes.
    """
    if world.known is not None:
        return [_observations(obs_type, world.as_seen_by(i), maze, [i], maze_index)[0] for i in agents]
    return _observations(obs_type, world, maze, agents, maze_index)


def _observations(obs_type: str, world, maze, agents: list[int], maze_index: int) -> list:
    """:func:`observations` on the map that ``world.explored`` holds (shared, or one agent's view)."""
    if obs_type == "image":
        obs = images(world, maze, maze_index)
        masks = action_masks(world, maze_index).astype(np.int8)
        return [{"observation": obs[i], "action_mask": masks[i]} for i in agents]
    if obs_type == "ego":
        obs = ego_images(world, maze, maze_index)
        masks = action_masks(world, maze_index).astype(np.int8)
        return [{"observation": obs[i], "action_mask": masks[i]} for i in agents]
    if obs_type == "paper":
        return _paper_observations(world, agents, maze_index)
    return _dict_observations(world, maze, agents, maze_index)


def images(world, maze, maze_index: int = 0) -> np.ndarray:
    """``(k, C, rows, cols)`` float32: the ``image`` observation of every agent."""
    rows, cols, k = world.rows, world.cols, world.num_agents
    explored = world.explored[maze_index]
    shared = np.zeros((len(IMAGE_CHANNELS), rows * cols), dtype=np.float32)
    shared[0] = explored
    shared[1:7] = side_flags(np.where(explored, wall_bytes(maze), 0)).T
    shared[9] = cells_exist(maze)
    out = np.repeat(shared[None], k, axis=0)
    pos = world.pos[maze_index]
    out[:, 8, pos] = 1.0  # everyone's cell in "others" ...
    out[np.arange(k), 8, pos] = 0.0  # ... but one's own
    out[np.arange(k), 7, pos] = 1.0
    return out.reshape(k, len(IMAGE_CHANNELS), rows, cols)


def ego_images(world, maze, maze_index: int = 0) -> np.ndarray:
    """``(k, 9, H, W)`` float32: the ``ego`` observation of every agent."""
    from bamax.maze.hexgrid import cube_coords

    rows, cols, k = world.rows, world.cols, world.num_agents
    full = images(world, maze, maze_index)[0].reshape(len(IMAGE_CHANNELS), -1)  # agent 0's view
    pos = world.pos[maze_index]
    shared = np.concatenate([full[0:7], np.zeros((1, rows * cols), np.float32), full[9:10]])
    height, width = ego_shape(rows, cols)
    cube = cube_coords(rows, cols)
    x, z = cube[:, 0], cube[:, 2]
    py = z[None, :] - z[pos][:, None] + rows - 1  # (k, N)
    px = x[None, :] - x[pos][:, None] + width // 2
    out = np.zeros((k, len(EGO_CHANNELS), height, width), dtype=np.float32)
    agent = np.arange(k)[:, None]
    out[agent, :, py, px] = shared.T[None, :, :]
    others = np.ones((k, k), dtype=bool)
    np.fill_diagonal(others, False)
    a, b = np.nonzero(others)
    out[a, 7, py[a, pos[b]], px[a, pos[b]]] = 1.0
    return out


def _dict_observations(world, maze, agents: list[int], maze_index: int) -> list:
    rows, cols = world.rows, world.cols
    explored = world.explored[maze_index].reshape(rows, cols).astype(np.int8)
    walls = np.where(explored > 0, maze.walls, 0).astype(np.uint8)
    sides = side_flags(walls).astype(np.int8)
    rowcol = np.stack(np.divmod(world.pos[maze_index], cols), axis=1).astype(np.int64)
    masks = action_masks(world, maze_index).astype(np.int8)
    cells = cells_exist(maze).reshape(rows, cols).astype(np.int8)
    return [
        {
            "explored": explored.copy(),
            "walls": walls.copy(),
            "wall_sides": sides.copy(),
            "position": rowcol[i].copy(),
            "agent_positions": rowcol.copy(),
            "action_mask": masks[i],
            "cells": cells.copy(),
        }
        for i in agents
    ]


def _paper_observations(world, agents: list[int], maze_index: int) -> list:
    from bamax.features.observation import compact_state, local_observation
    from bamax.features.observation import images as paper_images

    k = world.num_agents
    state = compact_state(world)
    rows = slice(maze_index * k, (maze_index + 1) * k)
    one_maze = type(state)(state.explored[rows], state.walls[rows], state.pos[rows], state.agent[rows])
    pictures = paper_images(one_maze, world.rows, world.cols)
    local = local_observation(world)[maze_index]
    masks = action_masks(world, maze_index).astype(np.int8)
    return [{"images": pictures[i], "local": local[i], "action_mask": masks[i]} for i in agents]


def state(world, maze, maze_index: int = 0) -> np.ndarray:
    """``(8 + k, rows, cols)`` float32: the global state (the true maze, not the team's view).

    Channels: explored, the six **true** wall sides of every cell, cells that exist, then
    one channel per agent (1 on ``agent_i``'s cell) -- what a centralised critic may see.
    """
    rows, cols, k = world.rows, world.cols, world.num_agents
    out = np.zeros((len(STATE_CHANNELS) + k, rows * cols), dtype=np.float32)
    out[0] = world.explored[maze_index]
    out[1:7] = side_flags(wall_bytes(maze)).T
    out[7] = cells_exist(maze)
    out[8 + np.arange(k), world.pos[maze_index]] = 1.0
    return out.reshape(-1, rows, cols)

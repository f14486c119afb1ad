"""A Gymnasium single-agent env: one agent learns, its teammates follow a bamax method.

``gymnasium.make("bamax/Explore-v0", size=10)`` (:data:`ENV_ID`, registered by ``import bamax``) or
:class:`ExploreEnv` directly. Agent 0 is the learner; agents ``1..k-1`` are driven by
the explorer ``teammates`` names (any method of ``bamax benchmark``, e.g.
``"nearest-frontier"`` or ``"bamax"``), deciding for the whole team as they would in a
benchmark, their choice for agent 0 replaced by the learner's action.

====================  =========================================================================
Agent                 agent 0 of ``num_agents`` (default 2) on a ``rows x cols`` maze
                      (``size=D`` for ``D x D``); teammates act in the same step, after it
Action space          ``Discrete(6)``: sides ``0 E, 1 NE, 2 NW, 3 W, 4 SW, 5 SE``; a wall or
                      an occupied cell is a collision (the agent stays)
Observation space     ``obs_type="image"`` (default): ``Box(0, 1, (10, rows, cols), float32)``,
                      the channels of :data:`bamax.envs.observations.IMAGE_CHANNELS`; ``"ego"``:
                      the same centred on the agent (a Box too); ``"dict"`` / ``"paper"``:
                      the Dicts of :mod:`bamax.envs.observations`
Action mask           ``env.action_masks()`` (``(6,)`` bool, open sides: what sb3-contrib's
                      MaskablePPO reads) and ``info["action_mask"]``
Rewards               ``+1`` when the learner's move explores a new cell, ``-1`` when it
                      collides, else ``0`` (``team_reward=True``: ``+1`` per cell anyone
                      explores, ``-1`` per learner collision)
Termination           every cell explored
Truncation            ``max_steps`` (default ``4 * rows * cols``) steps without full coverage
Unreliable moves      ``stall=P`` (SPEC section 10): each chosen move of any agent is, with
                      probability ``P`` drawn from the maze seed, not executed (no collision,
                      reward 0 for the learner's stalled move)
Communication range   ``comm_range=R`` (an integer ``>= 0``; default ``"inf"``, the shared map):
                      every agent holds its own map, merged at the end of each step with the
                      agents within ``R`` (relayed; SPEC section 10). The observation is the
                      learner's own map; the teammates decide from theirs (``teammates`` must
                      be a method that plays a finite range: every registered one does). The
                      rewards stay the true ones (a cell no agent had stood on); the info
                      adds ``"map_size"``, the cells in the learner's map
====================  =========================================================================

``reset(seed=S)`` puts the env on the maze and starts of ``S`` (as ``bamax.parallel_env``);
``reset()`` draws the next maze seed from the env's generator, in the training range.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import gymnasium
import numpy as np
from gymnasium import spaces

from bamax.core.conditions import check_comm_range, check_stall
from bamax.core.errors import BamaxError
from bamax.core.rng import method_keys
from bamax.envs import observations as views
from bamax.envs.pettingzoo_env import MAX_DRAWN_SEED, as_direction, check_env_seed, step_cap
from bamax.maze.families import generate_maze
from bamax.maze.shapes import check_shape
from bamax.maze.types import Maze, check_agents, start_cells
from bamax.viz.render import RENDER_MODES, Display
from bamax.world.lockstep import World

if TYPE_CHECKING:
    from bamax.explorers.base import Explorer

ENV_ID = "bamax/Explore-v0"
LEARNER = 0
#: Observation modes given as a plain Box here (the mask is ``action_masks()``, not part of it).
BOX_OBS_TYPES = ("image", "ego")


class ExploreEnv(gymnasium.Env):
    """One learning agent plus ``num_agents - 1`` teammates running ``teammates``."""

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 8}

    def __init__(
        self,
        size: int | None = None,
        rows: int | None = None,
        cols: int | None = None,
        num_agents: int = 2,
        teammates: str = "nearest-frontier",
        obs_type: str = "image",
        max_steps: int | None = None,
        render_mode: str | None = None,
        team_reward: bool = False,
        stall: float = 0.0,
        comm_range: int | str = "inf",
    ):
        self.rows, self.cols = _grid(size, rows, cols)
        self.num_agents = check_agents(num_agents, self.rows * self.cols)
        self.max_steps = step_cap(max_steps, None)
        self.stall = check_stall(stall)
        self.obs_type = views.check_obs_type(obs_type)
        self._display = Display(render_mode, f"bamax {self.rows}x{self.cols}", self.metadata["render_fps"])
        self.render_mode = render_mode
        if not isinstance(team_reward, (bool, np.bool_)):
            raise BamaxError(f"team_reward must be True or False, got {team_reward!r}")
        self.team_reward = bool(team_reward)
        self.teammates = _teammate_method(teammates)
        self.comm_range = check_comm_range(comm_range)
        if self.num_agents > 1:
            from bamax.explorers import check_comm_range_method

            check_comm_range_method(self.teammates, self.comm_range)
        self._explorer: Explorer | None = None
        self.action_space = spaces.Discrete(6)
        space = views.observation_space(self.obs_type, self.rows, self.cols, self.num_agents)
        self.observation_space = space["observation"] if self.obs_type in BOX_OBS_TYPES else space
        self.world: World | None = None
        self.maze: Maze | None = None
        self.maze_seed: int | None = None
        #: What ``render()`` pictures show (:class:`bamax.viz.render.PictureOptions`; None: the defaults).
        self.picture_options = None

    # -- the episode -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        seed = None if seed is None else check_env_seed(seed)  # before gymnasium sees it
        super().reset(seed=seed)
        maze_seed = seed if seed is not None else int(self.np_random.integers(0, MAX_DRAWN_SEED))
        self.maze_seed = maze_seed
        self.maze = generate_maze(self.rows, self.cols, maze_seed)
        starts = start_cells(self.rows, self.cols, maze_seed, self.num_agents)
        self.world = World(
            [self.maze],
            starts[None, :],
            max_steps=self.max_steps,
            record=True,
            stall=self.stall,
            comm_range=self.comm_range,
        )
        if self.num_agents > 1:
            from bamax.explorers import make_explorer

            self._explorer = make_explorer(self.teammates)
            self._explorer.reset(self.world, method_keys(0, np.array([maze_seed]), self._explorer.name))
        return self._observation(), self._info()

    def step(self, action):
        if self.world is None:
            raise BamaxError("call reset() before step()")
        if self.world.done[0]:
            raise BamaxError("the episode is over; call reset()")
        actions = self._team_actions()
        direction = as_direction(action)  # not an integer: BamaxError; outside 0..5: None
        valid = direction is not None
        actions[0, LEARNER] = direction if valid else -1
        info = self.world.step(actions)
        if self._explorer is not None:
            self._explorer.update(self.world, info)
        collided = bool(info.collided[0, LEARNER]) or not valid
        if not valid:
            self.world.collisions[0, LEARNER] += 1
        explored = info.new_cell[0].sum() if self.team_reward else info.new_cell[0, LEARNER]
        reward = float(explored) - float(collided)
        terminated = bool(self.world.completed[0])
        truncated = bool(self.world.done[0]) and not terminated
        if self.render_mode == "human":
            self.render()
        return self._observation(), reward, terminated, truncated, self._info()

    def _team_actions(self) -> np.ndarray:
        """``(1, k)`` actions: the teammates' method for agents ``1..k-1``."""
        if self._explorer is None:
            return np.full((1, self.num_agents), -1, dtype=np.int64)
        assert self.world is not None  # reset() made the world with the explorer
        return np.array(self._explorer.act(self.world), dtype=np.int64).reshape(1, self.num_agents)

    def _observation(self):
        obs = views.observations(self.obs_type, self.world, self.maze, [LEARNER])[0]
        return obs["observation"] if self.obs_type in BOX_OBS_TYPES else obs

    def _info(self) -> dict:
        info = {"action_mask": self.action_masks().astype(np.int8), "maze_seed": self.maze_seed}
        assert self.world is not None  # reset() made it
        if self.world.known is not None:
            info["map_size"] = int(self.world.known[0, LEARNER].sum())
        return info

    def action_masks(self) -> np.ndarray:
        """``(6,)`` bool: the open sides of the learner's cell (sb3-contrib's MaskablePPO hook)."""
        if self.world is None:
            raise BamaxError("call reset() first")
        return views.action_masks(self.world)[LEARNER].copy()

    def metrics(self) -> dict:
        """The current episode's metrics (steps, completed, backtracks, collisions, coverage)."""
        if self.world is None:
            raise BamaxError("call reset() first")
        return self.world.metrics(0)

    # -- pictures --------------------------------------------------------------------------
    def render(self):
        if self.render_mode is None or self.world is None:
            return None
        from bamax.viz.render import PictureOptions, render_state

        options = self.picture_options or PictureOptions()
        return self._display.render(render_state(self.maze, self.world.history, self.world.t, options))

    def close(self) -> None:
        self._display.close()


def _grid(size, rows, cols) -> tuple[int, int]:
    if size is not None:
        if rows is not None or cols is not None:
            raise BamaxError("give either size or rows/cols, not both")
        rows = cols = size
    elif rows is None or cols is None:
        raise BamaxError("give the grid as size=D or rows=R, cols=C")
    check_shape(rows, cols)
    return int(rows), int(cols)


def _teammate_method(name: object) -> str:
    from bamax.explorers import available_methods

    if not isinstance(name, str) or name not in available_methods():
        raise BamaxError(f"teammates must be a method name ({', '.join(available_methods())}), got {name!r}")
    return name

"""A PettingZoo ``ParallelEnv`` over one bamax hexagonal maze.

``bamax.parallel_env(rows, cols, num_agents=4, max_steps=None, render_mode=None,
obs_type="dict", max_cycles=None, family="paper", shape="rect", mask=None, stall=0.0,
comm_range="inf")`` builds it
(:func:`env` gives the AEC form). It wraps
a single :class:`~bamax.world.World`, so its step rule, coverage and metrics are
exactly those of ``bamax benchmark``.

The maze: ``rows x cols`` pointy-top hexagonal cells in odd-r offset layout (odd rows
shifted half a cell right), ``(row, col)`` with row 0 at the top. Every maze is
connected, its walls symmetric, and sides facing outside (or a cell missing from the
maze's shape) are walls; the ``paper`` family (the default) gives every cell at least
``min(3, its neighbours)`` open sides, other families (``perfect``, ``braid``, ``rooms``,
``open``) and shapes (``hexagon``, ``ring``, ``lshape``, ``blob``, a custom ``mask``) are
described in :mod:`bamax.maze.families` and :mod:`bamax.maze.shapes`. Agents start on distinct
existing cells drawn from the maze seed.

====================  =========================================================================
Agents                ``agent_0 .. agent_{k-1}``; all act every step, in index order: when
                      two want the same free cell, the lower index gets it
Action space          ``Discrete(6)``: the six sides ``0 E, 1 NE, 2 NW, 3 W, 4 SW, 5 SE``.
                      An agent missing from the action dict stays put (no collision).
                      A move through a wall or into an occupied cell, and any integer outside
                      ``0..5``, is a **collision**: the agent stays. An action that is no
                      integer (``None``, a string, a float) or ``actions`` that are no dict
                      raise :class:`~bamax.core.errors.BamaxError`. With ``stall=P``
                      (SPEC section 10) each chosen move is, with probability ``P`` drawn
                      from the maze seed, not executed: the agent stays, no collision
Observation space     by ``obs_type`` (all built once: ``observation_space(a)`` is the same
                      object every call); see :mod:`bamax.envs.observations` for every field:

                      ``"dict"`` (default) ``explored``, ``walls`` (bitmask), ``wall_sides``
                      ``(rows, cols, 6)`` 0/1, ``position``, ``agent_positions``,
                      ``action_mask``, ``cells`` ``(rows, cols)`` (1 = the cell exists)
                      ``"image"`` ``{"observation": (10, rows, cols) float32,
                      "action_mask": (6,) int8}``; channels: explored, wall on side E, NE,
                      NW, W, SW, SE (of explored cells), self, others, cell exists
                      ``"ego"`` the same image centred on the agent (axial hex coordinates):
                      ``{"observation": (9, 2*rows - 1, 2*(cols - 1 + (rows - 1)//2) + 1),
                      "action_mask"}``; channels: explored, six walls, others, cell exists
                      ``"paper"`` the paper's sub-states: ``images`` ``(10, rows, cols)``,
                      ``local`` ``(18,)``, ``action_mask``

                      Only what the team has seen: walls of unexplored cells read 0.
                      With ``comm_range=R`` finite (SPEC section 10) each agent's map is its
                      own (``World.known``: the cells it stood on, merged at the end of each
                      step with the agents within ``R``, relayed): ``explored``, walls and
                      every mode's map channels come from it; positions stay every
                      agent's true cell
                      ``action_mask``: 1 = that side of the agent's cell is open (a side may
                      be open but occupied); also ``env.action_masks()``
State space           ``Box(0, 1, (8 + k, rows, cols), float32)``: explored, the six **true**
                      wall sides, cells that exist, one channel per agent (``state()``)
Rewards               per agent per step: ``+1`` if its move explored a new cell, ``-1`` if it
                      collided, else ``0``. "New" is the true map's (no agent had stood
                      there), whatever ``comm_range``: SPEC section 10 leaves true coverage
                      unchanged, and a cell new only to the agent's own map earns nothing
Termination           every agent terminates at the step after which every cell is explored
Truncation            every agent is truncated when ``max_steps`` (alias ``max_cycles``,
                      default ``4 * rows * cols``) steps pass without full coverage
Infos                 ``{"moved": bool, "collided": bool, "new_cell": bool, "stalled": bool}``
                      per agent after a step; ``{}`` after reset. With a finite
                      ``comm_range`` every info (after reset too) adds ``"map_size"``: the
                      cells in the agent's own map
Render                ``"rgb_array"``: ``render()`` returns an ``(H, W, 3)`` uint8 picture
                      (:mod:`bamax.viz.render`: legend, step and coverage counter, seen walls).
                      ``"human"``: the same picture in a matplotlib window; where no window
                      can open (no display, a non-interactive backend) ``render()`` warns
                      once and shows nothing -- ``env.frame()`` still returns the picture
====================  =========================================================================

Seeding: ``reset(seed=S)`` puts the env on the maze and starts of ``S``
(``generate_maze(rows, cols, S, family, shape)`` and its seeded starts) and reseeds the
env's own generator with ``S``; ``reset()`` without a seed draws the next maze seed
from that generator, in the training range ``[0, 10_000_000)`` (seeded from OS
entropy if the env was never seeded), so evaluation mazes (``bamax benchmark``'s
seeds, ``10_000_000`` and up) are never drawn. A later ``reset()`` therefore follows
deterministically from the last ``reset(seed=S)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, cast

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from bamax.core.conditions import check_comm_range, check_stall
from bamax.core.errors import BamaxError
from bamax.core.seeds import TRAINING_END
from bamax.core.untrusted import MAX_STEPS
from bamax.envs import observations as views
from bamax.maze.shapes import check_shape
from bamax.maze.types import MAX_SEED, Maze, check_agents
from bamax.viz.render import RENDER_MODES, Display
from bamax.world.lockstep import STAY, World

#: ``reset()`` without a seed draws maze seeds from ``[0, MAX_DRAWN_SEED)`` (the training range).
MAX_DRAWN_SEED = TRAINING_END


class BamaxParallelEnv(ParallelEnv):
    """``k`` agents exploring one ``rows x cols`` hexagonal maze (see the module table)."""

    metadata: dict[str, Any] = {
        "name": "bamax_v0",
        "render_modes": list(RENDER_MODES),
        "render_fps": 8,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        rows: int,
        cols: int,
        num_agents: int = 4,
        max_steps: int | None = None,
        render_mode: str | None = None,
        obs_type: str = "dict",
        max_cycles: int | None = None,
        family: str = "paper",
        shape: str = "rect",
        mask=None,
        stall: float = 0.0,
        comm_range: int | str = "inf",
    ):
        from bamax.maze.families import make_generator

        check_shape(rows, cols)
        self.rows, self.cols = int(rows), int(cols)
        self._generator = make_generator(family, self.rows, self.cols, shape, mask)
        self._k = check_agents(num_agents, int(self._generator.mask_of(0).sum()))
        self.max_steps = step_cap(max_steps, max_cycles)
        self.stall = check_stall(stall)
        self.comm_range = check_comm_range(comm_range)
        self._display = Display(render_mode, f"bamax {self.rows}x{self.cols}", self.metadata["render_fps"])
        self.render_mode = render_mode
        self.obs_type = views.check_obs_type(obs_type)
        self.possible_agents = [f"agent_{i}" for i in range(self._k)]
        self.agents: list[str] = []
        self._index = {agent: i for i, agent in enumerate(self.possible_agents)}
        self._action_spaces = {agent: spaces.Discrete(6) for agent in self.possible_agents}
        space = views.observation_space(self.obs_type, self.rows, self.cols, self._k)
        self._observation_spaces = {agent: space for agent in self.possible_agents}
        self.state_space = views.state_space(self.rows, self.cols, self._k)
        self._np_random, self._np_random_seed = seeding.np_random(None)
        self.world: World | None = None
        self.maze: Maze | None = None
        self.maze_seed: int | None = None
        #: What ``render()`` pictures show (:class:`bamax.viz.render.PictureOptions`; None: the defaults).
        self.picture_options = None

    @property
    def max_cycles(self) -> int:
        """PettingZoo's name for the step cap (``max_steps``)."""
        return self.max_steps if self.max_steps is not None else 4 * self.rows * self.cols

    @max_cycles.setter
    def max_cycles(self, value: int) -> None:
        """Set the step cap (PettingZoo's test suite does this); it applies from the next reset."""
        self.max_steps = step_cap(None, value)

    # -- spaces (cached: the same object every call) -------------------------------------
    def observation_space(self, agent: str):
        return self._observation_spaces[agent]

    def action_space(self, agent: str):
        return self._action_spaces[agent]

    # -- the episode -----------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            seed = check_env_seed(seed)
            self._np_random, self._np_random_seed = seeding.np_random(seed)
            maze_seed = seed
        else:
            maze_seed = int(self._np_random.integers(0, MAX_DRAWN_SEED))
        self.maze_seed = maze_seed
        self.maze = self._generator(maze_seed)
        starts = self.maze.starts(self._k)
        self.world = World(
            [self.maze],
            starts[None, :],
            max_steps=self.max_steps,
            record=True,
            stall=self.stall,
            comm_range=self.comm_range,
        )
        self.agents = list(self.possible_agents)
        return self._observations(), {agent: self._map_info(i) for agent, i in self._live()}

    def step(self, actions: dict):
        if self.world is None:
            raise BamaxError("call reset() before step()")
        if not self.agents:
            raise BamaxError("the episode is over; call reset()")
        chosen, invalid = self._parse_actions(actions)
        info = self.world.step(chosen[None, :])
        # Invalid actions were turned into STAY for the world; count them as collisions.
        self.world.collisions[0] += invalid
        moved, collided, new_cell = info.moved[0], info.collided[0] | invalid, info.new_cell[0]
        stalled = info.stalled[0] if info.stalled is not None else np.zeros_like(moved)
        observations = self._observations()
        rewards = {a: float(new_cell[i]) - float(collided[i]) for a, i in self._live()}
        completed, done = bool(self.world.completed[0]), bool(self.world.done[0])
        terminations = {a: completed for a, _ in self._live()}
        truncations = {a: done and not completed for a, _ in self._live()}
        infos = {
            a: {
                "moved": bool(moved[i]),
                "collided": bool(collided[i]),
                "new_cell": bool(new_cell[i]),
                "stalled": bool(stalled[i]),
            }
            | self._map_info(i)
            for a, i in self._live()
        }
        if done:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    def _map_info(self, agent: int) -> dict:
        """``{"map_size": cells in the agent's own map}`` with a finite range; ``{}`` with ``inf``."""
        assert self.world is not None  # reset() made it
        if self.world.known is None:
            return {}
        return {"map_size": int(self.world.known[0, agent].sum())}

    def _live(self):
        return [(agent, self._index[agent]) for agent in self.agents]

    def _parse_actions(self, actions: dict) -> tuple[np.ndarray, np.ndarray]:
        """``(k,)`` world actions (STAY for absent agents) and ``(k,)`` invalid-action flags."""
        if not isinstance(actions, Mapping):
            raise BamaxError(f"actions must be a dict {{agent: action}}, got {type(actions).__name__}")
        chosen = np.full(self._k, STAY, dtype=np.int64)
        invalid = np.zeros(self._k, dtype=bool)
        for agent, action in actions.items():
            i = self._index.get(agent)
            if i is None or agent not in self.agents:
                continue  # actions for unknown or finished agents are ignored
            value = as_direction(action, agent)
            if value is None:
                invalid[i] = True
            else:
                chosen[i] = value
        return chosen, invalid

    # -- observations ----------------------------------------------------------------------
    def _observations(self) -> dict:
        live = self._live()
        built = views.observations(self.obs_type, self.world, self.maze, [i for _, i in live])
        return {agent: obs for (agent, _), obs in zip(live, built)}

    def action_masks(self) -> dict:
        """``{agent: (6,) bool}``: the open sides of each live agent's cell (for masked policies)."""
        self._require_reset()
        masks = views.action_masks(self.world)
        return {agent: masks[i].copy() for agent, i in self._live()}

    def state(self) -> np.ndarray:
        """The global state, ``(8 + k, rows, cols)`` float32 (see the module table)."""
        self._require_reset()
        return views.state(self.world, self.maze)

    def metrics(self) -> dict:
        """The current episode's metrics so far: steps, completed, backtracks, collisions, coverage."""
        self._require_reset()
        assert self.world is not None  # _require_reset raised otherwise
        return self.world.metrics(0)

    def _require_reset(self) -> None:
        if self.world is None:
            raise BamaxError("call reset() first")

    # -- pictures --------------------------------------------------------------------------
    def frame(self) -> np.ndarray:
        """``(H, W, 3)`` uint8 picture of the current state (whatever ``render_mode`` is)."""
        if self.world is None:
            raise BamaxError("call reset() before render()")
        from bamax.viz.render import PictureOptions, render_state

        # reset() builds the world with record=True: it has a history
        return render_state(
            self.maze, cast(list, self.world.history), self.world.t, self.picture_options or PictureOptions()
        )

    def render(self):
        if self.render_mode is None:
            import gymnasium

            gymnasium.logger.warn("render() called without render_mode; use render_mode='rgb_array' or 'human'")
            return None
        return self._display.render(self.frame())

    def close(self) -> None:
        self._display.close()


def step_cap(max_steps: int | None, max_cycles: int | None) -> int | None:
    """The step cap from ``max_steps`` or its PettingZoo alias ``max_cycles`` (None: the default)."""
    for name, value in (("max_steps", max_steps), ("max_cycles", max_cycles)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1):
            raise BamaxError(f"{name} must be a positive integer, got {value!r}")
        if value is not None and value > MAX_STEPS:
            raise BamaxError(f"{name} must be at most {MAX_STEPS}, got {value}")
    if max_steps is not None and max_cycles is not None and max_steps != max_cycles:
        raise BamaxError(f"max_cycles is another name for max_steps; got both ({max_cycles} and {max_steps})")
    value = max_steps if max_steps is not None else max_cycles
    return None if value is None else int(value)


def check_env_seed(seed: object, count: int = 1) -> int:
    """A ``reset(seed=...)`` value: an integer (any numpy integer too) with ``seed + count - 1``
    in ``0..2**63 - 1``; a bool, float, string or negative number is a :class:`BamaxError`,
    never truncated (``1.5``) or passed on to gymnasium's own error."""
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise BamaxError(f"seed must be an integer, got {type(seed).__name__} {repr(seed)[:40]}")
    if not 0 <= int(seed) <= MAX_SEED - (count - 1):
        top = "2**63 - 1" if count == 1 else f"2**63 - {count} (seed + num_envs - 1 is a seed too)"
        raise BamaxError(f"seed must be between 0 and {top}, got {seed}")
    return int(seed)


def parallel_env(rows: int = 10, cols: int = 10, **kwargs) -> BamaxParallelEnv:
    """The parallel env (PettingZoo's module convention: ``bamax.envs.pettingzoo_env.parallel_env()``)."""
    return BamaxParallelEnv(rows, cols, **kwargs)


def env(rows: int = 10, cols: int = 10, **kwargs):
    """The AEC form of :func:`parallel_env` (PettingZoo's ``parallel_to_aec``)."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(parallel_env(rows, cols, **kwargs))


def as_direction(action, agent: str = "action") -> int | None:
    """An action as a direction 0..5, or ``None`` for an integer outside ``0..5`` (an invalid
    move: a collision, as SPEC section 3 counts a move into a wall).

    Anything that is not one integer (``None``, a string, a float, a bool, a list) is a
    caller's mistake, not a move: a :class:`BamaxError`. Every numpy integer dtype is an
    integer (``uint8`` and ``uint16`` actions included).
    """
    if isinstance(action, (bool, np.bool_)) or action is None:
        raise BamaxError(f"{agent}: an action must be an integer 0..5, got {action!r}")
    if isinstance(action, (int, np.integer)):
        value = int(action)
    else:
        array = action if isinstance(action, np.ndarray) else None
        if array is None or array.shape != () or not np.issubdtype(array.dtype, np.integer):
            shown = f"{type(action).__name__} {repr(action)[:40]}"
            raise BamaxError(f"{agent}: an action must be an integer 0..5, got {shown}")
        value = int(array)
    return value if 0 <= value <= 5 else None

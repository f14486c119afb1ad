"""A PettingZoo ``ParallelEnv`` over one bamax maze (SPEC section 8).

``bamax.parallel_env(rows, cols, num_agents=4, max_steps=None, render_mode=None)``
builds it. It wraps a single :class:`~bamax.world.World` (``B = 1``), so its step rule,
coverage and metrics are exactly those of the benchmark.

====================  =========================================================================
Agents                ``agent_0 .. agent_{k-1}``; all act every step (index order decides
                      who gets a contested cell, SPEC section 3)
Action space          ``Discrete(6)``: ``0 E, 1 NE, 2 NW, 3 W, 4 SW, 5 SE`` (SPEC section 1).
                      An agent missing from the action dict stays put (no collision).
                      A move through a wall or into an occupied cell, and any action outside
                      ``0..5``, is a **collision**: the agent stays; never an exception
Observation space     ``Dict`` (the same for every agent, raw maps, no egocentric crop):

                      ``explored``        ``(rows, cols)`` int8, 1 = some agent has stood there
                      ``walls``           ``(rows, cols)`` uint8 wall bits (SPEC section 2) of
                                          explored cells; 0 for unexplored cells (read with
                                          ``explored``)
                      ``position``        ``(2,)`` int64 ``[row, col]`` of this agent
                      ``agent_positions`` ``(k, 2)`` int64 ``[row, col]`` of every agent, in
                                          index order (row ``i`` is ``agent_i``, self included)
                      ``action_mask``     ``(6,)`` int8, 1 = that side of this agent's cell is
                                          open (walls only: a side may be open but occupied)
                      ``cells``           ``(rows, cols)`` int8, 1 = the cell exists (the maze's
                                          shape, SPEC section 9; all 1 for ``rect``)
Rewards               per agent per step: ``+1`` if its move explored a new cell, ``-1`` if it
                      collided, else ``0`` (the learner has richer rewards of its own)
Termination           every agent terminates at the step that explores the last cell
Truncation            every agent is truncated when ``max_steps`` (default ``4 * rows * cols``)
                      steps pass without full coverage
Infos                 ``{"moved": bool, "collided": bool, "new_cell": bool}`` per agent after a
                      step; ``{}`` after reset
Render                ``render_mode="rgb_array"``: ``render()`` returns an ``(H, W, 3)`` uint8
                      picture (:mod:`bamax.render`)
====================  =========================================================================

Seeding: ``reset(seed=S)`` puts the env on the maze and starts of ``S``
(``generate_maze(rows, cols, S, family, shape)`` and its seeded starts) and reseeds the
env's own generator with ``S``; ``reset()`` without a seed draws the next maze seed
from that generator (seeded from OS entropy if the env was never seeded). A later
``reset()`` therefore follows deterministically from the last ``reset(seed=S)``.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from .errors import BamaxError
from .maze import check_agents, check_shape
from .world import STAY, World

#: ``reset()`` without a seed draws maze seeds from ``[0, MAX_DRAWN_SEED)``.
MAX_DRAWN_SEED = 2**31 - 1


class BamaxParallelEnv(ParallelEnv):
    """``k`` agents exploring one ``rows x cols`` hexagonal maze (see the module table)."""

    metadata = {"name": "bamax_v0", "render_modes": ["rgb_array"], "render_fps": 8, "is_parallelizable": True}

    def __init__(self, rows: int, cols: int, num_agents: int = 4, max_steps: int | None = None,
                 render_mode: str | None = None, family: str = "paper", shape: str = "rect", mask=None):
        from .families import make_generator

        check_shape(rows, cols)
        self.rows, self.cols = int(rows), int(cols)
        self._generator = make_generator(family, self.rows, self.cols, shape, mask)
        self._k = check_agents(num_agents, int(self._generator.mask_of(0).sum()))
        if max_steps is not None and (isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer))
                                      or max_steps < 1):
            raise BamaxError(f"max_steps must be a positive integer, got {max_steps!r}")
        self.max_steps = None if max_steps is None else int(max_steps)
        if render_mode not in (None, "rgb_array"):
            raise BamaxError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.possible_agents = [f"agent_{i}" for i in range(self._k)]
        self.agents: list[str] = []
        self._index = {agent: i for i, agent in enumerate(self.possible_agents)}
        self._action_spaces = {agent: spaces.Discrete(6) for agent in self.possible_agents}
        self._observation_spaces = {agent: self._make_observation_space() for agent in self.possible_agents}
        self._np_random, self._np_random_seed = seeding.np_random(None)
        self.world: World | None = None
        self.maze = None
        self.maze_seed: int | None = None

    # -- spaces (cached: the same object every call) -------------------------------------
    def _make_observation_space(self) -> spaces.Dict:
        r, c, k = self.rows, self.cols, self._k
        cell_high = np.array([r - 1, c - 1], dtype=np.int64)
        return spaces.Dict({
            "explored": spaces.Box(0, 1, (r, c), np.int8),
            "walls": spaces.Box(0, 63, (r, c), np.uint8),
            "position": spaces.Box(np.zeros(2, np.int64), cell_high, (2,), np.int64),
            "agent_positions": spaces.Box(
                np.zeros((k, 2), np.int64), np.broadcast_to(cell_high, (k, 2)).copy(), (k, 2), np.int64),
            "action_mask": spaces.Box(0, 1, (6,), np.int8),
            "cells": spaces.Box(0, 1, (r, c), np.int8),
        })

    def observation_space(self, agent: str) -> spaces.Dict:
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Discrete:
        return self._action_spaces[agent]

    # -- the episode -----------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._np_random, self._np_random_seed = seeding.np_random(int(seed))
            maze_seed = int(seed)
        else:
            maze_seed = int(self._np_random.integers(0, MAX_DRAWN_SEED))
        self.maze_seed = maze_seed
        self.maze = self._generator(maze_seed)
        starts = self.maze.starts(self._k)
        self.world = World([self.maze], starts[None, :], max_steps=self.max_steps)
        self.agents = list(self.possible_agents)
        return self._observations(), {agent: {} for agent in self.agents}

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
        observations = self._observations()
        rewards = {a: float(new_cell[i]) - float(collided[i]) for a, i in self._live()}
        completed, done = bool(self.world.completed[0]), bool(self.world.done[0])
        terminations = {a: completed for a, _ in self._live()}
        truncations = {a: done and not completed for a, _ in self._live()}
        infos = {
            a: {"moved": bool(moved[i]), "collided": bool(collided[i]), "new_cell": bool(new_cell[i])}
            for a, i in self._live()
        }
        if done:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def _live(self):
        return [(agent, self._index[agent]) for agent in self.agents]

    def _parse_actions(self, actions: dict) -> tuple[np.ndarray, np.ndarray]:
        """``(k,)`` world actions (STAY for absent agents) and ``(k,)`` invalid-action flags."""
        chosen = np.full(self._k, STAY, dtype=np.int64)
        invalid = np.zeros(self._k, dtype=bool)
        for agent, action in actions.items():
            i = self._index.get(agent)
            if i is None or agent not in self.agents:
                continue  # actions for unknown or finished agents are ignored
            value = _as_direction(action)
            if value is None:
                invalid[i] = True
            else:
                chosen[i] = value
        return chosen, invalid

    # -- observations ----------------------------------------------------------------------
    def _observations(self) -> dict:
        world = self.world
        explored = world.explored[0]
        explored_map = explored.reshape(self.rows, self.cols).astype(np.int8)
        walls = np.where(explored_map > 0, self.maze.walls, 0).astype(np.uint8)
        pos = world.pos[0]
        rowcol = np.stack(np.divmod(pos, self.cols), axis=1).astype(np.int64)
        masks = world.open_sides[0][pos].astype(np.int8)
        cells = self.maze.mask.astype(np.int8)
        observations = {}
        for agent, i in self._live():
            observations[agent] = {
                "explored": explored_map.copy(),
                "walls": walls.copy(),
                "position": rowcol[i].copy(),
                "agent_positions": rowcol.copy(),
                "action_mask": masks[i].copy(),
                "cells": cells.copy(),
            }
        return observations

    def state(self) -> np.ndarray:
        """The global state: ``explored`` as ``(rows, cols)`` int32 (0/1) with agent ``i``'s cell ``2 + i``."""
        if self.world is None:
            raise BamaxError("call reset() first")
        grid = self.world.explored[0].astype(np.int32)
        grid[self.world.pos[0]] = 2 + np.arange(self._k)
        return grid.reshape(self.rows, self.cols)

    def metrics(self) -> dict:
        """SPEC section 4's metrics of the current episode so far."""
        if self.world is None:
            raise BamaxError("call reset() first")
        return self.world.metrics(0)

    def render(self):
        if self.render_mode is None:
            import gymnasium

            gymnasium.logger.warn("render() called without render_mode; use render_mode='rgb_array'")
            return None
        if self.world is None:
            raise BamaxError("call reset() before render()")
        from .render import render_frame

        return render_frame(self.maze, self.world.explored[0], self.world.pos[0])

    def close(self) -> None:
        pass


def _as_direction(action) -> int | None:
    """An action as a direction 0..5, or ``None`` if it is not one (an invalid action)."""
    try:
        array = np.asarray(action)
    except Exception:  # noqa: BLE001 - anything unparseable is simply an invalid action
        return None
    if array.shape != () or not np.issubdtype(array.dtype, np.integer):
        return None
    value = int(array)
    return value if 0 <= value <= 5 else None

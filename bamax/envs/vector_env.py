"""A batched multi-agent env for RL users: ``num_envs`` mazes stepped in lockstep, arrays in and out.

``bamax.vector_env(num_envs, rows, cols, num_agents=4, max_steps=None, autoreset_mode="next_step",
copy=True, obs_type="dict", stall=0.0, comm_range="inf")`` builds it (``copy=False``: ``explored`` is the
live map, changed by the next ``step``). One :class:`~bamax.world.World` holds every env's maze
(``B = num_envs``), so one ``step`` call moves all agents of all envs through the world's
compiled move loop - the same step rule, rewards, termination and seeding as
:func:`bamax.parallel_env`, without a Python dict per agent. An auto-reset generates the
new mazes and start cells straight into the world's rows in one compiled call, and the
``dict`` observation is one more (of the per-env work only the next maze seed, drawn from
the env's own generator, stays in Python). It follows Gymnasium's
``VectorEnv`` conventions (``reset`` / ``step`` return batched arrays, ``single_*_space`` /
``*_space``, sub-envs reset automatically); the agent axis is simply one more array axis.

====================  =========================================================================
Envs / agents         ``num_envs`` mazes (``E``) with ``num_agents`` (``k``) agents each; agent ``i``
                      is ``agent_i`` of :func:`bamax.parallel_env`
Actions               ``(E, k)`` ints, ``0 E, 1 NE, 2 NW, 3 W, 4 SW, 5 SE`` (``action_space``:
                      ``MultiDiscrete``). A value outside ``0..5`` is an invalid action: the agent
                      stays and it counts as a collision (as in ``parallel_env``). With
                      ``stall=P`` each chosen move is, with probability ``P``, not executed (the
                      draws of ``parallel_env`` on the same maze seed; no collision)
Observations          ``obs_type="dict"`` (default): a dict of arrays, one entry per env (the
                      map is shared by its agents):

                      ``explored``         ``(E, rows, cols)`` int8, 1 = some agent stood there
                      ``walls``            ``(E, rows, cols)`` uint8 wall bits of explored cells, 0
                                           elsewhere
                      ``agent_positions``  ``(E, k, 2)`` int64 ``[row, col]`` of every agent
                      ``action_mask``      ``(E, k, 6)`` int8, 1 = that side of the agent's cell is
                                           open

                      With ``comm_range=R`` finite the map is each agent's own: ``explored``
                      and ``walls`` gain the agent axis, ``(E, k, rows, cols)`` (row ``[e, i]``
                      = ``agent_i``'s map, ``World.known``)

                      ``obs_type="image"``, ``"ego"`` or ``"paper"``: every field of that mode of
                      :func:`bamax.parallel_env` (:mod:`bamax.envs.observations`) with two leading
                      axes ``(E, k, ...)`` -- e.g. ``observation (E, k, 10, rows, cols)`` float32
                      and ``action_mask (E, k, 6)`` for ``"image"``; built per env, so slower
                      than ``"dict"`` (with a finite range: one build per agent, each from
                      that agent's own map)
Communication range   ``comm_range=R`` (an integer ``>= 0``, default ``"inf"``): SPEC section 10's
                      own maps, merged at the end of each step within ``R``; a restarted env's
                      maps are its start cells, merged as at step 0 (``World.restart_maps``)
Rewards               ``(E, k)`` float32: ``+1`` for a move into a new cell (new to the true map,
                      whatever ``comm_range``), ``-1`` for a collision
Termination           ``(E,)`` bool: the env's last cell was explored this step
Truncation            ``(E,)`` bool: ``max_steps`` (default ``4 * rows * cols``) steps without
                      full coverage
Auto-reset            ``"next_step"`` (Gymnasium's default): the ``step`` after an env ended
                      starts its next episode, ignores its actions and returns reward 0,
                      ``terminated = truncated = False``; ``"same_step"``: the ending step
                      already returns the next episode's first observation and puts the last
                      one in ``infos["final_obs"]`` (with ``infos["_final_obs"]``, the ``(E,)``
                      mask of envs that ended)
Infos                 ``infos["maze_seed"]``: ``(E,)`` the maze seed of each env's episode; with a
                      finite range ``infos["map_size"]``: ``(E, k)`` int64, the cells in each
                      agent's own map
====================  =========================================================================

Relation to ``parallel_env`` (a test holds it): env ``e`` after ``reset(seed=S)`` plays
exactly the episodes of ``parallel_env(rows, cols, k)`` after ``reset(seed=S + e)``
followed by ``reset()`` at each episode end: the same mazes, starts, moves and rewards.
Per agent, ``parallel_env``'s ``observations[f"agent_{i}"]`` is ``explored[e]``,
``walls[e]``, ``position = agent_positions[e, i]``, ``agent_positions[e]`` and
``action_mask[e, i]`` (``explored[e, i]`` and ``walls[e, i]`` with a finite range; the same
``comm_range`` on both envs). Use ``parallel_env`` for PettingZoo tooling and one maze at a
time; use this env to train on many mazes at once.

Seeding: ``reset(seed=S)`` seeds env ``e`` with ``S + e`` (a list gives each env its own
seed); each env draws its next maze seed from its own generator, as ``parallel_env`` does.
``reset()`` without a seed seeds every env from OS entropy.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numba import njit

from bamax.core.conditions import UNLIMITED_RANGE, check_comm_range, check_stall
from bamax.core.errors import BamaxError
from bamax.core.rng import STALL_TAG, splitmix64_scalar
from bamax.envs import observations as views
from bamax.envs.pettingzoo_env import MAX_DRAWN_SEED, check_env_seed
from bamax.maze.generator import MazeGenerator, paper_maze_into, shape_edges
from bamax.maze.pcg import int_words, sequence_word
from bamax.maze.shapes import RECT, check_shape
from bamax.maze.types import PAPER, Maze, check_agents, start_cells
from bamax.world.lockstep import NEVER, STALL_KEY, STAY, World

_MODES = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP}

#: World arrays with one row per maze: what starting a new episode in one slot replaces.
PER_MAZE_FIELDS = (
    "open_sides",
    "starts",
    "pos",
    "explored",
    "occupied",
    "visited",
    "explored_count",
    "failed",
    "fail_at",
    "reachable",
    "reachable_count",
    "end_reason",
    "done",
    "completed",
    "steps",
    "collisions",
    "backtrack_moves",
    "backtracks",
    "_in_trip",
    "exists",
    "cell_counts",
    "stall_rows",
)


class BamaxVectorEnv(VectorEnv):
    """``num_envs`` bamax mazes with ``num_agents`` agents each, stepped with one call (module table)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int,
        rows: int,
        cols: int,
        num_agents: int = 4,
        max_steps: int | None = None,
        autoreset_mode: str = "next_step",
        copy: bool = True,
        obs_type: str = "dict",
        stall: float = 0.0,
        comm_range: int | str = "inf",
    ):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise BamaxError(f"num_envs must be a positive integer, got {num_envs!r}")
        check_shape(rows, cols)
        self.num_envs, self.rows, self.cols = int(num_envs), int(rows), int(cols)
        self.num_agents = check_agents(num_agents, self.rows * self.cols)
        if max_steps is not None and (
            isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1
        ):
            raise BamaxError(f"max_steps must be a positive integer, got {max_steps!r}")
        self.max_steps = 4 * self.rows * self.cols if max_steps is None else int(max_steps)
        if autoreset_mode not in _MODES:
            raise BamaxError(f"autoreset_mode must be one of {', '.join(_MODES)}, got {autoreset_mode!r}")
        self.autoreset_mode = _MODES[autoreset_mode]
        self.stall = check_stall(stall)
        self.comm_range = check_comm_range(comm_range)
        self.metadata = {"autoreset_mode": self.autoreset_mode}
        self.copy = copy
        self._generator = MazeGenerator(self.rows, self.cols)
        k, r, c = self.num_agents, self.rows, self.cols
        self.single_action_space = spaces.MultiDiscrete(np.full(k, 6))
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        high = np.broadcast_to(np.array([r - 1, c - 1]), (k, 2)).astype(np.int64)
        self.obs_type = views.check_obs_type(obs_type)
        if self.obs_type == "dict":
            maps = (r, c) if self.comm_range == UNLIMITED_RANGE else (k, r, c)  # one map, or one per agent
            self.single_observation_space = spaces.Dict(
                {
                    "explored": spaces.Box(0, 1, maps, np.int8),
                    "walls": spaces.Box(0, 63, maps, np.uint8),
                    "agent_positions": spaces.Box(np.zeros((k, 2), np.int64), high, (k, 2), np.int64),
                    "action_mask": spaces.Box(0, 1, (k, 6), np.int8),
                }
            )
        else:  # one parallel_env observation per agent, stacked along the agent axis
            self.single_observation_space = batch_space(views.observation_space(self.obs_type, r, c, k), k)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.world: World | None = None
        self._rngs = [seeding.np_random(None)[0] for _ in range(self.num_envs)]

    # -- episodes ------------------------------------------------------------------------
    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        seeds: list[int | None]
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer, bool, np.bool_, float, str, bytes)):
            first = check_env_seed(seed, self.num_envs)
            seeds = [first + e for e in range(self.num_envs)]
        else:
            seeds = [None if s is None else check_env_seed(s) for s in _seed_list(seed)]
            if len(seeds) != self.num_envs:
                raise BamaxError(f"reset needs {self.num_envs} seeds, got {len(seeds)}")
        maze_seeds = []
        for e, s in enumerate(seeds):
            self._rngs[e] = seeding.np_random(s)[0]
            maze_seeds.append(s if s is not None else self._draw_seed(e))
        self.maze_seeds = np.array(maze_seeds, dtype=np.int64)
        mazes = [self._generator(s) for s in maze_seeds]
        self.world = self._new_world(mazes, maze_seeds)
        self._walls = np.stack([m.walls.reshape(-1) for m in mazes])
        self._elapsed = np.zeros(self.num_envs, dtype=np.int64)
        self._ended = np.zeros(self.num_envs, dtype=bool)
        self._restart(np.zeros(0, dtype=np.int64))  # loads the auto-reset's kernel now, not mid-rollout
        return self._observations(), self._infos()

    def step(self, actions):
        if self.world is None:
            raise BamaxError("call reset() before step()")
        actions = as_action_array(actions, (self.num_envs, self.num_agents))
        world = self.world
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            restarting = self._ended  # replaced below, never written in place in this mode
            if restarting.any():
                self._restart(np.flatnonzero(restarting))
        else:
            restarting = np.zeros(self.num_envs, dtype=bool)
        chosen = np.empty((self.num_envs, self.num_agents), dtype=np.int64)
        invalid = np.empty((self.num_envs, self.num_agents), dtype=bool)
        _choose(actions, restarting, chosen, invalid)
        info = world.step(chosen)
        world.coverage.clear()  # an endless run: nothing reads the per-step history
        rewards = np.empty((self.num_envs, self.num_agents), dtype=np.float32)
        terminated, truncated = np.empty(self.num_envs, dtype=bool), np.empty(self.num_envs, dtype=bool)
        outcome = (rewards, terminated, truncated)
        _outcome(
            info.new_cell, info.collided, invalid, restarting, world.completed, self._elapsed, self.max_steps, outcome
        )
        self._ended = terminated | truncated
        infos = self._infos()
        if self.autoreset_mode == AutoresetMode.SAME_STEP and self._ended.any():
            infos["final_obs"] = self._observations()
            infos["_final_obs"] = self._ended.copy()
            self._restart(np.flatnonzero(self._ended))
            self._ended[:] = False
            infos |= self._infos()  # the new episodes' seeds (and maps)
        return self._observations(), rewards, terminated, truncated, infos

    def _infos(self) -> dict:
        """``maze_seed`` ``(E,)``, and ``map_size`` ``(E, k)`` (cells in each agent's own map) with a finite range."""
        infos: dict = {"maze_seed": self.maze_seeds.copy()}
        assert self.world is not None  # called by reset() and step(), once a world exists
        if self.world.known is not None:
            infos["map_size"] = self.world.known.sum(-1, dtype=np.int64)
        return infos

    def _draw_seed(self, e: int) -> int:
        return int(self._rngs[e].integers(0, MAX_DRAWN_SEED))

    def _new_world(self, mazes, maze_seeds) -> World:
        starts = np.stack([start_cells(self.rows, self.cols, s, self.num_agents) for s in maze_seeds])
        # The env truncates by its own per-env step count: the shared world never caps.
        world = World(mazes, starts, max_steps=NEVER, stall=self.stall, comm_range=self.comm_range)
        self._mazes = world.mazes = EpisodeMazes(world.mazes, self._maze_of)
        # A fresh one-maze world: what every per-maze row holds at an episode's start that
        # does not depend on the maze's walls, starts or seed (all mazes are rect, of one size).
        # It keeps the shared map: the own maps of a restarted row are rebuilt (restart_maps).
        self._template = World(mazes[:1], starts[:1], max_steps=NEVER, stall=self.stall)
        # Each field's rows as bytes, in the world and in the template, for _restart_rows (one
        # array type for every field: one small kernel). The world updates its arrays in place,
        # never rebinds them (the restart test would catch a stale view).
        self._row_bytes = (
            tuple(_byte_rows(getattr(world, name)) for name in PER_MAZE_FIELDS),
            tuple(_byte_rows(getattr(self._template, name)) for name in PER_MAZE_FIELDS),
        )
        self._edges = (world.nbr,) + shape_edges(world.nbr)  # the grid's edges, the order mazes draw them in
        return world

    def _restart(self, envs: np.ndarray) -> None:
        """Start each env's next episode on the next maze seed of its generator.

        The slots' rows of every per-maze world array are rewritten in place, as a new
        ``World`` of these mazes would hold them (a test compares the two): copied from
        the fresh template, then the walls, starts and start cells of the new episodes.
        Building that ``World`` instead cost more than the new mazes themselves, so one
        compiled call (:func:`_restart_rows`) generates the new mazes and their starts
        straight into the rows and writes the rest, and each :class:`~bamax.maze.Maze` is
        only built when ``world.mazes[e]`` is read (:class:`EpisodeMazes`).
        """
        seeds = np.array([self._draw_seed(e) for e in envs], dtype=np.int64)
        world = self.world
        assert world is not None  # only step() restarts, once a world exists
        _restart_rows(
            envs,
            seeds,
            self._edges,
            self._row_bytes,
            (world.open_sides, world.starts, world.pos, world.explored, world.occupied, world.visited),
            world.stall_rows,
            (self._walls, self.maze_seeds, self._elapsed),
        )
        world.restart_maps(envs)  # a finite range: the start cells, merged as at step 0
        self._mazes.forget(envs)

    def _maze_of(self, e: int) -> Maze:
        """Env ``e``'s maze now, from the rows the env wrote: the generator's maze of its seed."""
        assert self.world is not None  # read through world.mazes, once a world exists
        walls = self._walls[e].reshape(self.rows, self.cols).copy()
        mask = self._generator.mask_of(0)
        open_sides = self.world.open_sides[e].copy()
        return Maze.trusted(self.rows, self.cols, walls, int(self.maze_seeds[e]), PAPER, RECT, mask, open_sides)

    # -- observations --------------------------------------------------------------------
    def _observations(self) -> dict:
        if self.obs_type != "dict":
            return self._mode_observations()
        world = self.world
        assert world is not None  # called by reset() and step(), once a world exists
        maps = world.explored[:, None, :] if world.known is None else world.known  # (E, 1 or k, N)
        explored = np.empty(maps.shape, dtype=np.int8) if self.copy else maps.view(np.int8)
        walls = np.empty(maps.shape, dtype=np.uint8)
        positions = np.empty((self.num_envs, self.num_agents, 2), dtype=np.int64)
        masks = np.empty((self.num_envs, self.num_agents, 6), dtype=np.int8)
        _dict_observations(
            maps, self._walls, world.pos, world.open_sides, self.cols, self.copy, explored, walls, positions, masks
        )
        shape = (self.num_envs,) + (() if world.known is None else (self.num_agents,)) + (self.rows, self.cols)
        return {
            "explored": explored.reshape(shape),
            "walls": walls.reshape(shape),
            "agent_positions": positions,
            "action_mask": masks,
        }

    def close(self, **kwargs) -> None:
        self.world = None

    def _mode_observations(self) -> dict:
        """``obs_type`` other than ``dict``: parallel_env's observations stacked to ``(E, k, ...)``."""
        agents = list(range(self.num_agents))
        assert self.world is not None  # called by reset() and step(), once a world exists
        per_env = [
            views.observations(self.obs_type, self.world, self.world.mazes[e], agents, e) for e in range(self.num_envs)
        ]
        return {key: np.stack([np.stack([obs[key] for obs in env]) for env in per_env]) for key in per_env[0][0]}


def _seed_list(seed: object) -> list:
    """``reset(seed=[...])``: a list, tuple or 1-D array of seeds (each checked by the caller)."""
    if isinstance(seed, np.ndarray) and seed.ndim == 1:
        return seed.tolist()
    if not isinstance(seed, (list, tuple)):
        raise BamaxError(f"seed must be an integer or a list of them, got {type(seed).__name__}")
    return list(seed)


def as_action_array(actions: object, shape: tuple[int, int]) -> np.ndarray:
    """``(E, k)`` int64 actions from any integer array (``uint8``, ``uint16``, ... too).

    A ragged list, ``None``, floats, bools or the wrong shape are a :class:`BamaxError`; a
    value outside ``0..5`` stays an invalid move (a collision). Values too large for int64
    (``uint64`` above ``2**63 - 1``) are invalid moves too, not an ``OverflowError``.
    """
    try:
        array = np.asarray(actions)
    except (TypeError, ValueError):
        raise BamaxError(
            f"actions must be an integer array of shape {shape}, got a ragged {type(actions).__name__}"
        ) from None
    if array.shape != shape or array.dtype.kind not in "iu":  # signed or unsigned integers
        raise BamaxError(f"actions must be an integer array of shape {shape}, got {array.dtype} {array.shape}")
    if array.dtype == np.uint64:
        return np.where(array > 5, 6, array).astype(np.int64)
    return array.astype(np.int64, copy=False)  # only read


class EpisodeMazes(list):
    """``world.mazes`` of a vector env: each slot's :class:`~bamax.maze.Maze`, built on first read.

    An auto-reset writes the new maze's rows into the world and marks the slot; reading
    ``world.mazes[e]`` (the observation modes, an episode file) builds the maze from those
    rows (``build(e)``), equal to the generator's maze of the slot's seed (a test holds it).
    A ``Maze`` per auto-reset cost about as much as generating the maze.
    """

    def __init__(self, mazes: list, build: Callable[[int], Maze]):
        super().__init__(mazes)
        self._build = build

    def forget(self, slots: np.ndarray) -> None:
        """Slots whose episode changed: their maze is built again when next read."""
        for e in slots.tolist():
            list.__setitem__(self, e, None)

    def __getitem__(self, index):  # a slice is a plain list, as list's
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        maze = list.__getitem__(self, index)
        if maze is None:
            maze = self._build(index % len(self))
            list.__setitem__(self, index, maze)
        return maze

    def __iter__(self):
        return (self[i] for i in range(len(self)))


def _byte_rows(array: np.ndarray) -> np.ndarray:
    """``(B, bytes)`` uint8 view of a C-contiguous per-maze array: row ``b`` is maze ``b``'s row."""
    if not array.flags.c_contiguous:
        raise BamaxError("a per-maze world array must be C-contiguous")
    return array.view(np.uint8).reshape(array.shape[0], -1)


@njit(cache=True)
def _restart_rows(envs, seeds, edges, fields, cells, stall_rows, env_rows):
    """Rows ``envs`` of every per-maze world array as a new ``World`` of the mazes of ``seeds`` holds them.

    ``fields``: the byte rows (:func:`_byte_rows`) of every array of :data:`PER_MAZE_FIELDS`
    in the world, then in the template (each row copied from the template's row 0); then each new
    maze and its start cells are generated into the slot's rows (``paper_maze_into``,
    ``edges`` = the grid's neighbour table and edges) and the rows that depend on them are
    written: ``cells`` (open sides, starts, positions, shared map, occupancy, private maps),
    the stall key (:func:`bamax.core.rng.stall_keys` with run seed 0, mixed), and the env's
    own rows (``env_rows``: wall bytes, maze seeds, elapsed steps).
    """
    world_fields, template_fields = fields
    for f in range(len(world_fields)):
        world_rows, template = world_fields[f], template_fields[f]
        for e in envs:
            row = world_rows[e]
            for c in range(len(row)):
                row[c] = template[0, c]
    nbr, u, d = edges
    open_sides, starts, pos, explored, occupied, visited = cells
    env_walls, maze_seeds, elapsed = env_rows
    words = np.empty(8, dtype=np.uint32)
    key = np.zeros(3, dtype=np.int64)
    key[2] = STALL_TAG
    for j in range(len(envs)):
        e = envs[j]
        paper_maze_into(nbr, u, d, seeds[j], open_sides[e], env_walls[e], starts[e])
        for c in range(explored.shape[1]):  # element loops: slice assignments cost seconds to compile
            explored[e, c] = False
            occupied[e, c] = False
            for i in range(visited.shape[1]):
                visited[e, i, c] = False
        for i in range(starts.shape[1]):
            cell = starts[e, i]
            pos[e, i] = cell
            explored[e, cell] = True
            occupied[e, cell] = True
            visited[e, i, cell] = True
        key[1] = seeds[j]
        stall_rows[e, STALL_KEY] = splitmix64_scalar(sequence_word(int_words(key, words)))
        maze_seeds[e] = seeds[j]
        elapsed[e] = 0


@njit(cache=True)
def _dict_observations(maps, cell_walls, pos, open_sides, cols, copy, explored, walls, positions, masks):
    """The ``dict`` observation of every env, into fresh arrays: ``walls`` (the wall bytes
    ``cell_walls`` of the cells of ``maps``, 0 elsewhere), with ``copy`` ``explored`` (``maps``
    as int8), ``positions`` (each agent's ``[row, col]``) and ``masks`` (the open sides of its
    cell). ``maps`` is ``(E, M, N)``: the shared map (``M = 1``) or each agent's own."""
    for e in range(maps.shape[0]):
        cell_walls_e = cell_walls[e]
        for m in range(maps.shape[1]):  # whole rows: the loops over cells vectorise
            seen, walls_row, explored_row = maps[e, m].view(np.uint8), walls[e, m], explored[e, m]
            for c in range(len(seen)):
                walls_row[c] = cell_walls_e[c] * seen[c]
            if copy:
                for c in range(len(seen)):
                    explored_row[c] = seen[c]
        for i in range(pos.shape[1]):
            cell = pos[e, i]
            positions[e, i, 0] = cell // cols
            positions[e, i, 1] = cell % cols
            for d in range(6):
                masks[e, i, d] = open_sides[e, cell, d]


@njit(cache=True)
def _choose(actions, restarting, chosen, invalid):
    """The world's actions of a step: an action outside ``0..5`` is ``invalid`` (the agent
    stays: a collision), and an env that starts its next episode this step stays whole
    (``restarting``: its actions are ignored, nothing is invalid)."""
    for e in range(actions.shape[0]):
        for i in range(actions.shape[1]):
            action = actions[e, i]
            invalid[e, i] = not restarting[e] and (action < 0 or action > 5)
            chosen[e, i] = STAY if restarting[e] or invalid[e, i] else action


@njit(cache=True)
def _outcome(new_cell, collided, invalid, restarting, completed, elapsed, max_steps, outcome):
    """``outcome`` = ``(rewards, terminated, truncated)`` of a step: +1 per new cell, -1 per
    collision or invalid action; an env that did not restart this step counts the step
    (``elapsed``), terminates when complete, else truncates at ``max_steps``."""
    rewards, terminated, truncated = outcome
    for e in range(new_cell.shape[0]):
        for i in range(new_cell.shape[1]):
            rewards[e, i] = np.float32(new_cell[e, i]) - np.float32(collided[e, i] or invalid[e, i])
        stepped = not restarting[e]
        elapsed[e] += stepped
        terminated[e] = stepped and completed[e]
        truncated[e] = stepped and not terminated[e] and elapsed[e] >= max_steps

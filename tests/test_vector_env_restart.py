"""bamax.vector_env's in-place restart: the rows it rewrites are those of a new World."""

from __future__ import annotations

import numpy as np
import pytest

import bamax
from bamax.envs.vector_env import PER_MAZE_FIELDS
from bamax.maze import MazeGenerator
from bamax.world import World


@pytest.mark.parametrize("num_agents", [3, 20])  # 20 = every cell: complete at the start
def test_restarted_rows_equal_a_fresh_world(num_agents):
    venv = bamax.vector_env(5, 4, 5, num_agents, max_steps=50)
    obs, _ = venv.reset(seed=3)
    rng = np.random.default_rng(1)
    for _ in range(7):  # dirty every row: moves, explored cells, collisions, finished mazes
        scores = rng.random(obs["action_mask"].shape) * obs["action_mask"]
        obs, *_ = venv.step(scores.argmax(-1))
    envs = np.array([0, 3])
    venv._restart(envs)
    world = venv.world
    # The new episodes from the generator and a new World, not from the rows the env wrote.
    fresh = World.from_seeds(4, 5, venv.maze_seeds[envs].tolist(), num_agents, max_steps=world.max_steps)
    for name in PER_MAZE_FIELDS:
        np.testing.assert_array_equal(getattr(world, name)[envs], getattr(fresh, name), err_msg=name)
    assert [world.mazes[e] for e in envs] == fresh.mazes
    assert world.starts[envs].tolist() == [world.mazes[e].starts(num_agents).tolist() for e in envs]
    np.testing.assert_array_equal(venv._walls[envs], np.stack([world.mazes[e].walls.reshape(-1) for e in envs]))


def test_a_stale_row_is_caught():
    """The comparison above can fail: a row left over from the last episode differs."""
    venv = bamax.vector_env(2, 4, 5, 2, max_steps=50)
    obs, _ = venv.reset(seed=0)
    for _ in range(3):
        obs, *_ = venv.step(obs["action_mask"].argmax(-1))
    world = venv.world
    fresh = World(world.mazes[:1], world.starts[:1], max_steps=world.max_steps)
    assert not np.array_equal(world.explored[:1], fresh.explored)


def test_world_mazes_are_the_generators_mazes_of_each_episode():
    """``world.mazes`` (built on first read after an auto-reset) holds each slot's current maze;
    a maze read before a restart is not changed by it."""
    venv = bamax.vector_env(4, 5, 5, 2, max_steps=6)
    obs, _ = venv.reset(seed=8)
    generate = MazeGenerator(5, 5)
    before = venv.world.mazes[1]
    kept = before.walls.copy()
    for _ in range(20):  # every env ends (max_steps=6) and restarts a few times
        obs, *_ = venv.step(obs["action_mask"].argmax(-1))
    seeds = venv.maze_seeds.tolist()
    assert seeds != list(range(8, 12))
    world = venv.world
    expected = [generate(s) for s in seeds]
    assert list(world.mazes) == expected and world.mazes[1:3] == expected[1:3] and world.mazes[-1] == expected[-1]
    for maze, other in zip(world.mazes, expected):
        np.testing.assert_array_equal(maze.open_sides, other.open_sides)
        assert not maze.walls.flags.writeable
    np.testing.assert_array_equal(before.walls, kept)
    assert before.seed == 9


@pytest.mark.parametrize("comm_range", ["inf", 1])
def test_returned_observations_never_change(comm_range):
    """``copy=True``: an observation stays what it was after later steps and auto-resets;
    ``copy=False``: ``explored`` is the live map."""
    venv = bamax.vector_env(3, 4, 4, 2, max_steps=5, comm_range=comm_range)
    live = bamax.vector_env(3, 4, 4, 2, max_steps=5, comm_range=comm_range, copy=False)
    obs, _ = venv.reset(seed=2)
    live_obs, _ = live.reset(seed=2)
    history = [(obs, {key: value.copy() for key, value in obs.items()})]
    for _ in range(12):
        actions = obs["action_mask"].argmax(-1)
        obs, *_ = venv.step(actions)
        live.step(actions)
        history.append((obs, {key: value.copy() for key, value in obs.items()}))
    for returned, copied in history:
        for key in returned:
            np.testing.assert_array_equal(returned[key], copied[key], err_msg=key)
    maps = live.world.explored if comm_range == "inf" else live.world.known
    np.testing.assert_array_equal(live_obs["explored"].reshape(maps.shape), maps)  # the map now
    assert not np.array_equal(history[0][1]["explored"], live_obs["explored"])  # it moved on

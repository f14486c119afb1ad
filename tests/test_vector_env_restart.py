"""bamax.vector_env's in-place restart: the rows it rewrites are those of a new World."""

from __future__ import annotations

import numpy as np
import pytest

import bamax
from bamax.envs.vector_env import PER_MAZE_FIELDS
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
    fresh = World([world.mazes[e] for e in envs], world.starts[envs], max_steps=world.max_steps)
    for name in PER_MAZE_FIELDS:
        np.testing.assert_array_equal(getattr(world, name)[envs], getattr(fresh, name), err_msg=name)
    assert [world.mazes[e].seed for e in envs] == venv.maze_seeds[envs].tolist()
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

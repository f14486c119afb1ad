"""The Gymnasium single-agent env ``bamax/Explore-v0``."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import bamax  # noqa: F401 - registers bamax/Explore-v0
from bamax.core.errors import BamaxError
from bamax.envs.gym_env import ExploreEnv
from bamax.runner import run_method


@pytest.mark.parametrize(
    "teammates,obs_type",
    [
        ("nearest-frontier", "image"),
        ("bamax", "image"),
        ("collab-dfs", "dict"),
        ("random", "paper"),
        ("nearest-frontier", "ego"),
    ],
)
def test_check_env(teammates, obs_type):
    env = gymnasium.make("bamax/Explore-v0", size=6, teammates=teammates, obs_type=obs_type)
    check_env(env.unwrapped)


def test_teammates_follow_their_method_and_the_mask_is_the_open_sides():
    env = ExploreEnv(size=8, num_agents=3, teammates="collab-dfs")
    obs, info = env.reset(seed=11)
    assert obs.shape == (10, 8, 8) and env.observation_space.contains(obs)
    rng = np.random.default_rng(0)
    done = False
    while not done:
        mask = env.action_masks()
        assert mask.tolist() == env.world.open_sides[0][env.world.pos[0, 0]].tolist()
        assert info["action_mask"].tolist() == mask.astype(int).tolist()
        obs, reward, terminated, truncated, info = env.step(int(rng.choice(np.flatnonzero(mask))))
        assert reward in (-1.0, 0.0, 1.0)
        done = terminated or truncated
    assert terminated and env.metrics()["completed"]


def test_team_reward_counts_every_new_cell():
    solo, team = ExploreEnv(size=6, num_agents=3), ExploreEnv(size=6, num_agents=3, team_reward=True)
    solo.reset(seed=8)
    team.reset(seed=8)
    done = False
    while not done:
        wall = int(np.flatnonzero(~solo.action_masks())[0])  # the learner bumps a wall: reward -1 + team cells
        _, own, *_ = solo.step(wall)
        _, shared, terminated, truncated, _ = team.step(wall)
        new_cells = int(team.world.coverage[-1][0] - team.world.coverage[-2][0])
        assert own == -1.0 and shared == new_cells - 1.0
        done = terminated or truncated


def test_a_learner_that_stays_leaves_the_work_to_the_teammates():
    """Agent 0 never moves: its teammates explore as their method would with an obstacle."""
    env = ExploreEnv(size=6, num_agents=2, teammates="nearest-frontier", max_steps=144)
    env.reset(seed=3)
    done, rewards = False, []
    while not done:
        _, reward, terminated, truncated, _ = env.step(int(np.flatnonzero(~env.action_masks())[0]))
        rewards.append(reward)
        done = terminated or truncated
    assert set(rewards) == {-1.0}  # every step a wall
    assert terminated and env.world.pos[0, 0] == env.world.starts[0, 0]


def test_a_learner_copying_its_teammates_method_reproduces_it():
    """If the learner copies its teammates' method, the episode is that method's benchmark episode."""
    env = ExploreEnv(size=6, num_agents=2, teammates="collab-dfs")
    env.reset(seed=21)
    done = False
    while not done:
        action = int(env._team_actions()[0, 0])  # what collab-dfs would do for agent 0
        _, _, terminated, truncated, _ = env.step(action)
        done = terminated or truncated
    world = run_method("collab-dfs", 6, 6, [21], 2)
    assert env.metrics()["steps"] == world.metrics(0)["steps"]


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"size": 6, "teammates": "nobody"}, "teammates"),
        ({"size": 6, "obs_type": "pixels"}, "obs_type"),
        ({"size": 6, "rows": 5}, "either size"),
        ({}, "size=D"),
        ({"size": 0}, "rows"),
        ({"size": 6, "num_agents": 0}, "agent"),
        ({"size": 6, "max_steps": -1}, "max_steps"),
        ({"size": 6, "render_mode": "ansi"}, "render_mode"),
        ({"size": 6, "team_reward": "yes"}, "team_reward"),
    ],
)
def test_bad_options_are_clear_errors(kwargs, match):
    with pytest.raises(BamaxError, match=match):
        ExploreEnv(**kwargs)

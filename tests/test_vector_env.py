"""bamax.vector_env (bamax.envs.vector_env): its episodes are parallel_env's, auto-reset, spaces and bad input."""

from __future__ import annotations

import numpy as np
import pytest

import bamax
from bamax.core.errors import BamaxError
from bamax.envs.vector_env import PER_MAZE_FIELDS
from bamax.world import World


def random_masked_actions(rng, masks):
    """One random open side per agent (``masks`` ``(E, k, 6)``)."""
    scores = rng.random(masks.shape) * masks
    return scores.argmax(-1)


def parallel_obs(vec_obs, e, i):
    return {
        "explored": vec_obs["explored"][e],
        "walls": vec_obs["walls"][e],
        "position": vec_obs["agent_positions"][e, i],
        "agent_positions": vec_obs["agent_positions"][e],
        "action_mask": vec_obs["action_mask"][e, i],
    }


@pytest.mark.parametrize("mode", ["next_step", "same_step"])
def test_vector_episodes_equal_parallel_env_episodes(mode):
    """Each sub-env plays parallel_env's episodes of seed S + e, through several auto-resets."""
    num_envs, rows, cols, k, seed = 3, 4, 5, 3, 11
    venv = bamax.vector_env(num_envs, rows, cols, k, max_steps=30, autoreset_mode=mode)
    penvs = [bamax.parallel_env(rows, cols, k, max_steps=30) for _ in range(num_envs)]
    obs, infos = venv.reset(seed=seed)
    pobs = [p.reset(seed=seed + e)[0] for e, p in enumerate(penvs)]
    rng = np.random.default_rng(0)
    restart = np.zeros(num_envs, dtype=bool)  # next_step: this step starts a new episode
    episodes_ended = 0
    for _ in range(150):
        for e, p in enumerate(penvs):
            if not restart[e]:
                for i, agent in enumerate(p.possible_agents):
                    for key, value in parallel_obs(obs, e, i).items():  # the vector env's fields
                        np.testing.assert_array_equal(value, pobs[e][agent][key], err_msg=key)
        actions = random_masked_actions(rng, obs["action_mask"])
        actions[rng.random(actions.shape) < 0.1] = 7  # some invalid actions: collisions
        obs, rewards, terminated, truncated, infos = venv.step(actions)
        for e, p in enumerate(penvs):
            if restart[e]:
                assert not terminated[e] and not truncated[e] and (rewards[e] == 0).all()
                pobs[e] = p.reset()[0]
                restart[e] = False
                continue
            pobs[e], prew, pterm, ptrunc, _ = p.step({a: int(actions[e, i]) for i, a in enumerate(p.possible_agents)})
            assert [prew[a] for a in p.possible_agents] == rewards[e].tolist()
            assert pterm["agent_0"] == terminated[e] and ptrunc["agent_0"] == truncated[e]
            if terminated[e] or truncated[e]:
                episodes_ended += 1
                if mode == "same_step":
                    assert infos["_final_obs"][e]
                    for i, agent in enumerate(p.possible_agents):
                        for key, value in parallel_obs(infos["final_obs"], e, i).items():
                            np.testing.assert_array_equal(value, pobs[e][agent][key])
                    pobs[e] = p.reset()[0]
                else:
                    restart[e] = True
            assert infos["maze_seed"][e] == p.maze_seed
    assert episodes_ended >= 6


def test_spaces_and_observations_agree():
    venv = bamax.vector_env(8, 6, 7, 2)
    obs, _ = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
    assert venv.action_space.shape == (8, 2)
    assert venv.action_space.contains(venv.action_space.sample())
    for _ in range(5):
        obs, rewards, terminated, truncated, _ = venv.step(venv.action_space.sample())
        assert rewards.shape == (8, 2) and rewards.dtype == np.float32
        assert terminated.shape == truncated.shape == (8,)
    assert venv.observation_space.contains(obs)


def test_reset_fields_cover_every_per_maze_world_array():
    """A new World field with one row per maze must be replaced when a sub-env restarts."""
    world = World.from_seeds(5, 5, [1, 2, 3], 2)
    per_maze = {
        name
        for name, value in vars(world).items()
        if isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[0] == 3
    }
    assert per_maze == set(PER_MAZE_FIELDS)


def test_bad_input_is_a_bamax_error():
    with pytest.raises(BamaxError):
        bamax.vector_env(0, 5, 5)
    with pytest.raises(BamaxError):
        bamax.vector_env(2, 5, 5, 26)
    with pytest.raises(BamaxError):
        bamax.vector_env(2, 5, 5, autoreset_mode="sometimes")
    venv = bamax.vector_env(2, 5, 5, 2)
    with pytest.raises(BamaxError):
        venv.step(np.zeros((2, 2), dtype=int))  # before reset
    venv.reset(seed=1)
    with pytest.raises(BamaxError):
        venv.step(np.zeros((3, 2), dtype=int))
    with pytest.raises(BamaxError):
        venv.reset(seed=[1, 2, 3])


@pytest.mark.parametrize("obs_type", ["image", "ego", "paper"])
def test_observation_modes_stack_parallel_env_observations(obs_type):
    """Every obs_type of parallel_env, with the env and agent axes in front; episodes equal."""
    num_envs, rows, cols, k, seed = 2, 5, 6, 3, 4
    venv = bamax.vector_env(num_envs, rows, cols, k, obs_type=obs_type)
    penvs = [bamax.parallel_env(rows, cols, k, obs_type=obs_type) for _ in range(num_envs)]
    obs, _ = venv.reset(seed=seed)
    pobs = [p.reset(seed=seed + e)[0] for e, p in enumerate(penvs)]
    rng = np.random.default_rng(1)
    for _ in range(8):
        assert venv.observation_space.contains(obs)
        for e, p in enumerate(penvs):
            for i, agent in enumerate(p.possible_agents):
                for key, value in pobs[e][agent].items():
                    np.testing.assert_array_equal(obs[key][e, i], value, err_msg=key)
        actions = random_masked_actions(rng, obs["action_mask"])
        obs, *_ = venv.step(actions)
        pobs = [
            p.step({a: int(actions[e, i]) for i, a in enumerate(p.possible_agents)})[0] for e, p in enumerate(penvs)
        ]


def test_unknown_obs_type_is_a_clear_error():
    with pytest.raises(BamaxError, match="obs_type"):
        bamax.vector_env(2, 4, 4, 2, obs_type="pixels")

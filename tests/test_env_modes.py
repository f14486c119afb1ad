"""Observation modes, state, render modes and the step-cap alias, with PettingZoo's own tests."""

import functools
import types
import warnings

import numpy as np
import pytest
from pettingzoo.test import api_test, max_cycles_test, parallel_api_test, parallel_seed_test, render_test
from pettingzoo.test.state_test import state_test

import bamax
from bamax.core.errors import BamaxError
from bamax.envs import pettingzoo_env as bamax_env
from bamax.envs.observations import IMAGE_CHANNELS, STATE_CHANNELS

OBS_TYPES = ["dict", "image", "ego", "paper"]


def _maker(obs_type="dict", **kwargs):
    return functools.partial(bamax_env.parallel_env, 6, 6, num_agents=2, obs_type=obs_type, **kwargs)


@pytest.mark.parametrize("obs_type", OBS_TYPES)
def test_pettingzoo_parallel_and_aec_api(obs_type):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the API tests report problems as warnings
        parallel_api_test(_maker(obs_type)(), num_cycles=300)
        api_test(bamax.aec_env(6, 6, num_agents=2, obs_type=obs_type), num_cycles=300)


@pytest.mark.parametrize("obs_type", OBS_TYPES)
def test_pettingzoo_seed_test(obs_type):
    parallel_seed_test(_maker(obs_type), num_cycles=50)


def test_pettingzoo_state_test():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        state_test(bamax.aec_env(6, 6, num_agents=2), _maker()())


def test_pettingzoo_max_cycles_test():
    module = types.SimpleNamespace(parallel_env=_maker(), env=functools.partial(bamax.aec_env, 6, 6, num_agents=2))
    max_cycles_test(module)
    assert bamax.parallel_env(6, 6, max_cycles=7).max_steps == 7


def test_pettingzoo_render_test_headless(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.warns(UserWarning, match="no display"):
        render_test(functools.partial(bamax.aec_env, 6, 6, num_agents=2))
    env = bamax.parallel_env(6, 6, num_agents=2, render_mode="human")
    env.reset(seed=1)
    with pytest.warns(UserWarning, match="no display"):
        assert env.render() is None
    assert env.frame().ndim == 3  # the picture is still there


def test_dict_mode_walls_as_side_flags():
    env = bamax.parallel_env(7, 5, num_agents=3)
    obs, _ = env.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(20):
        for o in obs.values():
            bits = (o["wall_sides"].astype(np.uint8) << np.arange(6, dtype=np.uint8)).sum(-1)
            assert np.array_equal(bits, o["walls"])
            assert o["wall_sides"].shape == (7, 5, 6)
        obs = env.step({a: int(rng.choice(np.flatnonzero(o["action_mask"]))) for a, o in obs.items()})[0]


def test_image_mode_channels():
    env = bamax.parallel_env(6, 8, num_agents=3, obs_type="image")
    obs, _ = env.reset(seed=2)
    space = env.observation_space("agent_0")
    assert space is env.observation_space("agent_1")
    assert space["observation"].shape == (len(IMAGE_CHANNELS), 6, 8) == (10, 6, 8)
    rng = np.random.default_rng(3)
    for _ in range(25):
        explored = env.world.explored[0].reshape(6, 8)
        for i, agent in enumerate(env.agents):
            o = obs[agent]
            assert space.contains(o)
            image = o["observation"]
            assert np.array_equal(image[0], explored)
            walls = np.where(explored, env.maze.walls, 0)
            for d in range(6):
                assert np.array_equal(image[1 + d], (walls >> d) & 1)
            pos = env.world.pos[0]
            assert image[7].sum() == 1 and image[7].reshape(-1)[pos[i]] == 1
            assert image[8].sum() == 2 and image[8].reshape(-1)[pos[i]] == 0
            assert (image[9] == 1).all()
            assert o["action_mask"].tolist() == env.maze.open_sides[pos[i]].astype(int).tolist()
        obs = env.step({a: int(rng.choice(np.flatnonzero(o["action_mask"]))) for a, o in obs.items()})[0]


#: Axial pixel offset (d_row, d_col) of the neighbour in each direction, in the ego window.
EGO_OFFSETS = {0: (0, 1), 1: (-1, 1), 2: (-1, 0), 3: (0, -1), 4: (1, -1), 5: (1, 0)}


def test_ego_mode_centres_the_map_on_the_agent():
    from bamax.maze.hexgrid import neighbour_table

    env = bamax.parallel_env(5, 7, num_agents=3, obs_type="ego")
    obs, _ = env.reset(seed=6)
    nbr = neighbour_table(5, 7)
    centre = (4, (2 * (6 + 2) + 1) // 2)
    assert env.observation_space("agent_0")["observation"].shape == (9, 9, 17)
    rng = np.random.default_rng(4)
    for _ in range(30):
        for i, agent in enumerate(env.agents):
            image = obs[agent]["observation"]
            assert image[8].sum() == 35 and image[0].sum() == env.world.explored_count[0]
            assert image[7].sum() == 2 and image[7][centre] == 0
            here = env.world.pos[0, i]
            for d, (dy, dx) in EGO_OFFSETS.items():
                pixel = (centre[0] + dy, centre[1] + dx)
                there = nbr[here, d]
                assert image[8][pixel] == (there >= 0)  # exists: in the grid
                if there >= 0:
                    assert image[0][pixel] == env.world.explored[0, there]
                    assert image[7][pixel] == env.world.occupied[0, there]
                assert image[1 + d][centre] == (not env.maze.open_sides[here, d])
        obs = env.step({a: int(rng.choice(np.flatnonzero(o["action_mask"]))) for a, o in obs.items()})[0]


def test_paper_mode_is_the_learners_observation():
    from bamax.features.observation import compact_state, images, local_observation

    env = bamax.parallel_env(6, 6, num_agents=2, obs_type="paper")
    obs, _ = env.reset(seed=5)
    expected_images = images(compact_state(env.world), 6, 6)
    expected_local = local_observation(env.world)[0]
    for i, agent in enumerate(env.agents):
        assert np.array_equal(obs[agent]["images"], expected_images[i])
        assert np.array_equal(obs[agent]["local"], expected_local[i])
        assert env.observation_space(agent).contains(obs[agent])


def test_state_includes_the_true_walls_and_every_agent():
    env = bamax.parallel_env(5, 6, num_agents=3)
    env.reset(seed=9)
    state = env.state()
    assert state.shape == (len(STATE_CHANNELS) + 3, 5, 6) and env.state_space.contains(state)
    for d in range(6):
        assert np.array_equal(state[1 + d], (env.maze.walls >> d) & 1)
    for i in range(3):
        assert state[8 + i].reshape(-1)[env.world.pos[0, i]] == 1 and state[8 + i].sum() == 1


def test_action_masks_hook():
    env = bamax.parallel_env(6, 6, num_agents=2)
    obs, _ = env.reset(seed=0)
    masks = env.action_masks()
    assert masks.keys() == obs.keys()
    for agent, mask in masks.items():
        assert mask.dtype == bool and mask.astype(np.int8).tolist() == obs[agent]["action_mask"].tolist()


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"obs_type": "rgb"}, "obs_type"),
        ({"obs_type": None}, "obs_type"),
        ({"render_mode": "ansi"}, "render_mode"),
        ({"max_cycles": 0}, "max_cycles"),
        ({"max_cycles": 2.5}, "max_cycles"),
        ({"max_cycles": 5, "max_steps": 6}, "another name"),
    ],
)
def test_bad_new_options_are_clear_errors(kwargs, match):
    with pytest.raises(BamaxError, match=match):
        bamax.parallel_env(6, 6, **kwargs)

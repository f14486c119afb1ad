"""The environments under a communication range (SPEC section 10): own maps in, true rewards out."""

from __future__ import annotations

import functools
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import api_test, parallel_api_test

import bamax
from bamax.core.errors import BamaxError
from bamax.envs import pettingzoo_env as bamax_env
from bamax.envs.gym_env import ExploreEnv
from bamax.envs.vector_env import PER_MAZE_FIELDS
from bamax.runner import run_method
from bamax.world import World

OBS_TYPES = ["dict", "image", "ego", "paper"]
#: The fields of the World that exist with a finite range only, one row per maze.
MAP_FIELDS = ("known", "known_by_all", "group_of")


def _random_actions(rng, env) -> dict:
    """One open side per live agent, now and then a wall (a collision)."""
    masks = env.action_masks()
    actions = {}
    for agent in env.agents:
        choices = np.flatnonzero(masks[agent]) if rng.random() > 0.1 else np.flatnonzero(~masks[agent])
        actions[agent] = int(rng.choice(choices)) if len(choices) else 0
    return actions


def _play(comm_range=None, obs_type="dict", seed=4, steps=60, size=7, k=3):
    """A seeded random episode of parallel_env: every (observations, rewards, terminations, infos)."""
    kwargs = {} if comm_range is None else {"comm_range": comm_range}
    env = bamax.parallel_env(size, size, num_agents=k, obs_type=obs_type, **kwargs)
    obs, infos = env.reset(seed=seed)
    trace, rng = [(obs, infos)], np.random.default_rng(seed)
    while env.agents and len(trace) <= steps:
        obs, rewards, terms, truncs, infos = env.step(_random_actions(rng, env))
        trace.append((obs, rewards, terms, truncs, infos))
    return env, trace


def _assert_same(a, b, skip=()):
    """Equal nested dicts / tuples / arrays (``skip``: keys left out, at any depth)."""
    if isinstance(a, dict):
        assert set(a) - set(skip) == set(b) - set(skip)
        for key in set(a) - set(skip):
            _assert_same(a[key], b[key], skip)
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _assert_same(x, y, skip)
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype
        np.testing.assert_array_equal(a, b)
    else:
        assert a == b and type(a) is type(b)


# -- inf: today's env -----------------------------------------------------------------------------
@pytest.mark.parametrize("obs_type", OBS_TYPES)
def test_inf_is_the_env_without_a_range_bit_for_bit(obs_type):
    _, plain = _play(obs_type=obs_type)
    for spelling in ("inf", float("inf")):
        env, ranged = _play(spelling, obs_type=obs_type)
        assert env.world.known is None and env.comm_range == "inf"
        _assert_same(plain, ranged)


def test_inf_vector_and_gym_envs_are_unchanged():
    def vector(**kwargs):
        venv = bamax.vector_env(2, 5, 5, 3, max_steps=25, **kwargs)
        out, rng = [venv.reset(seed=3)], np.random.default_rng(0)
        for _ in range(40):
            out.append(venv.step(rng.integers(0, 7, (2, 3))))
        return out

    def single(**kwargs):
        env = ExploreEnv(size=6, num_agents=3, teammates="nearest-frontier", **kwargs)
        out, rng, done = [env.reset(seed=5)], np.random.default_rng(1), False
        while not done:
            out.append(env.step(int(rng.integers(0, 7))))
            done = out[-1][2] or out[-1][3]
        return out

    _assert_same(vector(), vector(comm_range="inf"))
    _assert_same(single(), single(comm_range="inf"))


# -- finite ranges: own maps ----------------------------------------------------------------------
@pytest.mark.parametrize("obs_type", OBS_TYPES)
def test_a_range_spanning_the_grid_shows_the_shared_map(obs_type):
    """One merge group every step: every own map is the shared map, so every observation,
    reward and termination is inf's; the infos only add the map sizes."""
    _, shared = _play(obs_type=obs_type)
    env, ranged = _play(30, obs_type=obs_type)
    assert env.world.known is not None
    _assert_same(shared, ranged, skip=("map_size",))
    infos = ranged[-1][-1]
    assert {info["map_size"] for info in infos.values()} == {int(env.world.explored.sum())}


@pytest.mark.parametrize("obs_type", OBS_TYPES)
@pytest.mark.parametrize("comm_range", [0, 2])
def test_each_agent_observes_its_own_map(obs_type, comm_range):
    """Each agent's observation is the shared-map observation of a world whose explored
    cells are that agent's map; at R = 0 that map is the cells it stood on itself."""
    env, trace = _play(comm_range, obs_type=obs_type)
    world, differs = env.world, False
    assert world.known is not None
    if comm_range == 0:
        np.testing.assert_array_equal(world.known, world.visited)
    for i, agent in enumerate(env.possible_agents):
        seen = world.as_seen_by(i)
        expected = bamax_env.views._observations(obs_type, seen, env.maze, [i], 0)[0]
        _assert_same(trace[-1][0][agent], expected)
        shared = bamax_env.views._observations(obs_type, world, env.maze, [i], 0)[0]
        differs |= any(not np.array_equal(shared[key], expected[key]) for key in expected)
        assert trace[-1][-1][agent]["map_size"] == int(world.known[0, i].sum())
    assert differs  # the own map is not the shared one: the test can tell them apart
    if obs_type == "dict":
        for i, agent in enumerate(env.possible_agents):
            obs = trace[-1][0][agent]
            np.testing.assert_array_equal(obs["explored"].reshape(-1), world.known[0, i])
            assert not obs["walls"][obs["explored"] == 0].any()  # walls of cells in its own map only


def test_rewards_count_cells_new_to_the_true_map():
    """A cell already explored by another agent earns nothing, even when it is new to the
    agent's own map: the rewards are those of true coverage (SPEC section 10)."""
    env = bamax.parallel_env(7, 7, num_agents=3, comm_range=0)
    env.reset(seed=4)
    rng, rewarded, unrewarded_own_news = np.random.default_rng(4), 0, 0
    while env.agents:
        before_true, before_own = env.world.explored[0].copy(), env.world.known[0].copy()
        _, rewards, _, _, infos = env.step(_random_actions(rng, env))
        for i, agent in enumerate(env.possible_agents):
            cell = env.world.pos[0, i]
            new_true = bool(infos[agent]["moved"]) and not before_true[cell]
            assert infos[agent]["new_cell"] == new_true
            assert rewards[agent] == float(new_true) - float(infos[agent]["collided"])
            rewarded += new_true
            unrewarded_own_news += bool(infos[agent]["moved"]) and before_true[cell] and not before_own[i, cell]
    assert rewarded == int(env.world.explored.sum()) - 3
    assert unrewarded_own_news > 0  # the episode met the case the rule is about


@pytest.mark.parametrize("obs_type", OBS_TYPES)
def test_pettingzoo_api_tests_pass_with_a_finite_range(obs_type):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the API tests report problems as warnings
        maker = functools.partial(bamax_env.parallel_env, 6, 6, num_agents=3, obs_type=obs_type, comm_range=1)
        parallel_api_test(maker(), num_cycles=200)
        api_test(bamax.aec_env(6, 6, num_agents=3, obs_type=obs_type, comm_range=1), num_cycles=200)


@pytest.mark.parametrize("obs_type", ["image", "dict"])
def test_gym_check_env_passes_with_a_finite_range(obs_type):
    env = gymnasium.make("bamax/Explore-v0", size=6, num_agents=3, obs_type=obs_type, comm_range=1)
    check_env(env.unwrapped)


def test_gym_env_observes_the_learners_map_and_teammates_use_their_own():
    """The learner copying its teammates' method at R = 1 plays run_method's episode at R = 1
    (which differs from inf's): the teammates decide from their own maps."""
    env = ExploreEnv(size=7, num_agents=3, teammates="nearest-frontier", comm_range=1)
    obs, info = env.reset(seed=21)
    done = False
    while not done:
        np.testing.assert_array_equal(obs[0].reshape(-1), env.world.known[0, 0])
        assert info["map_size"] == int(env.world.known[0, 0].sum())
        obs, _, terminated, truncated, info = env.step(int(env._team_actions()[0, 0]))
        done = terminated or truncated
    ranged = run_method("nearest-frontier", 7, 7, [21], 3, comm_range=1, record=True)
    shared = run_method("nearest-frontier", 7, 7, [21], 3, record=True)
    assert env.world.positions(0) == ranged.positions(0) != shared.positions(0)
    assert env.metrics() == ranged.metrics(0)


# -- the vector env -------------------------------------------------------------------------------
@pytest.mark.parametrize("mode", ["next_step", "same_step"])
def test_vector_env_plays_parallel_env_episodes_with_a_range(mode):
    """Env e after reset(seed=S) is parallel_env's episodes of S + e with the same range,
    through auto-resets: each agent's map is the parallel env agent's map."""
    num_envs, rows, cols, k, seed, comm_range = 3, 4, 5, 3, 11, 1
    venv = bamax.vector_env(num_envs, rows, cols, k, max_steps=20, autoreset_mode=mode, comm_range=comm_range)
    penvs = [bamax.parallel_env(rows, cols, k, max_steps=20, comm_range=comm_range) for _ in range(num_envs)]
    obs, infos = venv.reset(seed=seed)
    pobs = [p.reset(seed=seed + e)[0] for e, p in enumerate(penvs)]
    assert obs["explored"].shape == (num_envs, k, rows, cols) and venv.observation_space.contains(obs)
    rng, restart, ended = np.random.default_rng(0), np.zeros(num_envs, dtype=bool), 0
    for _ in range(120):
        for e, p in enumerate(penvs):
            if not restart[e]:
                for i, agent in enumerate(p.possible_agents):
                    np.testing.assert_array_equal(obs["explored"][e, i], pobs[e][agent]["explored"])
                    np.testing.assert_array_equal(obs["walls"][e, i], pobs[e][agent]["walls"])
                    assert infos["map_size"][e, i] == pobs[e][agent]["explored"].sum()
        actions = (rng.random(obs["action_mask"].shape) * obs["action_mask"]).argmax(-1)
        obs, rewards, terminated, truncated, infos = venv.step(actions)
        for e, p in enumerate(penvs):
            if restart[e]:
                pobs[e], restart[e] = p.reset()[0], False
                continue
            pobs[e], prew, *_ = p.step({a: int(actions[e, i]) for i, a in enumerate(p.possible_agents)})
            assert [prew[a] for a in p.possible_agents] == rewards[e].tolist()
            if terminated[e] or truncated[e]:
                ended += 1
                if mode == "same_step":
                    for i, agent in enumerate(p.possible_agents):
                        np.testing.assert_array_equal(infos["final_obs"]["explored"][e, i], pobs[e][agent]["explored"])
                    pobs[e] = p.reset()[0]
                else:
                    restart[e] = True
    assert ended >= 4


@pytest.mark.parametrize("obs_type", ["image", "paper"])
def test_vector_env_modes_stack_own_map_observations(obs_type):
    venv = bamax.vector_env(2, 5, 6, 3, obs_type=obs_type, comm_range=1)
    penvs = [bamax.parallel_env(5, 6, 3, obs_type=obs_type, comm_range=1) for _ in range(2)]
    obs, _ = venv.reset(seed=4)
    pobs = [p.reset(seed=4 + e)[0] for e, p in enumerate(penvs)]
    rng = np.random.default_rng(1)
    for _ in range(10):
        for e, p in enumerate(penvs):
            for i, agent in enumerate(p.possible_agents):
                for key, value in pobs[e][agent].items():
                    np.testing.assert_array_equal(obs[key][e, i], value, err_msg=key)
        actions = (rng.random(obs["action_mask"].shape) * obs["action_mask"]).argmax(-1)
        obs, *_ = venv.step(actions)
        pobs = [
            p.step({a: int(actions[e, i]) for i, a in enumerate(p.possible_agents)})[0] for e, p in enumerate(penvs)
        ]


def test_restarted_rows_hold_the_maps_of_a_fresh_world():
    """Every per-maze array of a ranged world (the maps too) is rewritten as a new World holds it."""
    venv = bamax.vector_env(4, 4, 5, 3, max_steps=40, comm_range=3)
    obs, _ = venv.reset(seed=3)
    world = venv.world
    per_maze = {n for n, v in vars(world).items() if isinstance(v, np.ndarray) and v.ndim and v.shape[0] == 4}
    assert per_maze == set(PER_MAZE_FIELDS) | set(MAP_FIELDS)
    rng = np.random.default_rng(2)
    for _ in range(9):
        obs, *_ = venv.step((rng.random(obs["action_mask"].shape) * obs["action_mask"]).argmax(-1))
    envs = np.array([1, 2])
    venv._restart(envs)
    fresh = World([world.mazes[e] for e in envs], world.starts[envs], max_steps=world.max_steps, comm_range=3)
    for name in PER_MAZE_FIELDS + MAP_FIELDS:
        np.testing.assert_array_equal(getattr(world, name)[envs], getattr(fresh, name), err_msg=name)
    assert (fresh.group_of >= 0).all() and (fresh.known.sum(-1) > 1).any()  # step 0 merged someone


# -- bad values -----------------------------------------------------------------------------------
@pytest.mark.parametrize("bad", [-1, 2.5, True, "far", None])
def test_bad_comm_range_is_refused_by_every_env(bad):
    makers = (
        lambda: bamax.parallel_env(5, 5, comm_range=bad),
        lambda: bamax.aec_env(5, 5, comm_range=bad),
        lambda: bamax.vector_env(2, 5, 5, comm_range=bad),
        lambda: gymnasium.make("bamax/Explore-v0", size=5, comm_range=bad),
    )
    for make in makers:
        with pytest.raises(BamaxError, match="comm_range"):
            make()

"""The PettingZoo ParallelEnv (SPEC section 8)."""

import warnings

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

import bamax
from bamax.core.errors import BamaxError
from bamax.maze import generate_maze, start_cells


@pytest.mark.parametrize("rows,cols,agents", [(10, 10, 4), (60, 60, 4), (1, 2, 1)])
def test_parallel_api(rows, cols, agents):
    env = bamax.parallel_env(rows, cols, num_agents=agents)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the API test reports problems as warnings
        parallel_api_test(env, num_cycles=1000)


def test_parallel_seed_test():
    parallel_seed_test(lambda: bamax.parallel_env(8, 8, num_agents=3), num_cycles=50)


def _random_actions(env, obs, rng):
    """Mostly open sides, sometimes a wall, sometimes an agent left out."""
    actions = {}
    for agent in env.agents:
        roll = rng.random()
        if roll < 0.1:
            continue
        if roll < 0.25:
            actions[agent] = int(rng.integers(6))
        else:
            actions[agent] = int(rng.choice(np.flatnonzero(obs[agent]["action_mask"])))
    return actions


def _trajectory(seed, steps, resets=2):
    env = bamax.parallel_env(12, 9, num_agents=4, max_steps=150)
    rng = np.random.default_rng(99)
    out = []
    obs, infos = env.reset(seed=seed)
    for _ in range(resets):
        out.append((obs, infos))
        for _ in range(steps):
            if not env.agents:
                break
            result = env.step(_random_actions(env, obs, rng))
            obs = result[0]
            out.append(result)
        obs, infos = env.reset()  # the next maze follows from the seed as well
    return out


def _assert_same(a, b):
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for key in a:
            _assert_same(a[key], b[key])
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _assert_same(x, y)
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and np.array_equal(a, b)
    else:
        assert a == b and type(a) is type(b)


def test_same_seed_same_actions_same_episode_for_many_steps():
    first, second = _trajectory(5, 200), _trajectory(5, 200)
    assert len(first) > 200  # two episodes (each truncated at 150 steps at the latest)
    _assert_same(first, second)
    other = _trajectory(6, 5)
    assert not np.array_equal(other[0][0]["agent_0"]["walls"], first[0][0]["agent_0"]["walls"]) or not np.array_equal(
        other[0][0]["agent_0"]["position"], first[0][0]["agent_0"]["position"]
    )


def test_reset_seed_is_the_maze_and_starts_of_that_seed():
    env = bamax.parallel_env(7, 11, num_agents=3)
    obs, infos = env.reset(seed=42)
    assert env.maze == generate_maze(7, 11, 42)
    starts = start_cells(7, 11, 42, 3)
    expected = np.stack(np.divmod(starts, 11), axis=1)
    for i, agent in enumerate(env.possible_agents):
        assert np.array_equal(obs[agent]["position"], expected[i])
        assert np.array_equal(obs[agent]["agent_positions"], expected)
        assert obs[agent]["action_mask"].tolist() == env.maze.open_sides[starts[i]].astype(int).tolist()
    assert infos == {agent: {} for agent in env.possible_agents}


def test_observations_lie_in_their_spaces_and_show_only_explored_walls():
    env = bamax.parallel_env(9, 9, num_agents=4)
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(1)
    for _ in range(30):
        space = env.observation_space("agent_0")
        assert space is env.observation_space("agent_0")
        assert env.action_space("agent_2") is env.action_space("agent_2")
        for agent, o in obs.items():
            assert env.observation_space(agent).contains(o), agent
            explored = o["explored"].astype(bool)
            assert (o["walls"][~explored] == 0).all()
            assert np.array_equal(o["walls"][explored], env.maze.walls[explored])
            assert o["explored"].sum() == env.world.explored_count[0]
        obs = env.step(_random_actions(env, obs, rng))[0]


def test_invalid_moves_are_collisions_and_non_integers_are_errors():
    env = bamax.parallel_env(6, 6, num_agents=2)
    obs, _ = env.reset(seed=0)
    for bad in ("E", 2.0, None, [1], True, np.array([1, 2])):
        with pytest.raises(bamax.BamaxError, match="an action must be an integer"):
            env.step({"agent_0": bad})
    wall = int(np.flatnonzero(obs["agent_0"]["action_mask"] == 0)[0])
    for bad in (wall, 7, -1, np.uint8(200)):
        before = env.world.collisions[0].copy()
        obs, rewards, term, trunc, infos = env.step({"agent_0": bad})
        assert infos["agent_0"]["collided"] and not infos["agent_0"]["moved"], bad
        assert rewards["agent_0"] == -1.0
        assert env.world.collisions[0].tolist() == [before[0] + 1, before[1]]
        # agent_1 was left out: it stays and does not collide.
        assert not infos["agent_1"]["collided"] and rewards["agent_1"] == 0.0


def test_rewards_count_new_cells_and_collisions():
    env = bamax.parallel_env(10, 10, num_agents=4)
    obs, _ = env.reset(seed=8)
    rng = np.random.default_rng(2)
    total, collisions = 0.0, 0
    for _ in range(60):
        obs, rewards, _, _, infos = env.step(_random_actions(env, obs, rng))
        total += sum(rewards.values())
        collisions += sum(info["collided"] for info in infos.values())
    new_cells = env.world.explored_count[0] - 4
    assert total == new_cells - collisions
    assert collisions == env.world.collisions[0].sum() > 0


def test_termination_at_full_coverage():
    env = bamax.parallel_env(1, 2, num_agents=1)
    obs, _ = env.reset(seed=0)
    start = int(obs["agent_0"]["position"][1])
    direction = 0 if start == 0 else 3  # E or W, towards the other cell
    obs, rewards, term, trunc, infos = env.step({"agent_0": direction})
    assert term == {"agent_0": True} and trunc == {"agent_0": False}
    assert rewards == {"agent_0": 1.0} and env.agents == []
    assert env.metrics()["completed"] and env.metrics()["steps"] == 1
    with pytest.raises(BamaxError):
        env.step({"agent_0": 0})


def test_truncation_at_max_steps():
    env = bamax.parallel_env(10, 10, num_agents=2, max_steps=5)
    env.reset(seed=1)
    for t in range(1, 6):
        _, _, term, trunc, _ = env.step({})  # everyone stays
        assert not any(term.values())
        assert all(trunc.values()) == (t == 5)
    assert env.agents == [] and not env.metrics()["completed"]


def test_render_rgb_array():
    env = bamax.parallel_env(8, 8, num_agents=3, render_mode="rgb_array")
    env.reset(seed=2)
    image = env.render()
    assert image.ndim == 3 and image.shape[2] == 3 and image.dtype == np.uint8
    with pytest.warns(UserWarning, match="render_mode"):
        assert bamax.parallel_env(8, 8).render() is None
    with pytest.raises(BamaxError, match="render_mode"):
        bamax.parallel_env(8, 8, render_mode="window")


def test_bad_construction_is_a_clear_error():
    for kwargs in (
        {"rows": 0, "cols": 5},
        {"rows": 1, "cols": 1},
        {"rows": 3, "cols": 3, "num_agents": 10},
        {"rows": 3, "cols": 3, "num_agents": 0},
        {"rows": 3, "cols": 3, "max_steps": 0},
    ):
        with pytest.raises(BamaxError):
            bamax.parallel_env(**kwargs)

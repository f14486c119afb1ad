"""Unreliable moves (SPEC section 10, ``stall P``): one draw rule on every path, counted, recorded.

The draw of agent ``i`` at step ``t`` is a pure function of the maze's stall key, ``t``, ``k``
and ``i`` (:func:`bamax.core.rng.stall_draws`); these tests hold ``World.step`` to that
function, every compiled episode to ``World.step``, ``P = 0`` to the world without stalls,
and the records, files, flags and envs to the value given.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import bamax
from bamax.cli import main
from bamax.core.errors import BamaxError
from bamax.core.rng import method_keys, stall_cut, stall_draws, stall_keys
from bamax.experiments import benchmark, report
from bamax.explorers import make_explorer
from bamax.maze import generate_maze
from bamax.runner import run_method, run_world
from bamax.world import World
from bamax.world.episode_file import EpisodeCheckError, check_episode, episode_record, load_episode

SEEDS = [3, 8, 21]
#: Methods with a compiled episode of each kind: classical DFS and BFS kernels, the frontier
#: kernel (assistance rule, minpos, hungarian) and the assigned kernel (pocket scorer, network).
COMPILED = ["dfs", "collab-bfs", "nearest-frontier", "pocket", "minpos", "hungarian", "pocket-assigned", "bamax"]


def _world(stall: float, seeds=SEEDS, size: int = 9, k: int = 3, run_seed: int = 0, **kwargs) -> World:
    mazes = [generate_maze(size, size, s) for s in seeds]
    keys = stall_keys(run_seed, np.array(seeds))
    return World.from_mazes(mazes, k, stall=stall, stall_keys=keys, record=True, **kwargs)


def _play(method: str, stall: float, step_by_step: bool, **kwargs) -> World:
    world = _world(stall, **kwargs)
    explorer = make_explorer(method)
    on_step = (lambda w: None) if step_by_step else None  # a callback: World.step every step
    run_world(world, explorer, method_keys(0, np.array(SEEDS), explorer.name), on_step=on_step)
    return world


def _episodes(world: World) -> list:
    return [(world.metrics(b), world.positions(b)) for b in range(world.num_mazes)]


def test_world_step_stalls_exactly_the_drawn_moves():
    """Every chosen move of an active agent stalls iff its draw is below the threshold; a
    stalled agent stays (its cell still occupied), and a stall is no collision."""
    world = _world(0.3, k=4)
    explorer = make_explorer("nearest-frontier")
    explorer.reset(world, method_keys(0, np.array(SEEDS), explorer.name))
    keys, cut, total = stall_keys(0, np.array(SEEDS)), stall_cut(0.3), 0
    while not world.done.all():
        actions = explorer.act(world)
        chosen = world.active & (actions >= 0)
        before = world.pos.copy()
        info = world.step(actions)
        expected = chosen & (stall_draws(keys, world.t, world.num_agents) < cut)
        np.testing.assert_array_equal(info.stalled, expected)
        assert (world.pos[expected] == before[expected]).all()
        assert not (info.collided & info.stalled).any() and not (info.moved & info.stalled).any()
        rows = np.nonzero(expected)[0]
        assert world.occupied[rows, world.pos[expected]].all()
        explorer.update(world, info)
        total += int(expected.sum())
    assert total > 0 and int(world.stalls.sum()) == total
    assert [world.metrics(b)["stalls"] for b in range(3)] == world.stalls.sum(1).tolist()


@pytest.mark.parametrize("method", COMPILED)
def test_compiled_episodes_make_the_stalls_of_step_by_step_play(method):
    compiled = _episodes(_play(method, 0.3, step_by_step=False))
    stepped = _episodes(_play(method, 0.3, step_by_step=True))
    assert compiled == stepped
    assert all(m["stalls"] > 0 for m, _ in compiled)


@pytest.mark.parametrize("method", ["collab-dfs", "nearest-frontier", "bamax"])
def test_stalls_with_agent_failures_too(method):
    """Failure steps run through World.step between compiled segments: the same stalls either way."""
    fail_at = np.full((3, 3), np.iinfo(np.int64).max)
    fail_at[0, 1], fail_at[2, 0] = 5, 12
    compiled = _episodes(_play(method, 0.3, False, fail_at=fail_at))
    assert compiled == _episodes(_play(method, 0.3, True, fail_at=fail_at))


@pytest.mark.parametrize("method", ["dfs", "collab-bfs", "minpos", "bamax"])
def test_draws_that_never_fire_change_nothing(method):
    """With a tiny P the draw runs for every move but no move stalls: every record equals
    P = 0's, so the stall draws touch no tie-break stream. (P = 0 itself draws nothing.)"""
    plain = _episodes(_play(method, 0.0, False))
    drawn = _episodes(_play(method, 1e-12, False))
    assert drawn == plain
    assert all(m["stalls"] == 0 for m, _ in plain)


def test_stalls_slow_exploration_and_depend_on_the_run_seed():
    seeds = list(range(10))  # one episode may even end sooner (other moves, other tie draws); the mean may not
    plain = run_method("collab-dfs", 12, 12, seeds, 4)
    slow = run_method("collab-dfs", 12, 12, seeds, 4, stall=0.4)
    other = run_method("collab-dfs", 12, 12, seeds, 4, stall=0.4, run_seed=1)
    assert slow.completed.all() and slow.steps.mean() > 1.2 * plain.steps.mean()
    assert slow.stalls.sum() > 0 and not np.array_equal(slow.stall_rows, other.stall_rows)


def test_every_method_meets_the_same_stalls():
    """The draws depend on (run seed, maze seed), not on the method: same keys, same thresholds."""
    a = run_method("dfs", 8, 8, SEEDS, 2, stall=0.2)
    b = run_method("minpos", 8, 8, SEEDS, 2, stall=0.2)
    np.testing.assert_array_equal(a.stall_rows[:, :2], b.stall_rows[:, :2])


@pytest.mark.parametrize("bad", [1.0, -0.1, float("nan"), 1.5, True, "0.1", None])
def test_bad_stall_values_are_refused(bad):
    with pytest.raises(BamaxError, match="stall"):
        _world(bad)
    with pytest.raises(BamaxError, match="stall"):
        bamax.parallel_env(5, 5, stall=bad)
    with pytest.raises(BamaxError, match="stall"):
        bamax.vector_env(2, 5, 5, stall=bad)


# -- the command line, records and files -------------------------------------------------------
def _fails_cleanly(capsys, args):
    code = main(args)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), (args, err)
    assert "stall" in lines[0]


@pytest.mark.parametrize("value", ["1", "1.0", "-0.1", "nan", "inf", "abc", ""])
def test_cli_refuses_a_bad_stall(capsys, tmp_path, value):
    _fails_cleanly(capsys, ["episode", "--size", "5", "--method", "dfs", "--stall", value])
    _fails_cleanly(capsys, ["benchmark", "--sizes", "5", "--stall", value, "--out", str(tmp_path / "b")])
    _fails_cleanly(capsys, ["generalise", "--size", "5", "--stall", value, "--out", str(tmp_path / "g")])
    assert not (tmp_path / "b").exists() and not (tmp_path / "g").exists()


def test_episode_file_carries_the_stall_and_replays(tmp_path, capsys):
    first, again = tmp_path / "a.json", tmp_path / "b.json"
    args = ["episode", "--size", "8", "--seed", "4", "--method", "pocket", "--agents", "3", "--run-seed", "2"]
    assert main(args + ["--stall", "0.25", "--out", str(first)]) == 0
    assert "stalls" in capsys.readouterr().out
    record = load_episode(first)
    check_episode(record)
    assert (record["stall"], record["comm_range"], record["run_seed"]) == (0.25, "inf", 2)
    assert record["metrics"]["stalls"] > 0
    (tmp_path / "maze.json").write_text(json.dumps(record["maze"]))
    replay = ["episode", "--maze", str(tmp_path / "maze.json"), "--method", record["method"], "--agents", "3"]
    replay += ["--run-seed", str(record["run_seed"]), "--stall", str(record["stall"]), "--out", str(again)]
    assert main(replay) == 0
    assert load_episode(again)["positions"] == record["positions"]
    assert load_episode(again)["metrics"] == record["metrics"]


def test_episode_checker_reads_the_conditions():
    world = run_method("dfs", 6, 6, [1], 2, record=True, stall=0.3)
    record = episode_record(world, 0, "dfs")
    check_episode(record)
    for change, message in (
        ({"stall": 0.0}, "no move stalls"),
        ({"stall": 1.0}, "stall must be"),
        ({"stall": "0.3"}, "stall must be"),
        ({"comm_range": "infinite"}, "comm_range"),
        ({"run_seed": -1}, "run_seed"),
    ):
        with pytest.raises(EpisodeCheckError, match=message):
            check_episode({**record, **change})
    bad = {**record, "metrics": {**record["metrics"], "stalls": -2}}
    with pytest.raises(EpisodeCheckError, match="metrics.stalls"):
        check_episode(bad)
    old = {k: v for k, v in record.items() if k not in ("stall", "comm_range", "run_seed")}
    old["metrics"] = {k: v for k, v in record["metrics"].items() if k != "stalls"}
    check_episode(old)  # a file of bamax 0.3 or older (no conditions) is still read


def _sweep(tmp_path, *extra):
    args = ["benchmark", "--methods", "collab-dfs,pocket", "--sizes", "6", "--mazes", "3", "--agents", "2"]
    return main(args + ["--workers", "1", "--no-plots", "--out", str(tmp_path), *extra])


def test_benchmark_records_round_trip_and_resume_keys(tmp_path, capsys):
    assert _sweep(tmp_path, "--stall", "0.1") == 0
    records = benchmark.read_results(tmp_path / benchmark.RESULTS)
    assert len(records) == 6
    assert {(r["stall"], r["comm_range"]) for r in records} == {(0.1, "inf")}
    assert all(r["stalls"] >= 0 for r in records) and sum(r["stalls"] for r in records) > 0
    assert "stall = 0.1" in (tmp_path / "table.md").read_text()
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["stall"] == 0.1 and all("stalls" in g for g in summary["groups"])
    one = records[0]
    again = run_method(one["method"], 6, 6, [one["maze_seed"]], 2, stall=0.1).metrics(0)
    assert again["steps"] == one["steps"] and again["stalls"] == one["stalls"]
    # A stall-0.1 episode is not the stall-0 episode of the same maze ...
    assert report.episode_key(one) != report.episode_key({**one, "stall": 0.0})
    assert report.episode_key({k: v for k, v in one.items() if k != "stall"}) == report.episode_key({**one, "stall": 0})
    # ... so resuming this folder without --stall is refused, not half-reused.
    capsys.readouterr()
    base = ["benchmark", "--methods", "collab-dfs,pocket", "--sizes", "6", "--mazes", "3", "--agents", "2"]
    _fails_cleanly(capsys, base + ["--workers", "1", "--no-plots", "--resume", "--out", str(tmp_path)])
    assert _sweep(tmp_path, "--stall", "0.1", "--resume") == 0  # the same condition resumes: nothing to run
    assert "resuming: 6 episodes already recorded, 0 to run" in capsys.readouterr().err


@pytest.mark.parametrize(
    "field,value",
    [("stall", 1.0), ("stall", -0.5), ("stall", "0.1"), ("stall", True), ("comm_range", "infinite"),
     ("comm_range", -1), ("stalls", -1), ("stalls", 1.5)],
)  # fmt: skip
def test_check_record_refuses_bad_conditions(tmp_path, field, value):
    world = run_method("dfs", 5, 5, [1], 2, stall=0.2)
    unit = benchmark.Unit("dfs", 5, 5, 2, 0, (1,), stall=0.2)
    record = benchmark.run_unit(unit)[0]
    assert record["stalls"] == world.metrics(0)["stalls"]
    benchmark.check_record(dict(record), "ok")
    with pytest.raises(BamaxError, match=field):
        benchmark.check_record({**record, field: value}, "line 1")


def test_a_report_of_two_conditions_is_refused():
    records = benchmark.run_unit(benchmark.Unit("dfs", 5, 5, 2, 0, (1, 2)))
    records += benchmark.run_unit(benchmark.Unit("dfs", 5, 5, 2, 0, (1, 2), stall=0.2))
    merged = benchmark.merge_records(records)  # both kept: their keys differ
    assert len(merged) == 4
    plain, _ = benchmark.build_report([r for r in merged if r["stall"] == 0])
    assert "stall" not in plain and all("stalls" not in g for g in plain["groups"])  # P = 0: the summary as before
    with pytest.raises(BamaxError, match="2 conditions"):
        benchmark.build_report(merged)


# -- the environments ---------------------------------------------------------------------------
def test_parallel_env_and_vector_env_share_the_stalls():
    env = bamax.parallel_env(7, 7, num_agents=3, stall=0.4)
    venv = bamax.vector_env(2, 7, 7, num_agents=3, stall=0.4)
    env.reset(seed=5)
    venv.reset(seed=5)  # env 0 is on maze seed 5
    keys, cut, rng, stalled = stall_keys(0, np.array([5])), stall_cut(0.4), np.random.default_rng(0), 0
    for t in range(1, 30):
        actions = rng.integers(0, 6, 3)
        _, _, _, _, infos = env.step({f"agent_{i}": int(a) for i, a in enumerate(actions)})
        venv.step(np.stack([actions, actions]))
        if not infos:
            break
        drawn = stall_draws(keys, t, 3)[0] < cut
        assert [infos[f"agent_{i}"]["stalled"] for i in range(3)] == drawn.tolist()
        np.testing.assert_array_equal(venv.world.pos[0], env.world.pos[0])
        stalled += int(drawn.sum())
    assert stalled > 0 and int(env.world.stalls.sum()) == stalled


def test_vector_env_restart_gives_the_new_maze_its_own_stall_key():
    venv = bamax.vector_env(3, 4, 5, 2, max_steps=50, stall=0.3)
    obs, _ = venv.reset(seed=3)
    for _ in range(5):
        obs, *_ = venv.step(obs["action_mask"].argmax(-1))
    envs = np.array([0, 2])
    venv._restart(envs)
    world = venv.world
    fresh = World([world.mazes[e] for e in envs], world.starts[envs], stall=0.3)
    np.testing.assert_array_equal(world.stall_rows[envs], fresh.stall_rows)


def test_gym_env_stalls_every_agent():
    import gymnasium

    env = gymnasium.make("bamax/Explore-v0", size=6, num_agents=3, stall=0.5)
    env.reset(seed=2)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(int(env.unwrapped.action_masks().argmax()))
        done = terminated or truncated
    world = env.unwrapped.world
    assert world.completed[0] and (world.stalls[0] > 0).all()
    with pytest.raises(BamaxError, match="stall"):
        gymnasium.make("bamax/Explore-v0", size=6, stall=1.0)

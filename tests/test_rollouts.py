"""``bamax``'s training recipe: counterfactual rollouts, the fit, determinism, the command."""

import json

import numpy as np
import pytest
import torch

from bamax.cli import main
from bamax.core.seeds import training_seeds
from bamax.explorers.learned import SHIPPED_MODEL, assigned_explorer
from bamax.learner.rollouts import (
    RolloutConfig,
    centred_targets,
    play,
    rollouts,
    train,
    validate,
    validation_steps,
)
from bamax.models.checkpoint import load_policy


def tiny(**overrides) -> RolloutConfig:
    base = dict(
        size=6,
        agents="3,2",
        seed=2,
        rounds=2,
        mazes_per_round=6,
        record_prob=0.5,
        epochs=2,
        batch_size=32,
        eval_mazes=4,
        family="paper",
        shape="rect",
        validation="paper",
    )
    base.update(overrides)
    return RolloutConfig(**base)


def test_centred_targets_rank_shorter_episodes_higher():
    lengths = np.array([[10.0, 12.0, 0, 0, 0, 0], [7.0, 7.0, 4.0, 0, 0, 0]])
    options = np.array([[1, 1, 0, 0, 0, 0], [1, 1, 1, 0, 0, 0]], dtype=bool)
    y = centred_targets(lengths, options)
    assert np.allclose(y[0, :2], [1.0, -1.0]) and np.allclose(y[1, :3], [-1.0, -1.0, 2.0])
    assert (y[~options] == 0).all()


def test_relative_targets_are_percent_of_the_played_episode():
    lengths = np.array([[10.0, 12.0, 0, 0, 0, 0], [7.0, 7.0, 4.0, 0, 0, 0]])
    options = np.array([[1, 1, 0, 0, 0, 0], [1, 1, 1, 0, 0, 0]], dtype=bool)
    y = centred_targets(lengths, options, np.array([0.5, 0.25]))
    assert np.allclose(y[0, :2], [2.0, -2.0]) and np.allclose(y[1, :3], [-4.0, -4.0, 8.0])


def test_a_mixed_recipe_trains_on_every_size_kind_and_team_and_validates_against_the_rule(tmp_path):
    config = tiny(
        sizes="6,7", family="paper,open", shape="rect", agents="2,1", validation="mix", validation_agents="1,3",
        target_scale="relative", features=13, rounds=1,
    )  # fmt: skip
    summary = train(config, tmp_path / "mix", progress=False)
    assert summary["decisions"] > 0 and len(summary["evals"]) == 1
    baseline = validation_steps(config, None, config.maze_kinds, [1, 3])
    assert baseline.shape == (4,) and (baseline > 0).all()
    assert validate(config, None, baseline) == 1.0  # the rule against itself
    net, sidecar = load_policy(tmp_path / "mix" / "best.safetensors")
    assert net.features == 13 and sidecar["config"]["sizes"] == "6,7"


def test_a_rollout_of_the_move_the_policy_takes_replays_the_played_episode():
    """Overriding a decision with the move the policy chose anyway changes nothing: the
    rollout copies are exact replays until the override (common random numbers)."""
    config = tiny(agents="3")
    rng = np.random.default_rng(0)
    seeds = training_seeds(rng, config.mazes_per_round)
    world, keys, records = play(config, None, seeds, 3, rng)
    lengths = rollouts(config, None, world, keys, records)
    b, step, agent, options, _ = records
    assert options.sum(1).min() >= 2
    # at least one allowed move per decision reproduces the played episode's length
    played = world.steps[b]
    assert ((lengths == played[:, None]) & options).any(1).all()


def test_under_a_communication_range_and_stalls_a_rollout_replays_the_played_episode():
    """Training under SPEC section 10's conditions: the rollout copies keep the played world's
    range and stall draws, so the move the policy chose reproduces the played length."""
    config = tiny(agents="3", comm_range="1", stall=0.2, features=14)
    rng = np.random.default_rng(4)
    world, keys, records = play(config, None, training_seeds(rng, config.mazes_per_round), 3, rng, comm_range=1)
    assert world.comm_range == 1 and world.stall == 0.2 and world.stalls.sum() > 0
    assert records[4].shape[2] == 14 and (records[4][..., 13] == 0.5).all()  # 1 / (1 + R)
    lengths = rollouts(config, None, world, keys, records)
    assert ((lengths == world.steps[records[0]][:, None]) & records[3]).any(1).all()


def test_a_run_started_from_the_shipped_model_plays_it_exactly_at_first():
    """``init``: the widened network (a zero weight on the communication column) makes every
    move the shipped model makes, with the shared map and with a finite range."""
    from bamax.learner.rollouts import initial_params
    from bamax.runner import run_method

    params = initial_params(tiny(init="shipped", features=14))
    assert params.features == 14 and (params.weights().w1[:, 13] == 0).all()
    for comm_range in ("inf", 2):
        shipped = run_method("bamax", 10, 10, range(4), 4, comm_range=comm_range, checkpoint=SHIPPED_MODEL)
        started = run_method(assigned_explorer(params.weights()), 10, 10, range(4), 4, comm_range=comm_range)
        np.testing.assert_array_equal(shipped.steps, started.steps)
        np.testing.assert_array_equal(shipped.pos, started.pos)


def test_training_under_a_communication_range_is_deterministic(tmp_path):
    config = dict(comm_range="1,inf", stall=0.1, features=14, rounds=1, validation="mix", validation_agents="2")
    first = train(tiny(**config), tmp_path / "a", progress=False)
    train(tiny(**config), tmp_path / "b", progress=False)
    _same_run(tmp_path / "a", tmp_path / "b")
    assert len(first["evals"]) == 1 and first["decisions"] > 0


def test_rollouts_on_threads_give_the_lengths_of_one_thread(monkeypatch):
    config = tiny(agents="3", mazes_per_round=12, rollout_batch=7)
    rng = np.random.default_rng(3)
    world, keys, records = play(config, None, training_seeds(rng, config.mazes_per_round), 3, rng)
    monkeypatch.setenv("BAMAX_THREADS", "1")
    one = rollouts(config, None, world, keys, records)
    monkeypatch.setenv("BAMAX_THREADS", "3")
    three = rollouts(config, None, world, keys, records)
    assert records[3].sum() > 3 * 7  # several batches
    np.testing.assert_array_equal(one, three)
    assert (one[records[3]] > 0).all() and (one[~records[3]] == 0).all()


def test_training_is_deterministic_and_writes_a_loadable_policy(tmp_path):
    first = train(tiny(), tmp_path / "a", progress=False)
    second = train(tiny(), tmp_path / "b", progress=False)
    assert first["decisions"] > 0 and first["rollouts"] >= 2 * first["decisions"]
    net_a, config = load_policy(tmp_path / "a" / "best.safetensors")
    net_b, _ = load_policy(tmp_path / "b" / "best.safetensors")
    for name, tensor in net_a.state_dict().items():
        assert torch.equal(tensor, net_b.state_dict()[name])
    assert config["config"]["recipe"] == "bamax" and config["config"]["size"] == 6
    assert first["evals"] == second["evals"]
    from bamax.runner import run_method

    assert run_method("bamax", 8, 8, range(3), 4, checkpoint=tmp_path / "a" / "best.safetensors").completed.all()


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--episodes", "10"], "--episodes belongs to the paper recipe"),
        (["--set", "record_prob=2"], "record_prob must be in (0, 1]"),
        (["--set", "agents=4,x"], "agents must be integers"),
        (["--set", "agents=200"], "agent count"),
        (["--set", "nonsense=1"], "--set expects FIELD=VALUE"),
        (["--set", "features=15"], "features must be"),
        (["--comm-range", "2,far"], "comm_range must be an integer >= 0 or inf"),
        (["--stall", "1.5"], "--stall: must be a probability"),
        (["--recipe", "paper", "--stall", "0.1"], "--stall belongs to the bamax recipe"),
        (["--recipe", "paper", "--comm-range", "2"], "--comm-range belongs to the bamax recipe"),
        (["--set", "init=/no/such/model.safetensors"], "no/such/model"),
        (["--set", "init=shipped", "--set", "hidden=16"], "set hidden and features to match"),
        (["--set", "sizes=10,x"], "sizes must be integers"),
        (["--set", "validation=seed7"], "validation must be one of paper, mix"),
        (["--set", "target_scale=log"], "target_scale must be one of steps, relative"),
    ],
)
def test_bad_training_options_exit_2_with_one_error_line(tmp_path, capsys, argv, message):
    out = tmp_path / "run"
    assert main(["train", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and message in err[0]
    assert not out.exists()


def test_the_shipped_model_records_its_recipe():
    from bamax.explorers.learned import SHIPPED_MODEL

    sidecar = json.loads(SHIPPED_MODEL.with_suffix(".json").read_text())
    assert sidecar["architecture"]["name"] == "bamax-move-q"
    assert sidecar["config"]["recipe"] == "bamax" and sidecar["config"]["size"] == 12
    assert sidecar["architecture"]["features"] == sidecar["config"]["features"] == 13


def _tensors(path):
    from safetensors.numpy import load_file

    return load_file(str(path))


def _same_run(a, b) -> None:
    for name in ("best.safetensors", "model.safetensors"):
        left, right = _tensors(a / name), _tensors(b / name)
        assert left.keys() == right.keys()
        assert all(np.array_equal(left[k], right[k]) for k in left)
    summary_a, summary_b = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    for key in ("rounds", "decisions", "rollouts", "updates", "evals", "best_eval"):
        assert summary_a[key] == summary_b[key], key


def test_a_stopped_run_resumes_to_the_same_tensors(tmp_path):
    config = tiny(rounds=3)
    train(config, tmp_path / "whole", progress=False)
    partial = train(config, tmp_path / "split", progress=False, stop_after=1)
    assert partial["rounds"] == 1
    train(config, tmp_path / "split", progress=False, resume=True)
    _same_run(tmp_path / "whole", tmp_path / "split")


def test_kill_9_then_resume_gives_the_tensors_of_an_uninterrupted_run(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    flags = ["--size", "6", "--seed", "2"]
    sets = ["agents=3,2", "rounds=5", "mazes_per_round=12", "record_prob=0.5", "epochs=2", "batch_size=32"]
    sets += ["eval_mazes=4", "family=paper", "shape=rect", "validation=paper"]
    argv = ["train", *flags, *(x for s in sets for x in ("--set", s))]
    killed = tmp_path / "killed"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    proc = subprocess.Popen([sys.executable, "-m", "bamax.cli", *argv, "--out", str(killed)], env=env)
    latest = killed / "state" / "latest.json"
    try:
        deadline = time.monotonic() + 120
        while not latest.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGKILL)  # mid-way through the second round (or later)
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert json.loads(latest.read_text())["rounds_done"] < 5  # killed before the end
    assert main(["train", "--out", str(killed), "--resume"]) == 0
    assert main([*argv, "--out", str(tmp_path / "whole")]) == 0
    _same_run(tmp_path / "whole", killed)


def test_resume_without_a_run_folder_is_one_error_line(tmp_path, capsys):
    assert main(["train", "--out", str(tmp_path / "none"), "--resume"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nothing to resume" in err[0]

"""``bamax``'s training recipe: counterfactual rollouts, the fit, determinism, the command."""

import json

import numpy as np
import pytest
import torch

from bamax.cli import main
from bamax.core.seeds import training_seeds
from bamax.learner.rollouts import OverridePolicy, RolloutConfig, centred_targets, play, rollouts, train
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
    )
    base.update(overrides)
    return RolloutConfig(**base)


def test_centred_targets_rank_shorter_episodes_higher():
    lengths = np.array([[10.0, 12.0, 0, 0, 0, 0], [7.0, 7.0, 4.0, 0, 0, 0]])
    options = np.array([[1, 1, 0, 0, 0, 0], [1, 1, 1, 0, 0, 0]], dtype=bool)
    y = centred_targets(lengths, options)
    assert np.allclose(y[0, :2], [1.0, -1.0]) and np.allclose(y[1, :3], [-1.0, -1.0, 2.0])
    assert (y[~options] == 0).all()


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


def test_override_policy_forces_exactly_one_move():
    class Flat:
        def reset(self, world, keys):
            pass

        def scores(self, world, deciding):
            return np.zeros(deciding.shape + (6,))

    from bamax.world import World

    world = World.from_seeds(5, 5, [1, 2], 2)
    policy = OverridePolicy(Flat(), np.array([0, 5]), np.array([1, 0]), np.array([3, 2]))
    scores = policy.scores(world, np.ones((2, 2), dtype=bool))
    assert scores[0, 1, 3] == np.inf and np.isfinite(scores[1]).all() and np.isfinite(scores[0, 0]).all()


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
        (["--set", "agents=4,x"], "team sizes"),
        (["--set", "agents=200"], "agent count"),
        (["--set", "nonsense=1"], "--set expects FIELD=VALUE"),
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
    assert sidecar["config"]["recipe"] == "bamax" and sidecar["config"]["size"] == 10

"""The BAMAX learner: observation, the paper's network, replay, rewards, checkpoints, training."""

from __future__ import annotations

import os
import pickle

import numpy as np
import pytest
import torch
from torch.nn import functional as F

from bamax.core.errors import CheckpointError
from bamax.features import observation as obs
from bamax.learner.paper.replay import ReplayBuffer
from bamax.learner.paper.rewards import team_reward
from bamax.models.checkpoint import check_paper_policy, load_policy, save_policy
from bamax.models.paper_network import BamaxQNetwork, area_weights
from bamax.world import StepInfo, World

torch.set_num_threads(1)


def small_world(rows=5, cols=6, seeds=(3, 4), k=3):
    return World.from_seeds(rows, cols, list(seeds), k)


# -- observation -------------------------------------------------------------------------
def test_images_follow_the_world():
    world = small_world()
    world.step(np.array([[0, 1, 2], [3, 4, 5]]))
    state = obs.compact_state(world)
    img = obs.images(state, world.rows, world.cols)
    b, k = world.num_mazes, world.num_agents
    assert img.shape == (b * k, 10, world.rows, world.cols)
    flat = img.reshape(b, k, 10, -1)
    for m in range(b):
        for i in range(k):
            np.testing.assert_array_equal(flat[m, i, 0], world.explored[m])
            np.testing.assert_array_equal(flat[m, i, 1], ~world.explored[m])
            assert flat[m, i, 2].sum() == 1 and flat[m, i, 2, world.pos[m, i]] == 1
            others = np.delete(world.pos[m], i)
            assert flat[m, i, 3].sum() == k - 1 and (flat[m, i, 3, others] == 1).all()
            for d in range(6):
                walls = ~world.open_sides[m, :, d] & world.explored[m]
                np.testing.assert_array_equal(flat[m, i, 4 + d], walls)


def test_local_observation_lists_walls_agents_and_explored_neighbours():
    world = small_world()
    local = obs.local_observation(world)
    assert local.shape == (2, 3, 18)
    for m in range(2):
        for i in range(3):
            cell = world.pos[m, i]
            for d in range(6):
                n = world.nbr[cell, d]
                assert local[m, i, d] == (not world.open_sides[m, cell, d])
                assert local[m, i, 6 + d] == (n >= 0 and world.occupied[m, n])
                assert local[m, i, 12 + d] == (n < 0 or world.explored[m, n])


# -- network -----------------------------------------------------------------------------
def test_layer_shapes_and_parameter_counts_match_the_paper_table():
    net = BamaxQNetwork(image_size=16)
    counts = {name: p.numel() for name, p in net.named_parameters()}
    assert counts["maps.weight"] == 4 * 32 * 1 * 1 and counts["maps.bias"] == 4 * 32  # four Conv 1x1 x32
    assert net.walls1.weight.shape == (32, 6, 5, 5)  # Conv 5x5 x32 on the six wall channels
    assert net.walls2.weight.shape == (64, 32, 5, 5)  # Conv 5x5 x64
    assert net.local1.weight.shape == (62, 18) and net.local2.weight.shape == (32, 62)  # Dense 62, 32
    # flatten: four 32 x S/2 x S/2 maps (MaxPool 2x2) + 64 x S/16 x S/16 walls (two MaxPool 4x4)
    assert net.flat_size == 4 * 32 * 8 * 8 + 64 * 1 * 1
    assert net.aggregate.weight.shape == (32, net.flat_size + 32)  # Dense 32
    assert net.action.weight.shape == (6, 32)  # Dense 6, linear
    expected = 128 + 128 + (32 * 6 * 25 + 32) + (64 * 32 * 25 + 64) + (62 * 18 + 62) + (32 * 62 + 32)
    expected += 32 * (net.flat_size + 32) + 32 + 6 * 32 + 6
    assert sum(counts.values()) == expected


def reference_forward(net, images, local):
    """The paper's table written out branch by branch (no fusions)."""
    r = net.reshape(images)
    branches = []
    for c in range(4):
        w, b = net.maps.weight[32 * c : 32 * c + 32], net.maps.bias[32 * c : 32 * c + 32]
        branches.append(F.max_pool2d(F.relu(F.conv2d(r[:, c : c + 1], w, b)), 2).flatten(1))
    walls = F.max_pool2d(F.relu(net.walls1(r[:, 4:])), 4)
    walls = F.max_pool2d(F.relu(net.walls2(walls)), 4).flatten(1)
    near = F.relu(net.local2(F.relu(net.local1(local))))
    return net.action(F.relu(net.aggregate(torch.cat(branches + [walls, near], 1))))


@pytest.mark.parametrize("shape", [(10, 10), (20, 20), (7, 13), (60, 60)])
def test_one_network_serves_every_grid_size_and_equals_the_table(shape):
    torch.manual_seed(0)
    net = BamaxQNetwork(image_size=16)
    images = torch.rand(3, 10, *shape)
    local = torch.rand(3, 18)
    q = net(images, local)
    assert q.shape == (3, 6)
    torch.testing.assert_close(q, reference_forward(net, images, local), rtol=1e-5, atol=1e-5)


def test_image_reshape_is_area_averaging_and_point_images_agree():
    for source in (5, 10, 16, 37, 60):
        weights = area_weights(source, 16)
        np.testing.assert_allclose(weights.sum(1), 1.0, rtol=1e-6)  # each output is a mean
        np.testing.assert_allclose(weights.sum(0), 16 / source, rtol=1e-5)  # every input counts alike
    net = BamaxQNetwork()
    cells = torch.tensor([0, 17, 59])
    one_hot = torch.zeros(3, 1, 6, 10)
    one_hot.view(3, -1)[torch.arange(3), cells] = 1
    torch.testing.assert_close(net.reshape.point_images(cells, 6, 10), net.reshape(one_hot)[:, 0])


def test_explorer_inputs_equal_the_full_observation_path():
    from bamax.explorers.learned import network_inputs

    torch.manual_seed(1)
    net = BamaxQNetwork()
    world = small_world(9, 11)
    world.step(np.array([[0, 3, 5], [1, 2, 4]]))
    which = np.array([[True, False, True], [False, True, True]])
    with torch.no_grad():
        fast = net.forward_parts(*network_inputs(net, world, which))
        full = obs.images(obs.compact_state(world), world.rows, world.cols)[which.reshape(-1)]
        local = obs.local_observation(world)[which]
        slow = reference_forward(net, torch.from_numpy(full), torch.from_numpy(local))
    torch.testing.assert_close(fast, slow, rtol=1e-5, atol=1e-5)


# -- replay ------------------------------------------------------------------------------
def fake_rows(n, cells=9, k=2, offset=0):
    state = {
        "explored": np.ones((n, cells), bool),
        "walls": np.full((n, cells), 7, np.uint8),
        "pos": np.arange(offset, offset + n)[:, None].repeat(k, 1) % cells,
        "agent": np.zeros(n, np.int16),
        "local": np.zeros((n, 18), np.uint8),
        "mask": np.ones((n, 6), bool),
    }
    return state


def test_replay_ring_buffer_wraps_and_samples_reproducibly():
    buf = ReplayBuffer(5, 9, 2)
    for start in (0, 3):
        n = 3
        buf.add(
            fake_rows(n, offset=start),
            np.arange(start, start + n),
            np.arange(start, start + n, dtype=float),
            np.ones(n),
            fake_rows(n, offset=start),
            np.zeros(n, bool),
        )
    assert len(buf) == 5 and buf.cursor == 1
    assert sorted(buf.arrays["action"].tolist()) == [1, 2, 3, 4, 5]  # the oldest (0) was overwritten
    a = buf.sample(np.random.default_rng(7), 64)
    b = buf.sample(np.random.default_rng(7), 64)
    np.testing.assert_array_equal(a["action"], b["action"])
    assert set(a["action"].tolist()) == {1, 2, 3, 4, 5}
    np.testing.assert_array_equal(a["reward"], a["action"])  # rows stay together
    restored = ReplayBuffer(5, 9, 2)
    restored.load_state_dict(buf.state_dict())
    np.testing.assert_array_equal(restored.arrays["action"], buf.arrays["action"])
    assert (restored.cursor, len(restored)) == (buf.cursor, len(buf))


# -- Bellman target, rewards ----------------------------------------------------------------
def test_bellman_target_masks_next_actions_and_stops_at_the_end():
    from bamax.learner.paper.train import bellman_target

    next_q = torch.tensor([[1.0, 5.0, 2.0, 0, 0, 0], [1.0, 5.0, 2.0, 0, 0, 0], [3.0, 0, 0, 0, 0, 0]])
    mask = torch.tensor([[1, 1, 1, 1, 1, 1], [1, 0, 1, 0, 0, 0], [0, 0, 0, 0, 0, 0]], dtype=torch.bool)
    target = bellman_target(
        torch.tensor([1.0, 1.0, 1.0]), torch.tensor([0.5, 0.25, 0.5]), torch.tensor([False, False, False]), next_q, mask
    )
    torch.testing.assert_close(target, torch.tensor([1 + 0.5 * 5, 1 + 0.25 * 2, 1.0]))
    done = bellman_target(torch.tensor([2.0]), torch.tensor([0.9]), torch.tensor([True]), next_q[:1], mask[:1])
    torch.testing.assert_close(done, torch.tensor([2.0]))


@pytest.mark.parametrize("name,sign", [("paper", 1), ("pocket", -1)])
def test_paper_and_pocket_rewards_are_the_formula(name, sign):
    """``pocket`` is the paper's reward with ``r_surrounding`` subtracted instead of added."""
    from bamax.learner.paper.rewards import get_reward

    world = World.from_seeds(6, 6, [5], 2)
    moved = np.array([[True, False]])
    collided = np.array([[False, True]])
    info = StepInfo(moved, collided, np.array([[True, False]]))
    r = get_reward(name)(world, info)
    explored = world.explored_count[0]
    unexplored = world.num_cells - explored
    for i, immediate in ((0, max(50, explored - unexplored)), (1, -20)):
        nbr = world.nbr[world.pos[0, i]]
        surrounding = sum(1 for n in nbr if n >= 0 and not world.explored[0, n])
        assert surrounding > 0  # the sign of the term is visible
        assert r[0, i] == immediate + sign * surrounding


def test_team_reward_sums_to_minus_the_steps():
    world = World.from_seeds(6, 6, [5], 3, max_steps=100_000)
    rng = np.random.default_rng(0)
    total = 0.0
    while not world.done.all():
        info = world.step(rng.integers(0, 6, size=(1, 3)))
        total += team_reward(world, info)[0, 0] + 5.0 * info.collided[0, 0]
    assert world.completed[0]
    assert total == world.num_cells - 3 - world.steps[0]


# -- checkpoints ------------------------------------------------------------------------------
def test_saved_checkpoint_reproduces_decisions_exactly(tmp_path):
    from bamax.runner import run_method

    torch.manual_seed(3)
    net = BamaxQNetwork()
    path = save_policy(tmp_path / "p.safetensors", net, {"mask": "unexplored"})
    a = run_method("bamax-paper", 10, 10, [20_000_000, 20_000_001], 4, network=net, record=True)
    b = run_method("bamax-paper", 10, 10, [20_000_000, 20_000_001], 4, checkpoint=path, record=True)
    assert [a.positions(m) for m in range(2)] == [b.positions(m) for m in range(2)]
    assert a.completed.all()


def _bad_checkpoint(tmp_path, name, data):
    path = tmp_path / name
    path.write_bytes(data)
    return path


def test_corrupt_truncated_random_and_wrong_checkpoints_are_clear_errors(tmp_path):
    from safetensors.torch import save

    good = save_policy(tmp_path / "good.safetensors", BamaxQNetwork())
    data = good.read_bytes()
    cases = {
        "empty": b"",
        "truncated": data[: len(data) // 3],
        "header-only": data[:100],
        "random": np.random.default_rng(0).bytes(5000),
        "json": b'{"not": "weights"}',
    }
    nan = {k: v.clone() for k, v in BamaxQNetwork().state_dict().items()}
    nan["action.bias"][2] = float("nan")
    cases["non-finite"] = save(
        nan, metadata={"format": "bamax-policy/1", "architecture": '{"name": "bamax-q", "image_size": 16}'}
    )
    for name, raw in cases.items():
        for reader in (load_policy, check_paper_policy):  # (the second without torch)
            with pytest.raises(CheckpointError):
                reader(_bad_checkpoint(tmp_path, f"{name}.safetensors", raw))
    with pytest.raises(CheckpointError, match="does not exist"):
        load_policy(tmp_path / "missing.safetensors")
    bigger = save_policy(tmp_path / "s32.safetensors", BamaxQNetwork(image_size=32))
    tensors = {k: v for k, v in BamaxQNetwork(32).state_dict().items()}
    wrong = tmp_path / "wrong.safetensors"
    wrong.write_bytes(
        save(tensors, metadata={"format": "bamax-policy/1", "architecture": '{"name": "bamax-q", "image_size": 16}'})
    )
    for reader in (load_policy, check_paper_policy):
        with pytest.raises(CheckpointError, match="wrong architecture"):
            reader(wrong)
    other = tmp_path / "other.safetensors"
    other.write_bytes(save({"w": torch.zeros(3)}, metadata={"format": "something/1"}))
    with pytest.raises(CheckpointError, match="not a BAMAX policy"):
        load_policy(other)
    assert load_policy(bigger)[0].image_size == 32
    assert check_paper_policy(bigger) == load_policy(bigger)[1]


@pytest.mark.parametrize("size,local", [(16, 18), (16, 24), (32, 18), (48, 24)])
def test_paper_shapes_are_the_networks_own(size, local):
    from bamax.models.checkpoint import paper_shapes

    net = BamaxQNetwork(image_size=size, local_size=local)
    assert paper_shapes(size, local) == {k: tuple(v.shape) for k, v in net.state_dict().items()}


def test_bamax_paper_checks_its_options_as_building_it_does(tmp_path):
    from bamax.core.errors import BamaxError
    from bamax.explorers import check_explorer, make_explorer
    from bamax.explorers.learned import SHIPPED_MODEL

    check_explorer("bamax-paper")  # the shipped model
    for options, message in [
        ({"checkpoint": SHIPPED_MODEL}, "holds a bamax-move-q network"),
        ({"checkpoint": tmp_path / "missing.safetensors"}, "does not exist"),
        ({"mask": "sideways"}, "unknown action mask"),
    ]:
        for check in (check_explorer, make_explorer):
            with pytest.raises(BamaxError, match=message):
                check("bamax-paper", **options)


class _Payload:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_a_pickle_crafted_to_run_code_is_never_executed(tmp_path):
    marker = tmp_path / "pwned"
    evil = tmp_path / "evil.safetensors"
    evil.write_bytes(pickle.dumps(_Payload(marker)))
    torch_style = tmp_path / "evil.pt"
    torch.save({"x": _Payload(marker)}, torch_style)
    for path in (evil, torch_style):
        with pytest.raises(CheckpointError):
            load_policy(path)
    from bamax.explorers.learned import BamaxExplorer

    with pytest.raises(CheckpointError):
        BamaxExplorer(checkpoint=evil)
    assert not marker.exists()


# -- training ---------------------------------------------------------------------------------
def tiny_config(**overrides):
    from bamax.learner.paper.train import TrainConfig

    base = dict(
        size=4,
        agents=1,
        episodes=96,
        seed=0,
        num_envs=16,
        learning_starts=16,
        batch_size=32,
        buffer_size=2000,
        eval_interval=48,
        eval_mazes=16,
        checkpoint_interval=48,
        mask="none",
        reward="team",
        eps_start=1.0,
        eps_end=0.05,
        exploration_fraction=0.5,
        target_update_interval=50,
        learning_rate=1e-3,
        updates_per_step=2,
        gamma=0.98,
        local_obs="paper",
        reward_scale=0.0,
    )
    base.update(overrides)
    return TrainConfig(**base)


def greedy_scores(net):
    """Mean steps of ``bamax`` (with the guarantee rules) and mean cells the network alone
    explores before the cap (``bamax-no-backtrack``) on 32 held-out 4x4 mazes, one agent."""
    from bamax.core.seeds import validation_seeds
    from bamax.explorers.learned import BamaxNoBacktrackExplorer, BamaxPaperExplorer
    from bamax.runner import run_method

    seeds = validation_seeds(32)
    assisted = run_method(BamaxPaperExplorer(network=net, mask="none", threads=None), 4, 4, seeds, 1)
    alone = run_method(BamaxNoBacktrackExplorer(network=net, mask="none", threads=None), 4, 4, seeds, 1)
    return assisted.steps.mean(), alone.explored_count.mean()


def test_short_training_run_improves_over_the_untrained_network(tmp_path):
    """Unmasked (mask=none) on 4x4 with one agent: the untrained net bumps into walls and
    dithers between explored cells; a short deterministic training run (96 episodes)
    must finish held-out mazes in clearly fewer steps and, without assistance, explore
    clearly more of the 16 cells (measured: 50.3 -> 28.9 steps, 1.9 -> 7.0 cells)."""
    from bamax.learner.paper.train import Trainer, train

    config = tiny_config()
    untrained_steps, untrained_cells = greedy_scores(Trainer(config, tmp_path / "u").net)
    trainer = train(config, tmp_path / "run", progress=False)
    trained_steps, trained_cells = greedy_scores(trainer.net)
    assert trained_steps < 0.8 * untrained_steps, (untrained_steps, trained_steps)
    assert trained_cells > untrained_cells + 3, (untrained_cells, trained_cells)
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    logged = EventAccumulator(str(tmp_path / "run" / "tb")).Reload().Tags()["scalars"]
    for tag in ("losses/td_loss", "charts/epsilon", "charts/episode_steps", "charts/coverage", "eval/steps"):
        assert tag in logged, (tag, logged)
    for name in ("best.safetensors", "best.json", "model.safetensors", "config.json", "summary.json"):
        assert (tmp_path / "run" / name).exists()


def test_resume_reproduces_the_uninterrupted_run(tmp_path):
    from bamax.learner.paper.train import train

    full = train(tiny_config(episodes=64, checkpoint_interval=32, eval_interval=0), tmp_path / "full", progress=False)
    half = train(
        tiny_config(episodes=64, checkpoint_interval=32, eval_interval=0),
        tmp_path / "half",
        progress=False,
        stop_after=40,
    )
    resumed = train(
        tiny_config(episodes=64, checkpoint_interval=32, eval_interval=0),
        tmp_path / "half",
        resume=True,
        progress=False,
    )
    assert half.counters.episodes == 48  # killed after episode 48; the last checkpoint is at 32
    assert resumed.counters.episodes == 64
    for a, b in zip(full.net.state_dict().values(), resumed.net.state_dict().values()):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    assert full.counters.updates == resumed.counters.updates


def test_extended_local_observation_counts_unexplored_cells_around_each_neighbour():
    world = small_world(7, 8)
    ext = obs.local_observation(world, extended=True)
    np.testing.assert_array_equal(ext[..., :18], obs.local_observation(world))
    for m in range(2):
        for i in range(3):
            for d in range(6):
                n = world.nbr[world.pos[m, i], d]
                expected = 0 if n < 0 else sum(1 for x in world.nbr[n] if x >= 0 and not world.explored[m, x])
                assert ext[m, i, 18 + d] == expected
    net = BamaxQNetwork(local_size=24)
    from bamax.explorers.learned import greedy_actions

    assert greedy_actions(net, world, world.active, "unexplored").shape == (6,)


def test_the_shipped_models_load_by_default_and_complete_mazes():
    from bamax.explorers.learned import PAPER_MODEL, SHIPPED_MODEL, BamaxExplorer, BamaxPaperExplorer
    from bamax.runner import run_method

    for path, cls in ((SHIPPED_MODEL, BamaxExplorer), (PAPER_MODEL, BamaxPaperExplorer)):
        assert path.exists() and path.with_suffix(".json").exists()
        explorer = cls()
        assert explorer.config["config"]["size"] == (12 if cls is BamaxExplorer else 10)  # the recipes' grids
        world = run_method(explorer, 12, 9, [20_000_000, 20_000_001, 20_000_002], 4)
        assert world.completed.all()
    paper = BamaxPaperExplorer().config["config"]
    assert (paper["reward"], paper["local_obs"], paper["mask"]) == ("paper", "paper", "unexplored")


def test_a_checkpoint_of_the_other_method_is_refused_with_a_clear_error():
    from bamax.explorers.learned import PAPER_MODEL, SHIPPED_MODEL, BamaxExplorer, BamaxPaperExplorer

    with pytest.raises(CheckpointError, match="bamax-paper policy"):
        BamaxExplorer(checkpoint=PAPER_MODEL)
    with pytest.raises(CheckpointError, match="a bamax policy"):
        BamaxPaperExplorer(checkpoint=SHIPPED_MODEL)

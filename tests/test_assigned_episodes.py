"""Compiled episodes of bamax, pocket-assigned and random-assigned equal step-by-step play; the
numpy weights, the compiled scorer, and the training hooks (override, recording, scorer)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from bamax.core.errors import CheckpointError
from bamax.core.rng import method_keys
from bamax.explorers import make_explorer
from bamax.explorers.assigned_episodes import NO_OVERRIDE
from bamax.explorers.learned import SHIPPED_MODEL, MovePolicy, assigned_explorer, load_move_weights
from bamax.features.moves import (
    DISTANCE_SCALE,
    RADIUS,
    _ring,
    lookahead_values,
    move_features,
    patch_table,
    pocket_counts,
    world_exists,
)
from bamax.maze.hexgrid import cube_coords
from bamax.models.move_weights import move_scores, scores_numpy
from bamax.runner import run_method, run_world
from bamax.world import World

METHODS = ["bamax", "pocket-assigned", "random-assigned"]
SEEDS = list(range(2000, 2012))
FAILURES = np.array([[0, 10**9, 10**9, 5], [3, 3, 40, 10**9], [10**9] * 4, [7, 1, 2, 60]] * 3)


def stepwise(explorer, rows, cols, k, seeds=SEEDS, **options):
    """``explorer`` played with ``act`` / ``World.step`` only (``on_step`` turns compiled episodes off)."""
    world = World.from_seeds(rows, cols, seeds, k, record=True, **options)
    return run_world(world, explorer, method_keys(0, np.array(seeds), explorer.name), on_step=lambda w: None)


def compiled(explorer, rows, cols, k, seeds=SEEDS, **options):
    assert explorer.compiled_episodes
    world = World.from_seeds(rows, cols, seeds, k, record=True, **options)
    return run_world(world, explorer, method_keys(0, np.array(seeds), explorer.name))


def assert_same_worlds(a, b):
    assert a.t == b.t
    for m in range(a.num_mazes):
        assert a.metrics(m) == b.metrics(m)
        assert a.positions(m) == b.positions(m)


def short_stall(make, limit):
    """An explorer whose convoy starts after ``limit`` steps without a new cell (the convoy runs often)."""
    explorer = make()
    reset = explorer.reset

    def reset_short(world, keys):
        reset(world, keys)
        explorer.convoy.limit = limit

    explorer.reset = reset_short
    return explorer


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(
    "size, k, options",
    [
        (9, 4, {}),
        (9, 4, {"max_steps": 23}),
        (9, 4, {"fail_at": FAILURES}),
        (10, 1, {"family": "open", "shape": "hexagon"}),
        (8, 2, {"family": "rooms", "shape": "ring"}),
        (11, 8, {"family": "braid", "shape": "blob"}),
        (12, 4, {"family": "braid", "fail_at": FAILURES}),
    ],
)
def test_compiled_episodes_equal_step_by_step_play(method, size, k, options):
    """Metrics and trajectories: caps, failures mid-episode, shapes, families, 1 to 8 agents."""
    a = compiled(make_explorer(method), size, size - 1, k, **options)
    b = stepwise(make_explorer(method), size, size - 1, k, **options)
    assert_same_worlds(a, b)
    if "fail_at" in options:
        assert a.failed.any()
    if "max_steps" in options:
        assert (a.end_reason == 3).any()


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("limit", [0, 3])
def test_convoys_in_compiled_episodes_equal_step_by_step_play(method, limit):
    a_explorer, b_explorer = (
        short_stall(lambda: make_explorer(method), limit),
        short_stall(lambda: make_explorer(method), limit),
    )
    a = compiled(a_explorer, 10, 10, 4, fail_at=FAILURES)
    b = stepwise(b_explorer, 10, 10, 4, fail_at=FAILURES)
    assert_same_worlds(a, b)
    assert a_explorer.convoy.convoy_steps == b_explorer.convoy.convoy_steps > 0


def test_many_assisted_agents_and_the_full_cost_path():
    """Eight agents on open grids: many assisted at once, mazes with too many candidate cells
    for the candidate kernel (``_full_costs``), more agents than frontier cells at the end."""
    seeds = list(range(40))
    for method in ("pocket-assigned", "bamax"):
        a = compiled(make_explorer(method), 12, 12, 8, seeds=seeds, family="open")
        b = stepwise(make_explorer(method), 12, 12, 8, seeds=seeds, family="open")
        assert_same_worlds(a, b)


def _explored_disc(k, radius=5, seeds=range(6)):
    """Open mazes with every cell within ``radius`` of agent 0 explored: agent 0 starts
    assisted with a ring of more frontier cells at one distance than the candidate kernel
    holds, so the coordinated assistance does the maze in full (``_full_costs``)."""
    world = World.from_seeds(16, 16, list(seeds), k, family="open", record=True)
    cube = cube_coords(16, 16)
    for b in range(world.num_mazes):
        near = np.abs(cube - cube[world.pos[b, 0]]).max(1) <= radius
        world.explored[b] |= near
    world.explored_count[:] = world.explored.sum(1)
    return world


def test_the_maze_in_full_path_equals_step_by_step_play():
    import bamax.explorers.assisted as assisted

    calls = []
    full = assisted._full_costs

    def counting(*args):
        calls.append(1)
        return full(*args)

    for method in ("pocket-assigned", "bamax"):
        a_explorer, b_explorer = make_explorer(method), make_explorer(method)
        a = run_world(_explored_disc(1), a_explorer, method_keys(0, np.arange(6), "bamax"))
        assisted._full_costs = counting
        try:
            b = run_world(_explored_disc(1), b_explorer, method_keys(0, np.arange(6), "bamax"), on_step=lambda w: None)
        finally:
            assisted._full_costs = full
        assert_same_worlds(a, b)
    assert calls


# -- the features and the scorer ---------------------------------------------------------
def numpy_pocket_lookahead(world):
    return pocket_counts(world), lookahead_values(world)


def numpy_move_features(world, which: np.ndarray) -> np.ndarray:
    """The feature table of bamax.features.moves in numpy (the formula the compiled features replaced)."""

    b_idx, agent = np.nonzero(which)
    k = world.num_agents
    cube = cube_coords(world.rows, world.cols).astype(np.int64)
    here = world.pos[b_idx, agent]
    target = world.nbr[here]  # (n, 6); -1 off grid
    cells = np.where(target >= 0, target, here[:, None])
    others = world.pos[b_idx]  # (n, k)
    is_other = np.arange(k)[None, :] != agent[:, None]

    def nearest_other(from_cells):  # (n, m) -> (n, m) hex distance to the nearest other agent
        gap = np.abs(cube[from_cells][:, :, None, :] - cube[others][:, None, :, :]).max(-1)
        return np.where(is_other[:, None, :], gap, 10**6).min(-1)

    to_c = nearest_other(cells).astype(np.float32)
    from_here = nearest_other(here[:, None])
    rows = b_idx[:, None, None]
    ring = _ring(RADIUS)
    around = patch_table(world.rows, world.cols)[cells]  # (n, 6, P)
    inside = around >= 0
    safe = np.maximum(around, 0)
    exists = inside & world_exists(world)[rows, safe]
    unexplored = exists & ~world.explored[rows, safe]
    occupant = np.zeros((world.num_mazes, world.num_cells), dtype=np.int64)  # agent index + 1
    occupant[np.repeat(np.arange(world.num_mazes), k), world.pos.reshape(-1)] = np.tile(
        np.arange(1, k + 1), world.num_mazes
    )
    who = np.where(exists, occupant[rows, safe] - 1, -1)
    other = (who >= 0) & (who != agent[:, None, None])
    first = (who >= 0) & (who < agent[:, None, None]) & (ring == 1)
    columns = [
        pocket_counts(world)[b_idx, agent] / 6.0,
        lookahead_values(world)[b_idx, agent] / 6.0,
        np.minimum(to_c / DISTANCE_SCALE, 1.0),
        np.clip(to_c - from_here, -1, 1),
        (other & (ring <= 2)).sum(-1),
        other.sum(-1),
        (unexplored & (ring <= 2)).sum(-1) / 18.0,
        unexplored.sum(-1) / 36.0,
        (exists & (ring <= 2)).sum(-1) / 18.0,
        first.any(-1),
        np.full(cells.shape, 1.0 / k),
        np.where(target >= 0, known_closed(world, b_idx, cells), 0) / 6.0,
        np.repeat(world.open_sides[b_idx, here].sum(-1)[:, None] / 6.0, 6, axis=1),
        np.full(cells.shape, 0.0 if world.comm_range == "inf" else 1.0 / (1 + world.comm_range)),
    ]
    return np.stack(columns, axis=-1).astype(np.float32)


def known_closed(world, b_idx, cells):
    """Sides of each cell known closed: off grid, a hole, or a wall of an explored neighbour."""
    across = world.nbr[cells]  # (n, 6, 6)
    rows = b_idx[:, None, None]
    safe = np.maximum(across, 0)
    wall = world.explored[rows, safe] & ~world.open_sides[rows, cells[..., None], np.arange(6)]
    return ((across < 0) | ~world_exists(world)[rows, safe] | wall).sum(-1)


def _mid_episode_worlds():
    cases = [(1, "paper", "rect", "inf"), (3, "rooms", "ring", 2), (4, "braid", "blob", "inf"), (8, "open", "rect", 0)]
    for k, family, shape, comm_range in cases:
        world = World.from_seeds(11, 9, list(range(6)), k, family=family, shape=shape, comm_range=comm_range)
        explorer = make_explorer("random-assigned")
        explorer.reset(world, np.arange(6, dtype=np.uint64))
        for _ in range(25):
            yield world
            world.step(explorer.act(world))


def test_compiled_move_features_equal_the_numpy_formula():
    count = 0
    for world in _mid_episode_worlds():
        which = world.active
        np.testing.assert_array_equal(move_features(world, which), numpy_move_features(world, which))
        count += which.sum()
    assert count > 100


def test_the_compiled_scorer_matches_torch_and_numpy():
    torch = pytest.importorskip("torch")
    from bamax.models.checkpoint import load_policy

    net, _ = load_policy(SHIPPED_MODEL)
    weights, _ = load_move_weights()
    for world in _mid_episode_worlds():
        which = world.active
        q = move_scores(world, which, weights)
        features = move_features(world, which)
        with torch.inference_mode():
            q_torch = net(torch.from_numpy(features)).numpy()
        np.testing.assert_allclose(q[which], q_torch, rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(q[which], scores_numpy(features, weights), rtol=1e-6, atol=1e-6)
        assert (q[~which] == 0).all()


def test_move_policy_of_a_torch_network_scores_as_its_weights():
    torch = pytest.importorskip("torch")
    from bamax.models.move_scorer import MoveQNetwork
    from bamax.models.move_weights import weights_from_network

    torch.manual_seed(0)
    net = MoveQNetwork()
    weights = weights_from_network(net)
    for world in _mid_episode_worlds():
        np.testing.assert_array_equal(
            MovePolicy(net).scores(world, world.active), move_scores(world, world.active, weights)
        )
        break
    with torch.no_grad():  # trained in place: the policy plays the new weights after its reset
        net.body[4].bias += 1.0
    policy = MovePolicy(net)
    before = policy.weights.b3.copy()
    with torch.no_grad():
        net.body[4].bias += 1.0
    policy.reset(None, None)
    assert policy.weights.b3[0] == pytest.approx(before[0] + 1.0)


# -- the numpy checkpoint loader ------------------------------------------------------------
def _rewrite(tmp_path, name, change):
    from safetensors import safe_open
    from safetensors.numpy import load_file, save_file

    with safe_open(str(SHIPPED_MODEL), "np") as f:
        metadata = f.metadata()
    arrays = load_file(str(SHIPPED_MODEL))
    arrays, metadata = change(dict(arrays), dict(metadata))
    path = tmp_path / name
    save_file(arrays, str(path), metadata=metadata)
    return path


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda a, m: ({**a, "body.0.weight": a["body.0.weight"][:, :9].copy()}, m), "expected"),
        (lambda a, m: ({**a, "body.2.bias": a["body.2.bias"].astype(np.float64)}, m), "float32"),
        (lambda a, m: ({**a, "body.4.bias": np.array([np.nan], dtype=np.float32)}, m), "non-finite"),
        (lambda a, m: ({k: v for k, v in a.items() if k != "body.2.weight"}, m), "missing"),
        (lambda a, m: ({**a, "extra": np.zeros(1, np.float32)}, m), "unexpected"),
        (
            lambda a, m: (a, {**m, "architecture": '{"name": "bamax-move-q", "features": 10, "hidden": [16, 32]}'}),
            "expected",
        ),
        (lambda a, m: (a, {**m, "architecture": "not json"}), "usable"),
        (lambda a, m: (a, {**m, "format": "other/1"}), "not a BAMAX policy"),
    ],
)
def test_bad_move_scorer_files_are_checkpoint_errors(tmp_path, change, message):
    from bamax.models.checkpoint import load_move_weights as load

    path = _rewrite(tmp_path, "bad.safetensors", change)
    with pytest.raises(CheckpointError, match=message):
        load(path)


def test_the_numpy_weights_are_the_torch_weights():
    pytest.importorskip("torch")
    from bamax.models.checkpoint import load_policy

    net, _ = load_policy(SHIPPED_MODEL)
    weights, config = load_move_weights()
    state = net.state_dict()
    for array, name in zip(
        weights, ("body.0.weight", "body.0.bias", "body.2.weight", "body.2.bias", "body.4.weight", "body.4.bias")
    ):
        np.testing.assert_array_equal(array, state[name].numpy())
    assert config  # the shipped sidecar
    with pytest.raises(CheckpointError, match="bamax-paper"):
        load_move_weights(SHIPPED_MODEL.parent / "bamax_paper_g10.safetensors")


def test_bamax_episodes_and_benchmarks_never_import_torch(tmp_path):
    code = (
        "import sys\n"
        "from bamax.cli import main\n"
        f"main(['episode', '--method', 'bamax', '--size', '8', '--agents', '3', '--out', {str(tmp_path / 'e')!r}])\n"
        "main(['benchmark', '--methods', 'bamax,pocket-assigned', '--sizes', '6', '--mazes', '2', '--workers', '1',"
        f" '--out', {str(tmp_path / 'b')!r}])\n"
        "assert 'torch' not in sys.modules, 'torch was imported'\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]


# -- the training hooks ----------------------------------------------------------------------
def _override_rows(seeds, k):
    rng = np.random.default_rng(3)
    rows = np.array([[rng.integers(0, 12), rng.integers(0, k), rng.integers(0, 6)] for _ in seeds], dtype=np.int64)
    rows[1] = NO_OVERRIDE
    return rows


@pytest.mark.parametrize("scorer", ["network", "pocket", "random"])
def test_override_and_recording_hooks_compiled_equal_step_by_step(scorer):
    weights, _ = load_move_weights()
    chosen = weights if scorer == "network" else scorer
    override = _override_rows(SEEDS, 4)
    a_explorer = assigned_explorer(chosen, override=override, record=True)
    b_explorer = assigned_explorer(chosen, override=override, record=True)
    a = compiled(a_explorer, 9, 8, 4, fail_at=FAILURES)
    b = stepwise(b_explorer, 9, 8, 4, fail_at=FAILURES)
    assert_same_worlds(a, b)
    ra, rb = a_explorer.recorder.records(), b_explorer.recorder.records()
    assert ra.maze.size > 20
    for x, y in zip(ra, rb):
        np.testing.assert_array_equal(x, y)


def test_the_scorer_argument_plays_the_named_methods():
    weights, _ = load_move_weights()
    for scorer, method in ((weights, "bamax"), ("pocket", "pocket-assigned"), ("random", "random-assigned")):
        a = compiled(assigned_explorer(scorer), 9, 8, 4)
        named = make_explorer(method)
        world = World.from_seeds(9, 8, SEEDS, 4, record=True)
        b = run_world(world, named, method_keys(0, np.array(SEEDS), "bamax"))
        assert_same_worlds(a, b)
    with pytest.raises(ValueError):
        assigned_explorer("greedy")


def test_recording_equals_the_training_loops_recording_policy():
    """Recording with probability 1 in ``RecordingPolicy`` records the very same decisions."""
    pytest.importorskip("torch")
    from rollout_oracle import RecordingPolicy

    from bamax.explorers.assisted import AssistedExplorer
    from bamax.explorers.pocket import pocket_policy

    recording = RecordingPolicy(pocket_policy(), np.random.default_rng(0), 1.0)
    old = AssistedExplorer(recording, assistance="assigned", claims=True, name="bamax")
    stepwise(old, 9, 8, 4)
    explorer = assigned_explorer("pocket", record=True)
    compiled(explorer, 9, 8, 4)
    new = explorer.recorder.records()
    b, t, i, options, features = (np.concatenate(x) for x in zip(*recording.records))
    order = np.lexsort((i, b, t))
    for x, y in zip(new, (b[order], t[order], i[order], options[order], features[order])):
        np.testing.assert_array_equal(x, y)


def test_override_plays_the_forced_move():
    """At the override's step the agent (deciding, the side free) plays that move: the step-by-step
    play of the training loop's ``OverridePolicy`` gives the same episodes."""
    pytest.importorskip("torch")
    from rollout_oracle import OverridePolicy

    from bamax.explorers.assisted import AssistedExplorer
    from bamax.explorers.pocket import pocket_policy

    recording = assigned_explorer("pocket", record=True)
    plain = compiled(recording, 9, 8, 4)
    records = recording.recorder.records()
    override = np.tile(np.array(NO_OVERRIDE), (len(SEEDS), 1))
    for m in range(len(SEEDS)):  # each maze's first decision with a choice, forced to its last option
        row = np.flatnonzero(records.maze == m)[0]
        override[m] = records.step[row], records.agent[row], np.flatnonzero(records.options[row])[-1]
    old = AssistedExplorer(
        OverridePolicy(pocket_policy(), override[:, 0], override[:, 1], override[:, 2]),
        assistance="assigned",
        claims=True,
        name="bamax",
    )
    a = compiled(assigned_explorer("pocket", override=override), 9, 8, 4)
    b = stepwise(old, 9, 8, 4)
    assert_same_worlds(a, b)
    assert any(a.positions(m) != plain.positions(m) for m in range(len(SEEDS)))


def test_play_assigned_is_the_training_entry_point():
    from bamax.runner import play_assigned

    keys = method_keys(0, np.array(SEEDS), "bamax")
    world, records = play_assigned(World.from_seeds(9, 8, SEEDS, 4, record=True), keys, "pocket", record=True)
    explorer = assigned_explorer("pocket", record=True)
    same = compiled(explorer, 9, 8, 4)
    assert_same_worlds(world, same)
    for x, y in zip(records, explorer.recorder.records()):
        np.testing.assert_array_equal(x, y)
    world, nothing = play_assigned(World.from_seeds(9, 8, SEEDS, 4), keys, load_move_weights()[0])
    assert nothing is None and world.done.all()


def test_a_network_reads_only_its_own_feature_columns(tmp_path):
    """A 10-input network (the 0.3 release's inputs) loads and scores from the first 10 columns
    only: columns appended later never change an older model's moves."""
    from bamax.features.moves import LEGACY_FEATURES, NUM_FEATURES
    from bamax.learner.fit import ScorerParams
    from bamax.models.checkpoint import save_policy

    params = ScorerParams.initial(LEGACY_FEATURES, (8, 8), np.random.default_rng(5))
    path = save_policy(tmp_path / "legacy.safetensors", params, {"recipe": "bamax"})
    weights, _ = load_move_weights(path)
    assert weights.w1.shape == (8, LEGACY_FEATURES)
    features = np.random.default_rng(6).random((20, 6, NUM_FEATURES)).astype(np.float32)
    changed = features.copy()
    changed[..., LEGACY_FEATURES:] = 7.0
    np.testing.assert_array_equal(scores_numpy(features, weights), scores_numpy(changed, weights))
    assert run_method(assigned_explorer(weights), 8, 8, range(4), 3).completed.all()
    wide = ScorerParams.initial(NUM_FEATURES, (8, 8), np.random.default_rng(5))
    assert not np.array_equal(scores_numpy(features, wide.weights()), scores_numpy(changed, wide.weights()))

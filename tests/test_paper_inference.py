"""``bamax-paper``'s inference path gives the decisions of the plain forward pass, bit for bit.

:func:`bamax.models.paper_inference.q_values` must equal ``BamaxQNetwork.forward_parts``
exactly (not within a tolerance: a last-bit change can flip a near-tie and change a
record), and :func:`bamax.explorers.learned.greedy_actions`, which computes Q only for
agents with two or more allowed moves, must choose what the full batch chooses.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torch.nn import functional as F

from bamax.core.seeds import evaluation_seeds
from bamax.explorers.assisted import own_views
from bamax.explorers.learned import BamaxPaperExplorer, action_mask, greedy_actions, network_inputs, scored_q
from bamax.features import observation as obs
from bamax.models.paper_inference import (
    MIN_ROWS,
    Workspace,
    dropping_rows_is_exact,
    first_product_table,
    pointwise_relu_pool,
    position_maps,
    q_values,
    relu_pool,
    resized_shared,
    rows_to_score,
    shared_images_into,
)
from bamax.models.paper_network import BamaxQNetwork, pointwise_conv_relu_pool
from bamax.runner import run_method


def random_inputs(gen: torch.Generator, b: int, n: int, size: int = 16):
    """Inputs of ``forward_parts`` with the value ranges of real ones (images in [0, 1],
    ``other`` positions of either sign, 0/1 local observations) and exact ties (zeros)."""
    shared = torch.rand(b, 8, size, size, generator=gen) * (torch.rand(b, 8, size, size, generator=gen) < 0.7)
    positions = torch.rand(n, 2, size, size, generator=gen) - 0.2 * (torch.rand(n, 2, size, size, generator=gen) < 0.1)
    local = (torch.rand(n, 18, generator=gen) < 0.5).float()
    maze = torch.randint(0, b, (n,), generator=gen)
    return shared, positions, local, maze


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_q_values_equal_forward_parts_bit_for_bit(seed):
    torch.manual_seed(seed)
    gen = torch.Generator().manual_seed(100 + seed)
    work = Workspace()  # reused across the calls, as the explorer does
    for net in (BamaxQNetwork(), BamaxPaperExplorer().network):
        for b, n in ((1, 1), (2, 3), (3, 7), (5, 4), (17, 60), (40, 150)):
            inputs = random_inputs(gen, b, n)
            with torch.inference_mode():
                want = net.forward_parts(*inputs)
                got = q_values(net, *inputs, work=work)
            assert got.shape == (n, 6) and torch.isfinite(got).all()
            assert torch.equal(got, want), (b, n)


def test_the_compiled_steps_equal_torch_for_other_shapes():
    gen = torch.Generator().manual_seed(7)
    x = torch.rand(9, 3, 20, 20, generator=gen) - 0.5
    weight, bias = torch.randn(3, 5, generator=gen), torch.randn(3, 5, generator=gen)
    out = np.empty((9, 3 * 5 * 100), dtype=np.float32)
    pointwise_relu_pool(x.numpy(), weight.numpy(), bias.numpy(), out)
    assert torch.equal(torch.from_numpy(out), pointwise_conv_relu_pool(x, weight.view(-1, 1, 1, 1), bias.view(-1)))
    pooled = np.empty((9, 3, 5, 5), dtype=np.float32)
    relu_pool(x.numpy(), 4, pooled)
    assert torch.equal(torch.from_numpy(pooled), F.max_pool2d(F.relu(x), 4))


def test_shared_images_are_those_of_the_observation_module():
    rng = np.random.default_rng(3)
    seen = rng.random((6, 35)) < 0.5
    walls = rng.integers(0, 64, (6, 35)).astype(np.uint8)
    mazes = np.array([4, 0, 5])
    out = np.empty((3, 8, 35), dtype=np.float32)
    shared_images_into(seen, walls, mazes, out)
    known = np.where(seen, walls, 0).astype(np.uint8)
    assert np.array_equal(out.reshape(3, 8, 5, 7), obs.shared_images(seen[mazes], known[mazes], 5, 7))


def test_rows_to_score_keep_the_full_batch_or_at_least_min_rows():
    assert rows_to_score(np.array([True, False, False])).tolist() == [0, 1, 2]  # n < MIN_ROWS: all
    assert rows_to_score(np.zeros(6, bool)).tolist() == []  # no Q is read
    assert rows_to_score(np.array([False, False, True, False, False, True])).tolist() == [0, 1, 2, 5]
    needed = np.arange(10) % 3 == 0
    assert rows_to_score(needed).tolist() == [0, 3, 6, 9]
    assert len(rows_to_score(np.r_[True, np.zeros(20, bool)])) == MIN_ROWS


@pytest.mark.parametrize("rows", [1, MIN_ROWS, 9, 57])
def test_a_row_of_the_dense_layers_keeps_its_bits_in_any_batch_of_min_rows(rows):
    """What makes dropping rows exact: torch's CPU matrix products give a row the same bits
    in every batch of at least MIN_ROWS rows (a smaller batch is only ever computed whole),
    on every machine where the once-per-process check says so (greedy_actions drops rows
    only there)."""
    net = BamaxPaperExplorer().network
    if not dropping_rows_is_exact(net.image_size, net.local_size):
        return  # (nothing is dropped here: test_with_several_torch_threads_... covers the fallback)
    gen = torch.Generator().manual_seed(rows)
    full_inputs = random_inputs(gen, 12, 80)
    shared, positions, local, maze = full_inputs
    with torch.inference_mode():
        full = net.forward_parts(*full_inputs)
        keep = torch.randperm(80, generator=gen)[: max(rows, MIN_ROWS)].sort().values
        mazes, index = torch.unique(maze[keep], return_inverse=True)
        if len(mazes) < MIN_ROWS:  # as rows_to_score pads the mazes
            mazes = torch.unique(torch.cat([mazes, torch.arange(MIN_ROWS)]))[:MIN_ROWS]
            index = torch.searchsorted(mazes, maze[keep])
        part = net.forward_parts(shared[mazes], positions[keep], local[keep], index)
    assert torch.equal(part, full[keep])


def reference_greedy(net, world, which, mask):
    """The decisions as first implemented: Q of every row in one batch, then the masked argmax."""
    with torch.inference_mode():
        q = net.forward_parts(*network_inputs(net, world, which)).numpy()
    return np.where(action_mask(world, mask)[which], q, -np.inf).argmax(-1)


class CheckedPolicy:
    """The explorer's policy, asserting at every step that its choices are the reference's."""

    def __init__(self, policy):
        self.policy, self.calls, self.skipped = policy, 0, 0

    def reset(self, world, keys):
        self.policy.reset(world, keys)

    def __call__(self, world, deciding):
        actions = self.policy(world, deciding)
        for view, which in own_views(world, deciding):  # each agent's own map (finite range)
            want = reference_greedy(self.policy.network, view, which, self.policy.mask)
            assert np.array_equal(actions[which], want)
        self.calls += 1
        self.skipped += int((action_mask(world, self.policy.mask)[deciding].sum(-1) < 2).sum())
        return actions


@pytest.mark.parametrize("size, mazes, comm_range", [(10, 12, "inf"), (24, 3, "inf"), (12, 4, 2)])
def test_greedy_actions_choose_what_the_full_batch_chooses_every_step(size, mazes, comm_range):
    explorer = BamaxPaperExplorer()
    checked = explorer.policy = CheckedPolicy(explorer.policy)
    world = run_method(explorer, size, size, list(evaluation_seeds(mazes)), 4, comm_range=comm_range)
    assert world.completed.all() and checked.calls > 20 and checked.skipped > 0


def test_greedy_actions_on_small_batches_and_with_nothing_to_choose():
    net = BamaxPaperExplorer().network
    world = run_method("random", 7, 9, [5, 6], 3, max_steps=4)
    for which in (np.array([[True, False, False], [False, False, False]]), np.ones((2, 3), bool)):
        allowed = action_mask(world, "open")[which]
        want = reference_greedy(net, world, which, "open")
        assert np.array_equal(greedy_actions(net, world, which, "open", work=Workspace()), want)
        assert np.all(allowed[np.arange(len(want)), want])
    assert greedy_actions(net, world, np.zeros((2, 3), bool), "open").shape == (0,)


@pytest.mark.parametrize("rows, cols", [(10, 10), (12, 9), (7, 13), (20, 20), (33, 57), (60, 60), (100, 100)])
def test_the_looked_up_first_product_is_the_layers_own(rows, cols):
    """The Image Reshape Layer's output from :func:`first_product_table` equals the layer's
    two products on the images, bit for bit, for random maps of grids smaller and larger
    than the layer's 16 x 16 (one to seven input rows per output row)."""
    net = BamaxPaperExplorer().network
    rng = np.random.default_rng(rows * cols)
    for fraction in (0.05, 0.5, 0.95):
        seen = rng.random((9, rows * cols)) < fraction
        walls = rng.integers(0, 64, (9, rows * cols)).astype(np.uint8)
        mazes = np.array([8, 0, 3, 4, 5])
        images = np.empty((5, 8, rows * cols), dtype=np.float32)
        shared_images_into(seen, walls, mazes, images)
        with torch.inference_mode():
            want = net.reshape(torch.from_numpy(images).view(5, 8, rows, cols))
            got = resized_shared(net, seen, walls, mazes, rows, cols, Workspace())
        assert torch.equal(got, want)
    assert first_product_table(net.reshape, 200, 200) is None  # 13 rows per output row: computed


@pytest.mark.parametrize(
    "rows, cols, agents", [(10, 10, 1), (12, 9, 4), (60, 60, 4), (40, 40, 9), (20, 20, 16), (20, 20, 24)]
)
def test_position_maps_are_those_of_the_position_images(rows, cols, agents):
    """The own / other branches straight from the cells equal the branches of the images
    (own image, and the sum of every agent's image, in torch's order, less own); with more
    than SEQUENTIAL_SUM_AGENTS agents they are the branches of torch's images."""
    net = BamaxPaperExplorer().network
    rng = np.random.default_rng(agents)
    pos = rng.integers(0, rows * cols, (7, agents))
    pos[0, :] = pos[0, 0]  # agents on one cell: the sum of equal images
    maze, agent = np.repeat(np.arange(7), agents), np.tile(np.arange(agents), 7)
    with torch.inference_mode():
        images = net.reshape.point_images(torch.from_numpy(pos), rows, cols)
        own = images[torch.from_numpy(maze), torch.from_numpy(agent)]
        other = images.sum(1)[torch.from_numpy(maze)] - own
        half = net.maps.weight.shape[0] // 2
        want = pointwise_conv_relu_pool(torch.stack([own, other], 1), net.maps.weight[half:], net.maps.bias[half:])
        got = position_maps(net, pos, maze, agent, rows, cols, Workspace())
    assert torch.equal(got, want)


@pytest.mark.parametrize("size, agents", [(10, 4), (30, 6)])
def test_scored_q_gives_the_rows_of_the_full_batch_bit_for_bit(size, agents):
    net = BamaxPaperExplorer().network
    world = run_method("random", size, size, list(evaluation_seeds(5)), agents, max_steps=size)
    rng = np.random.default_rng(size)
    for _ in range(4):
        which = world.active & (rng.random(world.active.shape) < 0.7)
        with torch.inference_mode():
            full = net.forward_parts(*network_inputs(net, world, which))
            rows = rows_to_score(rng.random(len(full)) < 0.2)
            got = scored_q(net, world, which, rows, work=Workspace())
        assert torch.equal(got, full[torch.from_numpy(rows)])


def test_with_several_torch_threads_every_row_is_computed(monkeypatch):
    """With more than one thread a row's bits depend on the batch size in more ways, so
    greedy_actions falls back to the plain path's whole batch."""
    import bamax.explorers.learned as learned

    net = BamaxPaperExplorer().network
    world = run_method("random", 12, 12, list(evaluation_seeds(4)), 4, max_steps=6)
    every = np.ones((4, 4), bool)  # every agent's choice (the episode ended: none is active)
    seen = []
    real = learned.scored_q
    monkeypatch.setattr(learned, "scored_q", lambda *args, **kw: seen.append(len(args[3])) or real(*args, **kw))
    exact = []
    for threads in (1, 2):
        torch.set_num_threads(threads)
        try:
            want = reference_greedy(net, world, every, "unexplored")  # 5 of 16 with one move
            assert np.array_equal(greedy_actions(net, world, every, "unexplored"), want)
            exact.append(dropping_rows_is_exact(net.image_size, net.local_size))
        finally:
            torch.set_num_threads(1)
    assert [rows < 16 for rows in seen] == exact  # rows are dropped only where that is exact


def test_the_exactness_check_notices_rows_whose_bits_follow_the_batch(monkeypatch):
    """A product whose rows depend on the batch size (as torch's do with two threads here)
    makes the check say no, and then greedy_actions computes every row."""
    from bamax.models import paper_inference
    from bamax.models.paper_network import BamaxQNetwork

    real = BamaxQNetwork.forward_parts

    def batch_dependent(self, shared, positions, local, maze):
        q = real(self, shared, positions, local, maze)
        return q + 1e-3 * (len(q) % 7 == 0)  # another rounding in some batch sizes

    monkeypatch.setattr(BamaxQNetwork, "forward_parts", batch_dependent)
    paper_inference._rows_are_batch_free.cache_clear()
    try:
        assert not dropping_rows_is_exact(16, 18)
    finally:
        paper_inference._rows_are_batch_free.cache_clear()

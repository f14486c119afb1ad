"""The bamax recipe's hand-written fit: torch's Adam on the same loss, in float64 (torch as the oracle)."""

import numpy as np
import torch

from bamax.learner.fit import ScorerParams, fit_epoch
from bamax.models.move_scorer import MoveQNetwork
from bamax.models.move_weights import TENSOR_NAMES


def _problem(n=700, seed=0):
    rng = np.random.default_rng(seed)
    views = rng.random((n, 6, 13)).astype(np.float32)  # 13 columns, the network reads the first 10
    options = rng.random((n, 6)) < 0.5
    options[:, :2] = True
    targets = np.where(options, rng.normal(size=(n, 6)), 0.0)
    return views, options, targets


def test_fit_epochs_follow_torch_adam_on_the_centred_loss():
    views, options, targets = _problem()
    params = ScorerParams.initial(10, (32, 32), np.random.default_rng(1))
    net = MoveQNetwork((32, 32), features=10).double()
    net.load_state_dict({k: torch.from_numpy(v) for k, v in params.tensors(np.float64).items()})
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)
    x, m, y = torch.from_numpy(views).double(), torch.from_numpy(options.astype(float)), torch.from_numpy(targets)
    for epoch in range(2):
        order = np.random.default_rng(epoch).permutation(len(views))
        ours = fit_epoch(params, views, options, targets, order, 128, 1e-3)
        theirs = []
        for start in range(0, len(order), 128):
            idx = torch.from_numpy(order[start : start + 128])
            q, mask = net(x[idx]), m[idx]
            centred = q - (q * mask).sum(1, keepdim=True) / mask.sum(1, keepdim=True)
            loss = ((centred - y[idx]) ** 2 * mask).sum() / mask.sum()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            theirs.append(loss.item())
        assert np.allclose(ours, theirs, rtol=1e-10)
    for name in TENSOR_NAMES:
        assert np.allclose(params.tensors(np.float64)[name], net.state_dict()[name].numpy(), atol=1e-10), name
    assert params.adam_t == 2 * len(ours)


def test_the_same_fit_twice_gives_the_same_bits():
    views, options, targets = _problem(300)
    runs = []
    for _ in range(2):
        params = ScorerParams.initial(10, (8, 8), np.random.default_rng(3))
        fit_epoch(params, views, options, targets, np.arange(300), 64, 1e-2)
        runs.append(params.theta.copy())
    assert runs[0].tobytes() == runs[1].tobytes()
    assert not np.array_equal(runs[0], ScorerParams.initial(10, (8, 8), np.random.default_rng(3)).theta)

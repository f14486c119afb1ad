"""Fitting ``bamax``'s move scorer in float64 with a fixed order of every sum: the same weights on any CPU.

The rollout recipe (:mod:`bamax.learner.rollouts`) regresses the centred Q of each decision's
allowed moves onto the centred negative team lengths. Fitting that with torch gave other
weights on another processor (its CPU kernels pick their summation order and vector width by
the machine). Here the network (:class:`~bamax.models.move_scorer.MoveQNetwork`'s layers:
``F -> H1 -> H2 -> 1``, ReLU) is fitted by hand-written forward and backward passes and Adam
in compiled loops:

* float64 throughout (the weights are stored as float32 for inference, as before);
* every sum runs in one documented order (bias first, then inputs in index order; the batch's
  gradient in row order) and no fast-math, so the compiler neither reorders nor fuses
  floating-point operations;
* only ``+ - * /`` and ``sqrt`` (correctly rounded by IEEE 754), powers of Adam's betas by
  repeated multiplication -- no library function whose last bit may differ between machines;
* the initial weights come from :class:`numpy.random.Generator` (PCG64, the same on every
  platform), drawn as torch's ``nn.Linear`` does: ``U(-1/sqrt(fan_in), 1/sqrt(fan_in))``.

All parameters live in one flat float64 vector (:class:`ScorerParams`), in ``nn.Linear``'s
layout and order (``body.0.weight`` ``(H1, F)``, ``body.0.bias``, ``body.2.weight`` ``(H2, H1)``,
``body.2.bias``, ``body.4.weight`` ``(1, H2)``, ``body.4.bias``), which is also what a checkpoint
stores and what the compiled scorer reads.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from bamax.models.move_weights import MoveWeights, check_weights, weight_shapes

#: Adam's hyperparameters (torch's defaults, which the recipe always used).
BETA1, BETA2, EPS = 0.9, 0.999, 1e-8


@dataclass
class ScorerParams:
    """The move scorer's weights as one flat float64 vector, and its Adam state."""

    features: int
    hidden: tuple[int, int]
    theta: np.ndarray
    """All weights, in :data:`bamax.models.move_weights.TENSOR_NAMES` order, each tensor row-major."""
    adam_m: np.ndarray = None  # type: ignore[assignment]  # set in __post_init__
    """Adam's first moments (same layout as ``theta``)."""
    adam_v: np.ndarray = None  # type: ignore[assignment]  # set in __post_init__
    """Adam's second moments."""
    adam_t: int = 0
    """Adam steps taken."""
    adam_powers: tuple[float, float] = (1.0, 1.0)
    """``(beta1 ** t, beta2 ** t)``, kept as running products (no ``pow`` whose last bit may vary)."""

    def __post_init__(self) -> None:
        self.hidden = (int(self.hidden[0]), int(self.hidden[1]))
        self.theta = np.ascontiguousarray(self.theta, dtype=np.float64)
        size = sum(int(np.prod(s)) for s in weight_shapes(self.features, self.hidden).values())
        if self.theta.shape != (size,):
            raise ValueError(f"theta has {self.theta.shape}, expected ({size},)")
        if self.adam_m is None:
            self.adam_m = np.zeros(size)
        if self.adam_v is None:
            self.adam_v = np.zeros(size)

    @classmethod
    def initial(cls, features: int, hidden: tuple[int, int], rng: np.random.Generator) -> ScorerParams:
        """``nn.Linear``'s default initialisation, drawn from ``rng``: weight, then bias, per layer."""
        parts: list[np.ndarray] = []
        for shape in weight_shapes(features, hidden).values():
            fan_in = shape[1] if len(shape) == 2 else parts[-1].shape[1]
            bound = 1.0 / np.sqrt(fan_in)
            parts.append(rng.uniform(-bound, bound, size=shape))
        return cls(features, hidden, np.concatenate([p.reshape(-1) for p in parts]))

    def tensors(self, dtype=np.float32) -> dict[str, np.ndarray]:
        """``{name: array}`` in ``nn.Linear`` layout (float32: what checkpoints and the scorer use)."""
        out, start = {}, 0
        for name, shape in weight_shapes(self.features, self.hidden).items():
            size = int(np.prod(shape))
            out[name] = self.theta[start : start + size].reshape(shape).astype(dtype)
            start += size
        return out

    def weights(self) -> MoveWeights:
        """The float32 weights the compiled scorer plays (and a checkpoint stores)."""
        return check_weights(self.tensors(), self.features, self.hidden)

    def architecture(self) -> dict:
        """The checkpoint's architecture dict (that of :class:`~bamax.models.move_scorer.MoveQNetwork`)."""
        from bamax.models.move_scorer import ARCHITECTURE

        return {"name": ARCHITECTURE, "features": self.features, "hidden": list(self.hidden)}


def fit_epoch(
    params: ScorerParams,
    views: np.ndarray,
    options: np.ndarray,
    targets: np.ndarray,
    order: np.ndarray,
    batch_size: int,
    learning_rate: float,
) -> np.ndarray:
    """One pass over ``order`` in minibatches of ``batch_size``; returns each update's loss.

    ``views`` ``(n, 6, F)`` float32 move features, ``options`` ``(n, 6)`` bool allowed moves,
    ``targets`` ``(n, 6)`` float64 centred negative lengths. Loss of a batch: mean over its
    allowed moves of ``(q_a - mean_allowed(q) - target_a)^2``.
    """
    updates = -(-len(order) // batch_size)
    losses = np.zeros(updates)
    powers = np.array(params.adam_powers, dtype=np.float64)
    _fit_epoch(
        params.theta,
        params.adam_m,
        params.adam_v,
        powers,
        np.ascontiguousarray(views, dtype=np.float32),
        np.ascontiguousarray(options, dtype=np.bool_),
        np.ascontiguousarray(targets, dtype=np.float64),
        np.ascontiguousarray(order, dtype=np.int64),
        int(batch_size),
        float(learning_rate),
        params.features,
        params.hidden[0],
        params.hidden[1],
        losses,
    )
    params.adam_t += updates
    params.adam_powers = (float(powers[0]), float(powers[1]))
    return losses


@njit(cache=True)
def _fit_epoch(theta, adam_m, adam_v, powers, views, options, targets, order, batch_size, lr, nf, h1n, h2n, losses):
    n = order.size
    grad = np.zeros(theta.size)
    # scratch of one batch: per (row, move) the hidden activations and the loss gradient wrt q
    z1 = np.zeros((batch_size, 6, h1n))
    z2 = np.zeros((batch_size, 6, h2n))
    q = np.zeros((batch_size, 6))
    update = 0
    for start in range(0, n, batch_size):
        stop = min(start + batch_size, n)
        grad[:] = 0.0
        batch = order[start:stop]
        losses[update] = _batch_gradient(theta, grad, views, options, targets, batch, nf, h1n, h2n, z1, z2, q)
        powers[0] *= BETA1
        powers[1] *= BETA2
        _adam_step(theta, grad, adam_m, adam_v, powers[0], powers[1], lr)
        update += 1


@njit(cache=True)
def _layout(nf, h1n, h2n):
    w1 = 0
    b1 = w1 + h1n * nf
    w2 = b1 + h1n
    b2 = w2 + h2n * h1n
    w3 = b2 + h2n
    b3 = w3 + h2n
    return w1, b1, w2, b2, w3, b3


@njit(cache=True)
def _batch_gradient(theta, grad, views, options, targets, batch, nf, h1n, h2n, z1, z2, q):
    """Forward the rows ``batch``, add its loss gradient to ``grad``; returns the loss.

    Each unit's sum is its bias, then its inputs in index order; the loops run over the units
    innermost (independent sums side by side, which the compiler may vectorise without
    changing any of them).
    """
    w1, b1, w2, b2, w3, b3 = _layout(nf, h1n, h2n)
    w1t = theta[w1:b1].reshape((h1n, nf)).T.copy()  # (nf, h1n)
    w2t = theta[w2:b2].reshape((h2n, h1n)).T.copy()  # (h1n, h2n)
    x = np.zeros(nf)
    h1 = np.zeros(h1n)
    dz2 = np.zeros(h2n)
    dz1 = np.zeros(h1n)
    # forward, allowed moves only (the others do not enter the loss)
    allowed_total = 0.0
    for r in range(batch.size):
        row = batch[r]
        for a in range(6):
            if not options[row, a]:
                continue
            allowed_total += 1.0
            u1, u2 = z1[r, a], z2[r, a]
            u1[:] = theta[b1:w2]
            for i in range(nf):
                xi = np.float64(views[row, a, i])
                for j in range(h1n):
                    u1[j] += w1t[i, j] * xi
            u2[:] = theta[b2:w3]
            for j in range(h1n):
                hj = max(u1[j], 0.0)
                for k in range(h2n):
                    u2[k] += w2t[j, k] * hj
            s = theta[b3]
            for k in range(h2n):
                s += theta[w3 + k] * max(u2[k], 0.0)
            q[r, a] = s
    # loss, and its gradient wrt each q (through the per-decision centring)
    loss = 0.0
    for r in range(batch.size):
        row = batch[r]
        count, total = 0.0, 0.0
        for a in range(6):
            if options[row, a]:
                count += 1.0
                total += q[r, a]
        mean = total / count
        g_sum = 0.0
        for a in range(6):
            if options[row, a]:
                err = q[r, a] - mean - targets[row, a]
                loss += err * err
                g = 2.0 * err / allowed_total
                q[r, a] = g  # q now holds dL/dcentred
                g_sum += g
        for a in range(6):
            if options[row, a]:
                q[r, a] = q[r, a] - g_sum / count  # dL/dq
    # backward, rows in order
    for r in range(batch.size):
        row = batch[r]
        for a in range(6):
            if not options[row, a]:
                continue
            dq = q[r, a]
            u1, u2 = z1[r, a], z2[r, a]
            for j in range(h1n):
                h1[j] = max(u1[j], 0.0)
            grad[b3] += dq
            for k in range(h2n):
                grad[w3 + k] += dq * max(u2[k], 0.0)
                dz2[k] = dq * theta[w3 + k] if u2[k] > 0.0 else 0.0
                grad[b2 + k] += dz2[k]
            for k in range(h2n):
                base = w2 + k * h1n
                dk = dz2[k]
                for j in range(h1n):
                    grad[base + j] += dk * h1[j]
            dz1[:] = 0.0
            for k in range(h2n):
                dk = dz2[k]
                for j in range(h1n):
                    dz1[j] += dk * w2t[j, k]
            for j in range(h1n):
                if u1[j] <= 0.0:
                    dz1[j] = 0.0
                grad[b1 + j] += dz1[j]
            for i in range(nf):
                x[i] = np.float64(views[row, a, i])
            for j in range(h1n):
                base = w1 + j * nf
                dj = dz1[j]
                for i in range(nf):
                    grad[base + i] += dj * x[i]
    return loss / allowed_total


@njit(cache=True)
def _adam_step(theta, grad, m, v, beta1_t, beta2_t, lr):
    """Adam (torch's update rule and defaults) with ``beta1_t = BETA1 ** t``, ``beta2_t = BETA2 ** t``."""
    step = lr / (1.0 - beta1_t)
    root_bc2 = np.sqrt(1.0 - beta2_t)
    for p in range(theta.size):
        g = grad[p]
        m[p] = BETA1 * m[p] + (1.0 - BETA1) * g
        v[p] = BETA2 * v[p] + (1.0 - BETA2) * g * g
        theta[p] -= step * m[p] / (np.sqrt(v[p]) / root_bc2 + EPS)

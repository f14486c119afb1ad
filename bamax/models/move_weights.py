"""``bamax``'s move scorer without torch: its weights as numpy arrays and a compiled forward pass.

:class:`~bamax.models.move_scorer.MoveQNetwork` (torch) is what training fits; inference only
needs its six arrays and three small matrix-vector products, so ``bamax episode --method
bamax`` and ``bamax benchmark`` never import torch. :class:`MoveWeights` holds the arrays
(float32, C order, in the layer order of the network), :func:`weights_from_network` turns a
torch network's parameters into them (the training loop's hook), :func:`check_weights`
validates arrays read from a checkpoint against the architecture in its metadata
(:func:`bamax.models.checkpoint.load_move_weights`), and :func:`move_q` is the forward pass
of one move, compiled, shared by the compiled episodes
(:mod:`bamax.explorers.assigned_episodes`) and the step-by-step policy
(:class:`bamax.explorers.learned.MovePolicy`): both paths score a move with the very same
arithmetic.

Arithmetic: every dot product is summed in float64 in index order, bias first, and rounded
to float32 once per layer (ReLU after), so the result does not depend on a
BLAS library's summation order. torch's float32 forward can differ in the last bit of a
score; the decisions this changes are counted in docs/learner.md (inference section).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from bamax.features.moves import NUM_FEATURES, agent_features, feature_state, feature_tables
from bamax.world.lockstep import step_kernel

ARCHITECTURE = "bamax-move-q"
#: The network's tensor names (``MoveQNetwork.state_dict``) in :class:`MoveWeights` order.
TENSOR_NAMES = ("body.0.weight", "body.0.bias", "body.2.weight", "body.2.bias", "body.4.weight", "body.4.bias")


class MoveWeights(NamedTuple):
    """The move scorer's parameters: ``w1 (h1, F)``, ``b1 (h1,)``, ``w2 (h2, h1)``, ``b2 (h2,)``,
    ``w3 (1, h2)``, ``b3 (1,)``, float32 (torch's ``Linear`` layout: ``out x in``)."""

    w1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: np.ndarray
    w3: np.ndarray
    b3: np.ndarray


def weight_shapes(features: int, hidden: tuple[int, int]) -> dict[str, tuple[int, ...]]:
    """Each tensor's shape for ``features`` inputs and ``hidden`` widths (as ``MoveQNetwork``)."""
    h1, h2 = hidden
    shapes = [(h1, features), (h1,), (h2, h1), (h2,), (1, h2), (1,)]
    return dict(zip(TENSOR_NAMES, shapes))


def check_architecture(arch: object) -> tuple[int, tuple[int, int]]:
    """``(features, hidden widths)`` of a ``bamax-move-q`` architecture dict (``ValueError`` if it is
    not one). A network reads the first ``features`` columns of the feature table, so any count
    from 1 to :data:`~bamax.features.moves.NUM_FEATURES` is playable."""
    if not isinstance(arch, dict) or arch.get("name") != ARCHITECTURE:
        raise ValueError(f"architecture {arch.get('name') if isinstance(arch, dict) else arch!r}")
    hidden, found = arch.get("hidden"), arch.get("features")
    if not (isinstance(found, int) and not isinstance(found, bool) and 1 <= found <= NUM_FEATURES):
        raise ValueError(f"features {found!r} (this version computes 1 to {NUM_FEATURES})")
    if not (
        isinstance(hidden, list) and len(hidden) == 2 and all(isinstance(h, int) and 1 <= h <= 4096 for h in hidden)
    ):
        raise ValueError(f"hidden {hidden!r}")
    return found, (hidden[0], hidden[1])


def check_weights(arrays: dict[str, np.ndarray], features: int, hidden: tuple[int, int]) -> MoveWeights:
    """:class:`MoveWeights` from named arrays; ``ValueError`` saying what is wrong: a missing or
    unexpected name, a shape, a dtype other than float32, a non-finite value."""
    expected = weight_shapes(features, hidden)
    missing, extra = sorted(set(expected) - set(arrays)), sorted(set(arrays) - set(expected))
    if missing or extra:
        raise ValueError(f"wrong tensors (missing {missing[:3]}, unexpected {extra[:3]})")
    for name, shape in expected.items():
        array = arrays[name]
        if array.shape != shape or array.dtype != np.float32:
            raise ValueError(f"{name} is {tuple(array.shape)} {array.dtype}, expected {shape} float32")
        if not np.isfinite(array).all():
            raise ValueError(f"non-finite weights in {name}")
    return MoveWeights(*(np.ascontiguousarray(arrays[name]) for name in TENSOR_NAMES))


def weights_from_network(network) -> MoveWeights:
    """The arrays of a torch ``MoveQNetwork`` (its current parameters, copied): what training
    hands the compiled episodes. Imports nothing from torch itself."""
    state = network.state_dict()
    arrays = {name: state[name].detach().cpu().numpy().astype(np.float32, copy=True) for name in TENSOR_NAMES}
    return check_weights(arrays, network.features, tuple(network.hidden))


def as_weights(network) -> MoveWeights:
    """``network`` as :class:`MoveWeights`: already arrays, or a torch network's parameters."""
    return network if isinstance(network, MoveWeights) else weights_from_network(network)


def kernel_weights(weights: MoveWeights) -> tuple[np.ndarray, ...]:
    """The arrays :func:`move_q` takes: float64 copies (exact: every float32 is a float64),
    the two hidden layers' matrices transposed (``in x out``, so that the inner loop runs
    over contiguous outputs)."""
    w1, b1, w2, b2, w3, b3 = (np.asarray(w, dtype=np.float64) for w in weights)
    return (np.ascontiguousarray(w1.T), b1, np.ascontiguousarray(w2.T), b2, np.ascontiguousarray(w3), b3)


@step_kernel
def move_q(x, w1t, b1, w2t, b2, w3, b3, acc, h1, h2):
    """Q of one move from its features ``x`` ``(F,)`` float32, weights of :func:`kernel_weights`
    (``acc``, ``h1``, ``h2``: float64 scratch of the hidden widths); returns a float32. Each
    output sums ``bias + w[j, 0] x[0] + w[j, 1] x[1] + ...`` in float64 in that order and is
    rounded to float32 once (the loop over outputs innermost only lets it vectorise)."""
    n1, n2 = w1t.shape[1], w2t.shape[1]
    for j in range(n1):
        acc[j] = b1[j]
    for f in range(w1t.shape[0]):
        xf = np.float64(x[f])
        for j in range(n1):
            acc[j] += w1t[f, j] * xf
    for j in range(n1):
        h1[j] = np.float64(np.float32(acc[j])) if acc[j] > 0.0 else 0.0
    for j in range(n2):
        acc[j] = b2[j]
    for f in range(n1):
        hf = h1[f]
        for j in range(n2):
            acc[j] += w2t[f, j] * hf
    for j in range(n2):
        h2[j] = np.float64(np.float32(acc[j])) if acc[j] > 0.0 else 0.0
    s = b3[0]
    for f in range(n2):
        s += w3[0, f] * h2[f]
    return np.float32(s)


def scores_numpy(features: np.ndarray, weights: MoveWeights) -> np.ndarray:
    """``(..., 6)`` Q of move features ``(..., 6, F')`` with numpy, from their first ``F`` columns
    (the weights' inputs; a check of :func:`move_q`,
    within float32 rounding; the explorers use the compiled one)."""
    x = features[..., : weights.w1.shape[1]].astype(np.float64)
    h = np.maximum(x @ weights.w1.T.astype(np.float64) + weights.b1, 0).astype(np.float32).astype(np.float64)
    h = np.maximum(h @ weights.w2.T.astype(np.float64) + weights.b2, 0).astype(np.float32).astype(np.float64)
    return (h @ weights.w3.T.astype(np.float64) + weights.b3)[..., 0].astype(np.float32)


@njit(cache=True)
def score_agents(
    nbr, cube, patch, ring, signal, explored, exists, open_sides, occupied, pos, which, w1t, b1, w2t, b2, w3, b3
):
    """``(B, k, 6)`` float32: Q of the six moves of each agent of ``which`` (0 elsewhere), from
    :func:`bamax.features.moves.agent_features` and :func:`move_q` - what the compiled episodes
    compute for the same agent in the same state."""
    b_count, k = which.shape
    q = np.zeros((b_count, k, 6), dtype=np.float32)
    features = np.empty((1, 6, NUM_FEATURES), dtype=np.float32)
    h1, h2 = np.empty(w1t.shape[1], dtype=np.float64), np.empty(w2t.shape[1], dtype=np.float64)
    acc = np.empty(max(w1t.shape[1], w2t.shape[1]), dtype=np.float64)
    for b in range(b_count):
        for i in range(k):
            if not which[b, i]:
                continue
            agent_features(
                nbr, cube, patch, ring, signal, explored[b], exists[b], open_sides[b], occupied[b], pos[b], i,
                features, 0,
            )  # fmt: skip
            for d in range(6):
                q[b, i, d] = move_q(features[0, d], w1t, b1, w2t, b2, w3, b3, acc, h1, h2)
    return q


def move_scores(world, which: np.ndarray, weights: MoveWeights) -> np.ndarray:
    """``(B, k, 6)`` float32 Q of every move of the agents ``which`` (0 elsewhere), compiled."""
    which = np.ascontiguousarray(which, dtype=bool).reshape(world.num_mazes, world.num_agents)
    return score_agents(*feature_tables(world), *feature_state(world), which, *kernel_weights(weights))

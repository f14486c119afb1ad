"""The maze seeds of every experiment, in disjoint documented ranges.

=====================  ==============================  ===================================
set                    seeds                           used by
=====================  ==============================  ===================================
training               ``[0, 10_000_000)``             ``bamax train`` (drawn from its seed)
evaluation (default)   ``10_000_000 + i``              ``bamax benchmark`` without ``--seed``
validation             ``20_000_000 + i``              held-out checkpoint selection in training
custom evaluation      ``30_000_000 + S*100_000 + i``  ``bamax benchmark --seed S``
=====================  ==============================  ===================================

The ranges never overlap, so no benchmark maze is ever a training maze. The same set
is used for every grid size: a seed names a maze only together with its shape.
"""

from __future__ import annotations

import numpy as np

from bamax.core.errors import BamaxError

TRAINING_END = 10_000_000
EVALUATION_BASE = 10_000_000
VALIDATION_BASE = 20_000_000
CUSTOM_BASE = 30_000_000
MAX_SET_SIZE = 100_000


def _check_count(n: int) -> None:
    if not 1 <= n <= MAX_SET_SIZE:
        raise BamaxError(f"number of mazes must be between 1 and {MAX_SET_SIZE}, got {n}")


def evaluation_seeds(n: int, seed: int | None = None) -> list[int]:
    """The benchmark's ``n`` maze seeds: the documented set, or the one derived from ``seed``."""
    _check_count(n)
    base = EVALUATION_BASE if seed is None else CUSTOM_BASE + int(seed) * MAX_SET_SIZE
    return [base + i for i in range(n)]


def validation_seeds(n: int) -> list[int]:
    """Held-out mazes for choosing checkpoints while training (disjoint from both others)."""
    _check_count(n)
    return [VALIDATION_BASE + i for i in range(n)]


def training_seeds(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` training maze seeds drawn from ``rng`` in ``[0, 10_000_000)``."""
    return rng.integers(0, TRAINING_END, size=n)

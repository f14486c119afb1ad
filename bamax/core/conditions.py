"""SPEC section 10's conditions as values: checked here, light to import (no numpy).

``stall P`` is the probability that a chosen move is not executed (the world's draws:
:mod:`bamax.world.lockstep`); ``comm_range`` is spelled :data:`UNLIMITED_RANGE` in records
and episode files while it is the default, unlimited range (JSON has no infinity, and
``inf`` is how the command line writes it).
"""

from __future__ import annotations

import numbers

from bamax.core.errors import BamaxError

#: ``comm_range`` of the paper's world: every agent reads the one shared map.
UNLIMITED_RANGE = "inf"


def check_stall(probability: object) -> float:
    """``stall P`` as a float, or a :class:`BamaxError`: a real number with ``0 <= P < 1``
    (numpy numbers too; ``True`` is no probability)."""
    if isinstance(probability, bool) or not isinstance(probability, numbers.Real):
        raise BamaxError(
            f"stall must be a number 0 <= P < 1, got {type(probability).__name__} {repr(probability)[:40]}"
        )
    value = float(probability)
    if not 0.0 <= value < 1.0:  # also refuses nan
        raise BamaxError(f"stall must be a probability 0 <= P < 1, got {repr(probability)[:40]}")
    return value

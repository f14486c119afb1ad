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


def check_comm_range(value: object) -> int | str:
    """``comm_range R`` as :data:`UNLIMITED_RANGE` or an ``int >= 0``, or a :class:`BamaxError`.

    Accepted spellings: ``"inf"`` / ``float("inf")`` (the paper's shared map), an integer
    (numpy integers too) or a string of decimal digits (the command line's ``--comm-range``).
    ``True`` is no range; ``2.0`` is refused (a hex distance is a whole number of cells).
    """
    if isinstance(value, str):
        text = value.strip()
        if text == UNLIMITED_RANGE:
            return UNLIMITED_RANGE
        if not (text.isascii() and text.isdigit()) or len(text) > 9:
            raise BamaxError(f"comm_range must be an integer >= 0 or inf, got {value[:40]!r}")
        return int(text)
    if isinstance(value, float) and value == float("inf"):
        return UNLIMITED_RANGE
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise BamaxError(f"comm_range must be an integer >= 0 or inf, got {type(value).__name__} {repr(value)[:40]}")
    if int(value) < 0:
        raise BamaxError(f"comm_range must be an integer >= 0 or inf, got {int(value)}")
    return int(value)

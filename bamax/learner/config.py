"""What both training recipes share: ``--set FIELD=VALUE`` overrides of a config dataclass."""

from __future__ import annotations

import dataclasses
import math
from typing import TypeVar

from bamax.core.errors import BamaxError

Config = TypeVar("Config")


def parse_overrides(config: Config, items: list[str]) -> Config:
    """Apply ``FIELD=VALUE`` strings (``--set``) to the dataclass ``config``, each with its field's type."""
    types = {f.name: type(getattr(config, f.name)) for f in dataclasses.fields(config)}  # type: ignore[arg-type]
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or name not in types:
            raise BamaxError(f"--set expects FIELD=VALUE with FIELD one of: {', '.join(types)}; got {item!r}")
        try:
            value = types[name](text)
        except ValueError:
            raise BamaxError(f"--set {name}: cannot read {text!r} as {types[name].__name__}") from None
        setattr(config, name, value)
    return config


def check_number(name: str, value: object, low: float, high: float, integer: bool = False, above: bool = False) -> None:
    """A config field's type and range: finite, ``low <= value <= high`` (``low < value`` with
    ``above``), an integer if ``integer``; else a :class:`BamaxError` naming the field.

    Checked before a run writes anything, so ``learning_rate=inf`` or ``seed=-1`` stop the
    command at once instead of training a model full of NaN or failing after files exist.
    """
    is_int = isinstance(value, int) and not isinstance(value, bool)
    if integer and not is_int:
        raise BamaxError(f"{name} must be an integer, got {value!r}")
    if not is_int and (isinstance(value, bool) or not isinstance(value, float) or not math.isfinite(value)):
        raise BamaxError(f"{name} must be a finite number, got {value!r}")
    assert isinstance(value, (int, float))  # checked just above
    if value < low or value > high or (above and value == low):
        bounds = f"{'(' if above else '['}{_bound(low)}, {_bound(high)}]"
        raise BamaxError(f"{name} must be in {bounds}, got {value!r}")


def check_numbers(config: object, ranges: dict[str, tuple]) -> None:
    """:func:`check_number` for every ``field: (low, high, integer[, above])`` of ``ranges``."""
    for name, bounds in ranges.items():
        check_number(name, getattr(config, name), *bounds)


def _bound(value: float) -> str:
    """A range bound as people write it: ``1000000``, ``0.5``, ``2**63 - 1``."""
    if value == 2**63 - 1:
        return "2**63 - 1"
    return str(int(value)) if float(value).is_integer() else f"{value:g}"

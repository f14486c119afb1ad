"""What both training recipes share: ``--set FIELD=VALUE`` overrides of a config dataclass."""

from __future__ import annotations

import dataclasses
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

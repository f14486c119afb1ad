"""Explorers: classical baselines and the learned BAMAX policy, behind one interface.

``make_explorer(name)`` builds any method of SPEC section 5 (plus this project's extra
baselines). The registry maps names to ``module:Class`` so that heavy modules (torch,
for ``bamax``) load only when used.
"""

from __future__ import annotations

from importlib import import_module

from bamax.core.errors import BamaxError
from bamax.explorers.base import Explorer

_REGISTRY = {
    "dfs": "bamax.explorers.classical:DFSExplorer",
    "bfs": "bamax.explorers.classical:BFSExplorer",
    "collab-dfs": "bamax.explorers.classical:CollabDFSExplorer",
    "collab-bfs": "bamax.explorers.classical:CollabBFSExplorer",
    "nearest-frontier": "bamax.explorers.frontier:NearestFrontierExplorer",
    "minpos": "bamax.explorers.frontier:MinPosExplorer",
    "hungarian": "bamax.explorers.frontier:HungarianExplorer",
    "pocket": "bamax.explorers.pocket:PocketExplorer",
    "bamax-paper": "bamax.explorers.learned:BamaxPaperExplorer",
    "bamax": "bamax.explorers.learned:BamaxExplorer",
    "pocket-assigned": "bamax.explorers.learned:PocketAssignedExplorer",
    "random-assigned": "bamax.explorers.learned:RandomAssignedExplorer",
    "bamax-no-backtrack": "bamax.explorers.learned:BamaxNoBacktrackExplorer",
    "random": "bamax.explorers.random:RandomExplorer",
}


def _load(name: str):
    module, cls = _REGISTRY[name].split(":")
    return getattr(import_module(module), cls)


def available_methods() -> list[str]:
    """Names whose implementation is present in this install, in registry order."""
    names = []
    for name in _REGISTRY:
        try:
            _load(name)
        except (ImportError, AttributeError):
            continue
        names.append(name)
    return names


def make_explorer(name: str, **options) -> Explorer:
    """A fresh explorer for ``name``; an unknown name is a :class:`BamaxError`."""
    return _class(name)(**options)


def check_explorer(name: str, **options) -> None:
    """Refuse what :func:`make_explorer` would refuse, building nothing where the method can
    check its options more cheaply (``check_options``: ``bamax-paper`` checks its checkpoint
    without torch)."""
    cls = _class(name)
    check = getattr(cls, "check_options", None)
    if check is None:
        cls(**options)
    else:
        check(**options)


def _class(name: str):
    if name not in _REGISTRY:
        raise BamaxError(f"unknown method {name!r}; choose from: {', '.join(available_methods())}")
    try:
        return _load(name)
    except (ImportError, AttributeError) as exc:
        raise BamaxError(f"method {name!r} is not available in this install ({exc})") from None


def compiled_code(name: str) -> str:
    """What compiling ``name``'s episodes compiles (``Explorer.compiled_code``; the method's own
    name when it shares nothing), without building the explorer."""
    try:
        code = getattr(_load(name), "compiled_code", None)
    except (KeyError, ImportError, AttributeError):
        code = None
    return code or name


def check_comm_range_method(method: str | Explorer, comm_range: object) -> None:
    """Refuse a finite ``comm_range`` for a method that does not yet decide from each agent's
    own map (``Explorer.own_maps``): it would silently read the shared map."""
    from bamax.core.conditions import UNLIMITED_RANGE, check_comm_range

    if check_comm_range(comm_range) == UNLIMITED_RANGE:
        return
    if isinstance(method, str):
        if method not in _REGISTRY:
            raise BamaxError(f"unknown method {method!r}; choose from: {', '.join(available_methods())}")
        ready, name = getattr(_load(method), "own_maps", False), method
    else:
        ready, name = method.own_maps, method.name
    if not ready:
        allowed = ", ".join(m for m in available_methods() if getattr(_load(m), "own_maps", False))
        raise BamaxError(
            f"method {name!r} does not support a finite --comm-range yet (it decides from the shared map); "
            f"methods that do: {allowed}"
        )


__all__ = [
    "Explorer",
    "make_explorer",
    "check_explorer",
    "available_methods",
    "check_comm_range_method",
    "compiled_code",
]

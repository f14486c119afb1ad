"""The names of the maze families and shapes, importable without numpy or numba.

The command line's help text lists them (``bamax --help`` and a mistyped flag then answer
without loading the generators: docs/architecture.md, "Start-up"); the generators
(:data:`bamax.maze.families.FAMILIES`) and the masks (:data:`bamax.maze.shapes.SHAPES`) are
held to these names by ``tests/test_startup.py``.
"""

from __future__ import annotations

#: Every maze family, the paper's first (SPEC section 9).
FAMILY_NAMES = ("paper", "perfect", "braid", "rooms", "open")
#: Every built-in shape, the paper's (every cell of the grid) first.
SHAPE_NAMES = ("rect", "hexagon", "ring", "lshape", "blob")

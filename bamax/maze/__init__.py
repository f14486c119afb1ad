"""Hexagonal mazes: geometry, shapes, families, the generator and the ``bamax-maze/2`` file.

- :mod:`~bamax.maze.hexgrid`: directions, neighbours, cube coordinates (SPEC section 1);
- :mod:`~bamax.maze.shapes`: which cells of the grid exist (masks, mask files; SPEC section 9);
- :mod:`~bamax.maze.types`: :class:`Maze`, the rules every maze obeys, the file format, start cells;
- :mod:`~bamax.maze.generator`: the paper's generator (spanning tree plus openings), the base class;
- :mod:`~bamax.maze.families`: the other families and :func:`generate_maze`, the one entry point;
- :mod:`~bamax.maze.pcg`: numpy's seeded ``default_rng([seed, stream])`` compiled, draw for draw
  (the generators carve in numba kernels; importing this package compiles nothing);
- :mod:`~bamax.maze.flags`: the command-line flags that name a grid, family, shape or mask.

A new family is one generator class in ``families.py`` (a new shape: one mask function
in ``shapes.py``); nothing above this package changes.

The names below are loaded on first use: importing one module of the package (the CLI
imports ``flags``) does not import numpy and numba with the generators (docs/architecture.md,
"Start-up").
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from bamax.maze.families import FAMILIES, check_family, generate_maze, make_generator
    from bamax.maze.generator import MazeGenerator
    from bamax.maze.shapes import SHAPES, load_mask_file, shape_mask
    from bamax.maze.types import MAZE_FORMAT, Maze, check_agents, start_cells

#: Each re-exported name -> the module that defines it.
_HOMES = {
    "FAMILIES": "families",
    "check_family": "families",
    "generate_maze": "families",
    "make_generator": "families",
    "MazeGenerator": "generator",
    "SHAPES": "shapes",
    "load_mask_file": "shapes",
    "shape_mask": "shapes",
    "MAZE_FORMAT": "types",
    "Maze": "types",
    "check_agents": "types",
    "start_cells": "types",
}


def __getattr__(name: str) -> object:
    """``bamax.maze.Maze`` and the other names: import their module the first time one is asked for."""
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'bamax.maze' has no attribute {name!r}")
    value = getattr(import_module(f"bamax.maze.{home}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_HOMES))


__all__ = [
    "FAMILIES",
    "MAZE_FORMAT",
    "SHAPES",
    "Maze",
    "MazeGenerator",
    "check_agents",
    "check_family",
    "generate_maze",
    "load_mask_file",
    "make_generator",
    "shape_mask",
    "start_cells",
]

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
"""

from bamax.maze.families import FAMILIES, check_family, generate_maze, make_generator
from bamax.maze.generator import MazeGenerator
from bamax.maze.shapes import SHAPES, load_mask_file, shape_mask
from bamax.maze.types import MAZE_FORMAT, Maze, check_agents, start_cells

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

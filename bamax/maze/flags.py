"""What the grid flags name: ``--size`` / ``--rows --cols`` and ``--family`` / ``--shape`` / ``--mask``.

Shared by every command that takes a grid (``bamax.cli`` builds the parsers,
``bamax.experiments.episode`` and the experiments read the values); bad combinations are a
:class:`~bamax.core.errors.BamaxError` with a clear message.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Literal, overload

from bamax.core.errors import BamaxError

if TYPE_CHECKING:
    import numpy as np


@overload
def shape_from_args(args: argparse.Namespace, required: Literal[True] = True) -> tuple[int, int]: ...


@overload
def shape_from_args(args: argparse.Namespace, required: bool) -> tuple[int, int] | None: ...


def shape_from_args(args: argparse.Namespace, required: bool = True) -> tuple[int, int] | None:
    """The ``(rows, cols)`` the shape flags name; a clear error when they conflict."""
    if args.size is not None:
        if args.rows is not None or args.cols is not None:
            raise BamaxError("give either --size or --rows/--cols, not both")
        return args.size, args.size
    if (args.rows is None) != (args.cols is None):
        raise BamaxError("--rows and --cols go together")
    if args.rows is None:
        if required:
            raise BamaxError("give the grid as --size D or --rows R --cols C")
        return None
    return args.rows, args.cols


def maze_kind_from_args(args: argparse.Namespace) -> tuple[str, str, np.ndarray | None]:
    """``(family, shape, mask)`` the flags name; ``mask`` is None unless ``--mask`` is given.

    With ``--mask`` the grid is the mask's; ``--size``/``--rows``/``--cols``, if given,
    must agree with it, and ``--shape`` cannot be given too.
    """
    from bamax.maze.families import check_family
    from bamax.maze.shapes import CUSTOM, check_shape_name, load_mask_file

    family = check_family(args.family or "paper")
    if args.mask is None:
        return family, check_shape_name(args.shape or "rect"), None
    if args.shape not in (None, CUSTOM):
        raise BamaxError("give either --shape or --mask, not both")
    mask = load_mask_file(args.mask)
    grid = shape_from_args(args, required=False) if hasattr(args, "size") else None
    if grid is not None and grid != mask.shape:
        raise BamaxError(
            f"--mask {args.mask} is {mask.shape[0]}x{mask.shape[1]}, but the grid flags say {grid[0]}x{grid[1]}"
        )
    return family, CUSTOM, mask

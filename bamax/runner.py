"""Run explorers on worlds: the loop every command shares."""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from .explorers import Explorer, make_explorer
from .rng import method_keys
from .world import World


def run_world(
    world: World,
    explorer: Explorer,
    keys: np.ndarray,
    on_step: Callable[[World], None] | None = None,
) -> World:
    """Step ``world`` with ``explorer`` until every maze is complete or capped."""
    explorer.reset(world, keys)
    while not world.done.all():
        info = world.step(explorer.act(world))
        explorer.update(world, info)
        if on_step is not None:
            on_step(world)
    return world


def run_method(
    method: str | Explorer,
    rows: int,
    cols: int,
    maze_seeds: Sequence[int],
    num_agents: int,
    run_seed: int = 0,
    record: bool = False,
    max_steps: int | None = None,
    mazes=None,
    fail_at: np.ndarray | None = None,
    family: str = "paper",
    shape: str = "rect",
    mask: np.ndarray | None = None,
    **explorer_options,
) -> World:
    """One batch: ``method`` on the mazes (and starts) of ``maze_seeds``, all in lockstep.

    ``fail_at`` ``(B, k)``: the step at which each agent fails (see :class:`World`).
    ``family``, ``shape`` (or a custom ``mask``) choose the generated mazes (SPEC section 9).
    """
    explorer = make_explorer(method, **explorer_options) if isinstance(method, str) else method
    options = dict(record=record, max_steps=max_steps, fail_at=fail_at)
    if mazes is None:
        world = World.from_seeds(rows, cols, maze_seeds, num_agents, family, shape, mask, **options)
    else:
        world = World.from_mazes(mazes, num_agents, **options)
    keys = method_keys(run_seed, np.asarray(maze_seeds), explorer.name)
    return run_world(world, explorer, keys)

"""Run explorers on worlds: the loop every command shares."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import lru_cache
from typing import TYPE_CHECKING, cast

import numpy as np

from bamax.core.rng import method_keys, stall_keys
from bamax.explorers import check_comm_range_method, make_explorer
from bamax.explorers.base import Explorer
from bamax.maze.families import generate_maze
from bamax.maze.types import Maze
from bamax.world.lockstep import NEVER, World

if TYPE_CHECKING:
    from typing import Protocol

    class _CompiledEpisodes(Protocol):
        """An explorer with ``compiled_episodes``: it has ``run_until``."""

        def run_until(self, world: World, stop: int) -> None: ...


def run_world(
    world: World,
    explorer: Explorer,
    keys: np.ndarray,
    on_step: Callable[[World], None] | None = None,
) -> World:
    """Step ``world`` with ``explorer`` until every maze is complete or capped.

    Explorers with a compiled episode (``compiled_episodes``: the classical baselines,
    nearest-frontier, pocket, minpos, hungarian) play many steps per ``run_until`` call; only the steps at
    which an agent fails go through ``World.step`` here (failures recompute what
    survivors can reach). Results are the same either way. With a finite communication
    range (``world.shared_map`` false) every step goes through ``World.step``, which merges
    the agents' maps at its end; the compiled episodes know the shared map only.
    """
    check_comm_range_method(explorer, world.comm_range)
    explorer.reset(world, keys)
    compiled = on_step is None and getattr(explorer, "compiled_episodes", False) and world.shared_map
    while not world.done.all():
        stop = _next_failure(world) - 1
        if compiled and stop > world.t:
            cast("_CompiledEpisodes", explorer).run_until(world, min(stop, world.max_steps))
            continue
        info = world.step(explorer.act(world))
        explorer.update(world, info)
        if on_step is not None:
            on_step(world)
    return world


def _next_failure(world: World) -> int:
    """The first step at which a surviving agent of a running maze is due to fail."""
    pending = world.fail_at[~world.failed & ~world.done[:, None]]
    return int(pending.min()) if pending.size else NEVER


@lru_cache(maxsize=1024)
def _maze(rows: int, cols: int, seed: int, family: str = "paper", shape: str = "rect") -> Maze:
    """The maze of a seed, generated once per process: a sweep runs every method on the
    same mazes, and generating a G60 maze costs more than a compiled episode on it."""
    return generate_maze(rows, cols, seed, family=family, shape=shape)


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
    stall: float = 0.0,
    comm_range: int | str = "inf",
    **explorer_options,
) -> World:
    """One batch: ``method`` on the mazes (and starts) of ``maze_seeds``, all in lockstep.

    ``fail_at`` ``(B, k)``: the step at which each agent fails (see :class:`World`).
    ``family``, ``shape`` (or a custom ``mask``) choose the generated mazes (SPEC section 9).
    ``stall``: the probability that a chosen move is not executed (SPEC section 10); its draws
    come from ``(run_seed, maze seed)``, the same for every method. ``comm_range``: the
    agents' communication range (SPEC section 10; ``"inf"``: the shared map).
    """
    explorer = make_explorer(method, **explorer_options) if isinstance(method, str) else method
    seeds = np.asarray(maze_seeds)
    options = dict(
        record=record,
        max_steps=max_steps,
        fail_at=fail_at,
        stall=stall,
        stall_keys=stall_keys(run_seed, seeds),
        comm_range=comm_range,
    )
    if mazes is None:
        if mask is None:
            mazes = [_maze(rows, cols, int(s), family, shape) for s in maze_seeds]
        else:  # a custom shape: not cached (an array is no cache key)
            mazes = [generate_maze(rows, cols, int(s), family=family, shape=shape, mask=mask) for s in maze_seeds]
    world = World.from_mazes(mazes, num_agents, **options)
    keys = method_keys(run_seed, seeds, explorer.name)
    return run_world(world, explorer, keys)


def play_assigned(
    world: World,
    keys: np.ndarray,
    scorer,
    override: np.ndarray | None = None,
    record: bool = False,
):
    """Play ``world`` to its end with ``bamax``'s explorer and ``scorer``: the training loop's entry.

    ``scorer``: network weights (:class:`~bamax.models.move_weights.MoveWeights` or a torch
    ``MoveQNetwork``), ``"pocket"`` or ``"random"``; ``override`` ``(B, 3)`` rows
    ``(step, agent, move)`` (step -1: none); ``record``: also return every decision with two
    or more free open unexplored sides (:class:`~bamax.explorers.assigned_episodes.Records`).
    Whole episodes run compiled (agent failures step by step). Returns ``(world, records or None)``.
    """
    from bamax.explorers.learned import assigned_explorer

    explorer = assigned_explorer(scorer, override=override, record=record)
    run_world(world, explorer, keys)
    return world, (explorer.recorder.records() if explorer.recorder is not None else None)

"""``bamax episode``: one method on one maze, its episode file and pictures.

The maze comes from the grid flags (or ``--maze FILE``), the episode from
:func:`bamax.runner.run_method` (``--fail AGENT@STEP`` schedules agent failures), the file
from :mod:`bamax.world.episode_file` (checked by its replay before it is written) and the
pictures from :mod:`bamax.viz.render`.
"""

from __future__ import annotations

import argparse
import re

import numpy as np

from bamax.core.errors import BamaxError
from bamax.maze.types import Maze, check_agents
from bamax.world.episode_file import episode_record, positions_to_cells, save_episode

_FAIL_PATTERN = re.compile(r"^(\d+)@(\d+)$")


def parse_failures(texts: list[str], num_agents: int) -> dict[int, list[int]]:
    """``["AGENT@STEP", ...]`` -> ``{step: [agents]}``; anything else is a :class:`BamaxError`."""
    failures: dict[int, list[int]] = {}
    for text in texts:
        match = _FAIL_PATTERN.match(text.strip())
        if not match:
            raise BamaxError(f"--fail takes AGENT@STEP (two non-negative integers), got {text!r}")
        agent, step = int(match[1]), int(match[2])
        if agent >= num_agents:
            raise BamaxError(f"--fail {text}: agent must be 0..{num_agents - 1}")
        if step < 1:
            raise BamaxError(f"--fail {text}: step must be at least 1")
        failures.setdefault(step, []).append(agent)
    return failures


def _maze_from_args(args: argparse.Namespace) -> Maze:
    from bamax.maze.flags import maze_kind_from_args, shape_from_args

    if args.maze is not None:
        flags = (args.size, args.rows, args.cols, args.seed, args.family, args.shape, args.mask)
        if any(flag is not None for flag in flags):
            raise BamaxError(
                "give either --maze FILE or a grid (--size / --rows --cols / --mask, "
                "[--seed] [--family] [--shape]), not both"
            )
        return Maze.load(args.maze)
    family, shape, mask = maze_kind_from_args(args)
    rows, cols = mask.shape if mask is not None else shape_from_args(args)
    from bamax.maze.families import make_generator

    return make_generator(family, rows, cols, shape, mask)(0 if args.seed is None else args.seed)


def run_episode(
    maze: Maze,
    method: str,
    num_agents: int,
    run_seed: int = 0,
    max_steps: int | None = None,
    failures: dict[int, list[int]] | None = None,
    stall: float = 0.0,
    comm_range: int | str = "inf",
    **explorer_options,
):
    """Run ``method`` on one maze exactly as the benchmark does; the recording world.

    Starts and tie-break keys come from the maze's seed (0 for a seedless maze file),
    so a benchmark episode ``(rows, cols, maze_seed, k, method, run_seed, stall, comm_range)`` is rebuilt
    exactly: tie and stall streams are per maze, so running it alone changes nothing.
    """
    from bamax.runner import run_method

    check_agents(num_agents, maze.cell_count)
    return run_method(
        method,
        maze.rows,
        maze.cols,
        [maze.start_seed],
        num_agents,
        run_seed=run_seed,
        record=True,
        max_steps=max_steps,
        mazes=[maze],
        fail_at=failure_schedule(failures or {}, num_agents),
        stall=stall,
        comm_range=comm_range,
        **explorer_options,
    )


def failure_schedule(failures: dict[int, list[int]], num_agents: int) -> np.ndarray:
    """``{step: [agents]}`` -> ``(1, k)`` fail-at steps for :class:`~bamax.world.World`."""
    from bamax.world.lockstep import NEVER

    fail_at = np.full((1, num_agents), NEVER, dtype=np.int64)
    for step, agents in failures.items():
        for agent in agents:
            fail_at[0, agent] = min(fail_at[0, agent], step)
    return fail_at


def main(args: argparse.Namespace) -> int:
    """``bamax episode``: run one episode, write its record and pictures, print a summary."""
    from bamax.core.files import check_outputs

    # Every output checked before the (possibly long) run, none an input or another output.
    check_outputs({"--out": args.out, "--gif": args.gif, "--png": args.png}, [args.maze, args.mask, args.checkpoint])
    if args.gif or args.png:
        from bamax.viz.render import options_from_args

        options_from_args(args)  # a bad --trail is refused before the episode runs
    maze = _maze_from_args(args)
    check_agents(args.agents, maze.cell_count)
    failures = parse_failures(args.fail, args.agents)
    options = {} if args.checkpoint is None else {"checkpoint": args.checkpoint}
    from bamax.explorers.learned import LEARNED

    if args.checkpoint is not None and args.method not in LEARNED:
        raise BamaxError(f"--checkpoint is for learned methods ({', '.join(LEARNED)}), not {args.method}")
    stall = getattr(args, "stall", 0.0)
    comm_range = getattr(args, "comm_range", "inf")
    world = run_episode(
        maze, args.method, args.agents, args.run_seed, args.max_steps, failures, stall, comm_range, **options
    )
    record = episode_record(world, 0, args.method, run_seed=args.run_seed)
    if failures:
        record["metrics"]["failures"] = sorted([a, s] for s, agents in failures.items() for a in agents)
    written = _write_outputs(record, maze, args)
    m = record["metrics"]
    state = f"completed in {m['steps']} steps" if m["completed"] else f"incomplete after {m['steps']} steps"
    if m.get("end_reason") == "unreachable":
        state += f" ({m['unreachable_cells']} cells cut off by failed agents; every reachable cell explored)"
    print(
        f"{args.method} on {maze.rows}x{maze.cols} {maze.family} {maze.shape} maze (seed {maze.start_seed}), "
        f"{args.agents} agents: {state}; coverage {m['coverage'][-1]}/{maze.cell_count}, collisions {m['collisions']}, "
        f"backtracks {m['backtracks']}, backtrack moves {m['backtrack_moves']}"
        + (f", stalls {m['stalls']} (stall {stall})" if stall else "")
        + (f", comm range {comm_range}, {_known_by_all(m)}" if "known_by_all_steps" in m else "")
        + (f"; wrote {', '.join(written)}" if written else "")
    )
    return 0


def _known_by_all(metrics: dict) -> str:
    step = metrics["known_by_all_steps"]
    return "no step with every map complete" if step is None else f"every map complete after step {step}"


def _write_outputs(record: dict, maze: Maze, args: argparse.Namespace) -> list[str]:
    written = []
    if args.out:
        save_episode(record, args.out)
        written.append(args.out)
    if args.gif or args.png:
        from bamax.viz.render import options_from_args, save_episode_gif, save_episode_png

        cells = positions_to_cells(record["positions"], maze.cols)
        options = options_from_args(args)
        if args.gif:
            save_episode_gif(maze, cells, args.gif, options=options)
            written.append(args.gif)
        if args.png:
            save_episode_png(maze, cells, args.png, options=options)
            written.append(args.png)
    return written

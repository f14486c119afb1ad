"""Agent-moves per second of every explorer, beside a plain-Python one-maze collab-DFS.

For each grid size (default G10 and G60) the same mazes and start cells (default: the
first 100 of the documented evaluation set, 4 agents) are generated once, untimed. Then,
in this one process:

- each method of ``bamax`` (the classical baselines, the frontier methods, ``pocket``,
  ``pocket-assigned``, the learned ``bamax`` and ``bamax-paper``, where this install has
  them) runs all mazes in one lockstep batch through
  :func:`bamax.runner.run_world` - building the world and every step timed, after a
  warm-up run on two small mazes (numba compilation / cache loading is not timed);
- :func:`reference_collab_dfs`, a plain-Python collaborative DFS written for this
  comparison (lists and sets, one maze at a time, the rules of SPEC section 3: agents
  act in index order, a move succeeds when the side is open and the cell free), runs
  the same mazes one after another - building its adjacency lists and every step timed.

An agent-move is one agent's turn in one step of a running maze: ``steps x agents``
summed over the mazes (an episode's ``steps`` from its metrics). Rates are wall-clock
(the machine may be shared: the load average is printed before and after; compare
rows of one run, whose ratios share the load).

    python benchmarks/explorer_speed.py [--sizes 10 60] [--mazes 100] [--agents 4]
                                        [--methods dfs,bfs,...] [--repeats 2]
"""

from __future__ import annotations

import argparse
import os
import random
import time

import numpy as np

from bamax.core.errors import BamaxError
from bamax.core.rng import method_keys
from bamax.core.seeds import evaluation_seeds
from bamax.explorers import make_explorer
from bamax.maze import Maze, generate_maze, start_cells
from bamax.maze.hexgrid import neighbour_table
from bamax.runner import run_world
from bamax.world import World

METHODS = [
    "dfs",
    "bfs",
    "collab-dfs",
    "collab-bfs",
    "nearest-frontier",
    "minpos",
    "hungarian",
    "pocket",
    "pocket-assigned",
    "bamax",
    "bamax-paper",
]


def reference_collab_dfs(maze: Maze, starts: list[int], seed: int) -> int:
    """One collaborative-DFS episode in plain Python; returns its simulation steps.

    Each agent keeps a stack of cells; it enters a random open neighbour that no agent
    has explored (pushing it), else walks back to the previous cell of its stack
    (popping), else it is finished. The episode ends when every cell is explored or
    after ``4 * cells`` steps.
    """
    cells = maze.rows * maze.cols
    nbr = neighbour_table(maze.rows, maze.cols).tolist()
    open_sides = maze.open_sides.tolist()
    adjacent = [[nbr[c][d] for d in range(6) if open_sides[c][d]] for c in range(cells)]
    rng = random.Random(seed)
    pos = list(starts)
    occupied = set(pos)
    explored = set(pos)
    stacks = [[c] for c in pos]
    step = 0
    while len(explored) < cells and step < 4 * cells:
        step += 1
        for i, here in enumerate(pos):
            fresh = [n for n in adjacent[here] if n not in explored]
            if fresh:
                target, push = rng.choice(fresh), True
            elif len(stacks[i]) > 1:
                target, push = stacks[i][-2], False
            else:
                continue  # finished
            if target in occupied:
                continue  # a collision: try again next step
            occupied.remove(here)
            occupied.add(target)
            explored.add(target)
            pos[i] = target
            if push:
                stacks[i].append(target)
            else:
                stacks[i].pop()
    return step


def time_reference(mazes, starts) -> tuple[float, int]:
    began = time.perf_counter()
    steps = sum(reference_collab_dfs(m, s.tolist(), seed=m.seed) for m, s in zip(mazes, starts))
    return time.perf_counter() - began, steps


def time_method(method: str, mazes, starts, seeds) -> tuple[float, int]:
    explorer = make_explorer(method)
    keys = method_keys(0, np.asarray(seeds), explorer.name)
    began = time.perf_counter()
    world = run_world(World(mazes, np.stack(starts)), explorer, keys)
    return time.perf_counter() - began, int(world.steps.sum())


def available(methods: list[str]) -> list[str]:
    names = []
    for name in methods:
        try:
            make_explorer(name)
        except BamaxError:
            print(f"(skipping {name}: not in this install)")
            continue
        names.append(name)
    return names


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 60])
    parser.add_argument("--mazes", type=int, default=100)
    parser.add_argument("--agents", type=int, default=4)
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument(
        "--repeats", type=int, default=2, help="best of this many timings per method (the reference's too)"
    )
    args = parser.parse_args()
    methods = available(args.methods.split(","))
    seeds = evaluation_seeds(args.mazes)
    for method in methods:  # warm-up: compile or load every kernel before timing
        time_method(
            method,
            [generate_maze(6, 6, s) for s in seeds[:2]],
            [start_cells(6, 6, s, args.agents) for s in seeds[:2]],
            seeds[:2],
        )
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    print(f"{'size':>4} {'method':<17} {'wall s':>8} {'agent-moves':>12} {'agent-moves/s':>14} {'x reference':>12}")
    for size in args.sizes:
        mazes = [generate_maze(size, size, s) for s in seeds]
        starts = [start_cells(size, size, s, args.agents) for s in seeds]
        wall, steps = min(time_reference(mazes, starts) for _ in range(args.repeats))
        reference_rate = steps * args.agents / wall
        print(
            f"G{size:<3} {'python reference':<17} {wall:8.3f} {steps * args.agents:12,d} {reference_rate:14,.0f} "
            f"{1.0:11.1f}x",
            flush=True,
        )
        for method in methods:
            wall, steps = min(time_method(method, mazes, starts, seeds) for _ in range(args.repeats))
            rate = steps * args.agents / wall
            print(
                f"G{size:<3} {method:<17} {wall:8.3f} {steps * args.agents:12,d} {rate:14,.0f} "
                f"{rate / reference_rate:11.1f}x",
                flush=True,
            )
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()

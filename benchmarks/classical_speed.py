"""Time the classical Table 1: dfs, bfs, collab-dfs, collab-bfs on G10/G20/G40/G60, 100 mazes, 4 agents.

One process, one lockstep batch of 100 mazes per (method, size), maze seeds from the
documented evaluation set. Prints wall time, agent-moves/s, the per-step cost per
cell (G10 vs G60: linear cost in cells x steps means a flat column), completion
rate and mean steps/backtracks beside the paper's Table 1.

    python benchmarks/classical_speed.py [--mazes 100] [--sizes 10 20 40 60] [--methods ...]
"""

from __future__ import annotations

import argparse
import time

from bamax.core.seeds import evaluation_seeds
from bamax.runner import run_method

PAPER_STEPS = {  # Table 1 of the paper (">" = did not finish)
    "dfs": ["149", "620", "2496", ">5900"],
    "bfs": ["290", ">1600", ">5900", ">6100"],
    "collab-dfs": ["64", "276", "1061", "2383"],
    "collab-bfs": ["182", "710", "2902", ">5900"],
}
SIZES = [10, 20, 40, 60]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mazes", type=int, default=100)
    parser.add_argument("--sizes", type=int, nargs="+", default=SIZES)
    parser.add_argument("--methods", default="dfs,bfs,collab-dfs,collab-bfs")
    parser.add_argument("--agents", type=int, default=4)
    args = parser.parse_args()
    seeds = evaluation_seeds(args.mazes)
    run_method("collab-dfs", 10, 10, seeds[:2], args.agents)  # compile the kernels first
    run_method("bfs", 10, 10, seeds[:2], args.agents)
    print(
        f"{'method':<11} {'size':>4} {'wall s':>7} {'moves/s':>10} {'us/step/maze':>12} "
        f"{'ns/cell-step':>12} {'complete':>8} {'steps':>8} {'paper':>6} {'backtracks':>10}"
    )
    total = 0.0
    for method in args.methods.split(","):
        for size in args.sizes:
            start = time.perf_counter()
            world = run_method(method, size, size, seeds, args.agents)
            wall = time.perf_counter() - start
            total += wall
            maze_steps = world.steps.sum()  # steps actually simulated, summed over mazes
            moves = maze_steps * args.agents
            per_step = wall / world.t * 1e6 / world.num_mazes
            per_cell = wall / maze_steps / world.num_cells * 1e9
            paper = PAPER_STEPS.get(method, ["-"] * 4)[SIZES.index(size)] if size in SIZES else "-"
            print(
                f"{method:<11} {size:>4} {wall:>7.2f} {moves / wall:>10.0f} {per_step:>12.1f} "
                f"{per_cell:>12.2f} {world.completed.mean():>8.2f} {world.steps.mean():>8.1f} {paper:>6} "
                f"{world.backtracks.sum(1).mean():>10.1f}",
                flush=True,
            )
    print(f"total wall time {total:.1f} s")


if __name__ == "__main__":
    main()

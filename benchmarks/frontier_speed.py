"""Time the frontier baselines: nearest-frontier, minpos, hungarian on G10/G20/G40/G60.

One process, one lockstep batch of the evaluation mazes (100 by default) per
(method, size), 4 agents. Prints wall time, completion rate, mean steps and mean
backtrack trips, so a speed-up that changes the exploration shows up beside it.

    python benchmarks/frontier_speed.py [--mazes 100] [--sizes 10 20 40 60] [--methods ...]
"""

from __future__ import annotations

import argparse
import time

from bamax.core.seeds import evaluation_seeds
from bamax.runner import run_method

METHODS = "nearest-frontier,minpos,hungarian"
SIZES = [10, 20, 40, 60]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mazes", type=int, default=100)
    parser.add_argument("--sizes", type=int, nargs="+", default=SIZES)
    parser.add_argument("--methods", default=METHODS)
    parser.add_argument("--agents", type=int, default=4)
    args = parser.parse_args()
    seeds = evaluation_seeds(args.mazes)
    methods = args.methods.split(",")
    for method in methods:  # compile (or load) the numba kernels before timing
        run_method(method, 6, 6, seeds[:2], args.agents)
    print(f"{'method':<17} {'size':>4} {'wall s':>8} {'complete':>8} {'steps':>8} {'backtracks':>10}")
    for method in methods:
        for size in args.sizes:
            start = time.perf_counter()
            world = run_method(method, size, size, seeds, args.agents)
            wall = time.perf_counter() - start
            print(
                f"{method:<17} {size:>4} {wall:>8.2f} {world.completed.mean():>8.2f} "
                f"{world.steps.mean():>8.1f} {world.backtracks.sum(1).mean():>10.1f}",
                flush=True,
            )


if __name__ == "__main__":
    main()

"""Milliseconds per maze of every family on G10/G20/G40/G60, compiled and (optionally) before.

"After" is the whole public call, ``make_generator(family, n, n)(seed)`` (the mask, the
seeded stream, the compiled carving, the wall bytes and the ``Maze`` object), timed per
maze on ``--mazes`` seeds, after one untimed warm-up maze (numba's cache loading is not
timed). "Before" is the same maze by ``tests/maze_reference.py`` (the 0.2.0
numpy/scipy code kept as the tests' oracle) on ``--reference-mazes`` seeds; every
"before" maze is also checked to equal its compiled twin. Each figure is the mean over
the seeds of the best of ``--repeats`` timings of that seed (the machine may be shared;
the load average is printed).

    python benchmarks/maze_speed.py [--sizes 10 20 40 60] [--families paper,perfect,...]
                                    [--shape rect] [--mazes 50] [--reference-mazes 5]
                                    [--repeats 3] [--no-reference]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from bamax.maze import FAMILIES, make_generator


def best_ms(call, seed: int, repeats: int) -> float:
    """Best of ``repeats`` timings of ``call(seed)``, in milliseconds."""
    best = float("inf")
    for _ in range(repeats):
        began = time.perf_counter()
        call(seed)
        best = min(best, time.perf_counter() - began)
    return 1e3 * best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", type=int, default=[10, 20, 40, 60])
    parser.add_argument("--families", default=",".join(FAMILIES))
    parser.add_argument("--shape", default="rect")
    parser.add_argument("--mazes", type=int, default=50)
    parser.add_argument("--reference-mazes", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--no-reference", action="store_true", help="time only the compiled generators")
    args = parser.parse_args()
    reference = None
    if not args.no_reference:
        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
        import maze_reference as reference

    print(f"load average {os.getloadavg()[0]:.2f}; ms per maze (mean over seeds of the best of {args.repeats})")
    print(f"{'family':<8} {'grid':>5} {'compiled':>9} {'before':>9} {'speed-up':>9}")
    for family in args.families.split(","):
        for n in args.sizes:
            generate = make_generator(family, n, n, args.shape)
            generate(10**6)  # warm-up: numba cache loading
            after = np.mean([best_ms(generate, seed, args.repeats) for seed in range(args.mazes)])
            before_text = speed_up = ""
            if reference is not None:
                seeds = range(args.reference_mazes)

                def old(seed: int, n: int = n, family: str = family) -> tuple:
                    return reference.reference_maze(family, n, n, seed, args.shape)

                before = np.mean([best_ms(old, seed, args.repeats) for seed in seeds])
                for seed in seeds:
                    assert np.array_equal(old(seed)[0], generate(seed).walls), (family, n, seed)
                before_text, speed_up = f"{before:9.3f}", f"{before / after:8.0f}x"
            print(f"{family:<8} G{n:<4} {after:9.3f} {before_text:>9} {speed_up:>9}")
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()

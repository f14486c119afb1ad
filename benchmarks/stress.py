"""Stress test of the coverage guarantee: >= 10 000 random episodes, every method.

    python benchmarks/stress.py [--episodes 10000] [--workers 2] [--seed 0] [--no-stall] [--no-comm-range]
        [--methods M,...]

Grids 1x2..60x60 (square and rectangular) of every maze family and shape, k = 1..8, random agent failures,
random stall probabilities (SPEC section 10; two thirds of the cases, P in 0.05..0.5; ``--no-stall``: none),
random communication ranges for the methods that play one (two thirds, R in 0..6; ``--no-comm-range``: none), every
method (``bamax`` with the shipped model when present, and an untrained network),
random and adversarial policies under :class:`bamax.explorers.assisted.AssistedExplorer`.
Every episode is replay-checked; every episode of a backtrack-assisted method must
explore every reachable cell before its cap (see :mod:`bamax.experiments.stress`).
Prints a summary table; exit status 1 if anything failed.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import sys
import time

from bamax.experiments import stress


def _init_worker():
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10_000)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--batch", type=int, default=6, help="mazes per case (one lockstep World)")
    parser.add_argument("--no-stall", action="store_true", help="no unreliable moves (the cases of bamax 0.3)")
    parser.add_argument("--no-comm-range", action="store_true", help="every case with the shared map (comm_range inf)")
    parser.add_argument("--methods", help="comma-separated stress methods (default: every available one)")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    wanted = args.methods.split(",") if args.methods else stress.GUARANTEED + stress.BEST_EFFORT
    methods = stress.available(wanted)
    skipped = sorted(set(wanted) - set(methods))
    cases = stress.random_cases(
        args.episodes, methods, seed=args.seed, batch=args.batch, stalls=not args.no_stall,
        comm_ranges=not args.no_comm_range,
    )  # fmt: skip
    cases.sort(key=lambda c: -c.cells * c.cap)  # biggest first: the pool ends evenly
    ctx = mp.get_context("spawn")
    with ctx.Pool(args.workers, initializer=_init_worker) as pool:
        results = list(pool.imap_unordered(stress.run_case, cases, chunksize=1))
    summary = stress.summarise(results)
    wall = time.perf_counter() - start
    print(report(summary, wall, args, skipped))
    return 1 if summary["problems"] else 0


def report(summary: dict, wall: float, args, skipped) -> str:
    lines = [
        "| method | guarantee | episodes | complete | unreachable (cut off) | capped | failed agents "
        "| with stalls | stalls | with a finite range | failures | CPU s |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, row in summary["methods"].items():
        kind = "full coverage" if name in stress.GUARANTEED else "none (best effort)"
        lines.append(
            f"| {name} | {kind} | {row['episodes']} | {row['complete']} | {row['unreachable']} | "
            f"{row['capped']} | {row['failed_agents']} | {row['stalled']} | {row['stalls']} | {row['ranged']} "
            f"| {row['failures']} | {row['seconds']:.0f} |"
        )
    total = summary["episodes"]
    lines.append("")
    lines.append(
        f"{total} episodes, {len(summary['problems'])} failures, {wall:.1f} s wall "
        f"({args.workers} workers, seed {args.seed})"
        + (f"; skipped (not available): {', '.join(skipped)}" if skipped else "")
    )
    for problem in summary["problems"][:20]:
        lines.append(f"FAIL {problem}")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())

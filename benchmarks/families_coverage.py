"""Does every method complete on every maze family and shape? (issue 9's acceptance check)

    python benchmarks/families_coverage.py [--mazes 100] [--size 20] [--workers 2] [--out DIR]

Two ``bamax benchmark`` sweeps on the evaluation mazes: every default method on every
family x built-in shape with 4 agents, then on ``perfect`` mazes of every shape with 1, 8
and 16 agents. Prints, per method, the completion rate (episodes that explored every
cell of the shape within the SPEC cap ``4 * rows * cols``) and the worst (family, shape,
team size) cell. Exit status 1 if a backtrack-assisted method (docs/guarantees.md)
missed an episode.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import time
from collections import defaultdict
from pathlib import Path

from bamax.cli import main as bamax
from bamax.experiments.benchmark import RESULTS, read_results
from bamax.maze import FAMILIES, SHAPES

GUARANTEED = ("nearest-frontier", "minpos", "hungarian", "bamax")


def sweep(out: Path, args, family: str, agents: list[int]) -> list[dict]:
    argv = [
        "benchmark",
        "--sizes",
        str(args.size),
        "--mazes",
        str(args.mazes),
        "--agents",
        *map(str, agents),
        "--family",
        family,
        "--shape",
        ",".join(SHAPES),
        "--workers",
        str(args.workers),
        "--out",
        str(out),
        "--no-plots",
        "--resume",
    ]
    with contextlib.redirect_stdout(io.StringIO()):  # the benchmark's tables: in DIR/table.md
        code = bamax(argv)
    if code != 0:
        raise SystemExit(f"benchmark failed: {' '.join(argv)}")
    return read_results(out / RESULTS)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mazes", type=int, default=100)
    parser.add_argument("--size", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="families_coverage")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    out = Path(args.out)
    records = sweep(out / "k4", args, ",".join(FAMILIES), [4]) + sweep(out / "perfect_k", args, "perfect", [1, 8, 16])
    cells = defaultdict(lambda: defaultdict(list))
    for r in records:
        cells[r["method"]][(r["family"], r["shape"], r["agents"])].append(r["completed"])
    print("| method | episodes | completed | worst cell (family, shape, agents): rate |")
    print("|---|---:|---:|---|")
    missed = False
    for method, by_cell in cells.items():
        done = [c for flags in by_cell.values() for c in flags]
        worst = min(by_cell, key=lambda cell: sum(by_cell[cell]) / len(by_cell[cell]))
        rate = sum(by_cell[worst]) / len(by_cell[worst])
        print(
            f"| {method} | {len(done)} | {100 * sum(done) / len(done):.2f}% | {', '.join(map(str, worst))}: "
            f"{100 * rate:.0f}% |"
        )
        missed |= method in GUARANTEED and not all(done)
    print(f"\n{len(records)} episodes, {time.perf_counter() - start:.0f} s wall ({args.workers} workers)")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())

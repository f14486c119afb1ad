"""Where a sweep's methods lose steps against the lower bound, by phase of the episode.

Every step, ``k`` agents could enter ``k`` new cells; a *lost move* is one of those that
did not (a backtrack over explored cells, a wait, a collision, an agent with nothing left to
do). An episode of ``T`` steps on ``N`` cells has ``k T - (N - k)`` of them, so they are
the whole of the gap between the steps and the plain counting bound. This script splits
them by how much of the maze was explored when they happened, from the per-step coverage
of a sweep's records (``bamax benchmark`` / ``bamax generalise`` output)::

    python scripts/excess.py RUN_DIR [--size 60] [--agents 4]

and prints one markdown row per method x grid x team size: the mean lost moves per episode
in each coverage band, their total, and the steps after 99 % coverage.
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from bamax.core.errors import BamaxError
from bamax.experiments.benchmark import read_results

#: Coverage bands (share of the maze's cells explored before the step).
BANDS = (0.0, 0.5, 0.8, 0.9, 0.95, 0.99, 1.0)


def lost_by_band(coverage: list[int], agents: int) -> tuple[np.ndarray, int]:
    """Lost moves of one episode in each band of :data:`BANDS`, and its steps after 99 %."""
    explored = np.asarray(coverage, dtype=np.int64)
    share = explored[:-1] / explored[-1]
    lost = agents - np.diff(explored)
    band = np.searchsorted(BANDS, share, side="right") - 1
    by_band = np.bincount(np.minimum(band, len(BANDS) - 2), weights=lost, minlength=len(BANDS) - 1)
    return by_band, int((share >= 0.99).sum())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a sweep's output folder (its results.jsonl)")
    parser.add_argument("--size", type=int, help="only grids with this many rows")
    parser.add_argument("--agents", type=int, help="only this team size")
    args = parser.parse_args(argv)
    try:
        records = read_results(args.run / "results.jsonl")  # untrusted: checked line by line
    except BamaxError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    groups: dict[tuple, list] = defaultdict(list)
    for r in records:
        if (args.size and r["rows"] != args.size) or (args.agents and r["agents"] != args.agents):
            continue
        if r.get("coverage") and r["completed"]:
            key = (r["method"], r["rows"], r["cols"], r["agents"])
            groups[key].append(lost_by_band(r["coverage"], r["agents"]))
    bands = [f"{lo:.0%}-{hi:.0%}" for lo, hi in zip(BANDS[:-1], BANDS[1:])]
    print("| method | grid | k | episodes | " + " | ".join(bands) + " | lost moves | steps after 99 % |")
    print("|---" * (6 + len(bands)) + "|")
    for (method, rows, cols, k), found in sorted(groups.items()):
        lost = np.mean([f[0] for f in found], axis=0)
        tail = np.mean([f[1] for f in found])
        cells = " | ".join(f"{x:.1f}" for x in lost)
        print(f"| {method} | {rows}x{cols} | {k} | {len(found)} | {cells} | {lost.sum():.1f} | {tail:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Time the classical Table 1 as a whole process: `bamax benchmark` on the paper's four baselines.

    python benchmarks/table1_speed.py [--mazes 100] [--sizes 10 20 40 60] [--workers N] [--plots]

Runs ``bamax benchmark --methods dfs,bfs,collab-dfs,collab-bfs --sizes 10 20 40 60
--mazes 100`` in a subprocess into a temporary folder and reports its wall time
(start-up, imports, every episode, lower bounds, report; plots only with ``--plots``),
the agent-steps per second (sum over episodes of steps x agents, divided by that wall
time) and, from the records' ``wall_s``, each size's worker time per simulation step
and per cell-step — the cost should grow about linearly in cells x steps.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

METHODS = "dfs,bfs,collab-dfs,collab-bfs"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--methods", default=METHODS)
    parser.add_argument("--sizes", nargs="+", default=["10", "20", "40", "60"])
    parser.add_argument("--mazes", default="100")
    parser.add_argument("--agents", default="4")
    parser.add_argument("--workers", help="default: bamax's default (CPU cores)")
    parser.add_argument("--plots", action="store_true", help="include the coverage plots in the timing")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as out:
        command = [
            "bamax",
            "benchmark",
            "--methods",
            args.methods,
            "--sizes",
            *args.sizes,
            "--mazes",
            args.mazes,
            "--agents",
            args.agents,
            "--out",
            out,
        ]
        if args.workers:
            command += ["--workers", args.workers]
        if not args.plots:
            command.append("--no-plots")
        print("$", " ".join(command), file=sys.stderr)
        load = os.getloadavg()[0]
        start = time.perf_counter()
        cpu_before = _children_cpu()
        subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - start
        cpu = _children_cpu() - cpu_before
        records = [json.loads(line) for line in (Path(out) / "results.jsonl").read_text().splitlines()]
    report(records, wall)
    print(
        f"CPU time            {cpu:.2f} s (user + system, all its processes; wall time if alone on "
        f"{os.cpu_count()} idle cores is about CPU / cores)"
    )
    print(f"load average        {load:.2f} before, {os.getloadavg()[0]:.2f} after")


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def report(records: list[dict], wall: float) -> None:
    agent_steps = sum(r["steps"] * r["agents"] for r in records)
    incomplete = sum(not r["completed"] for r in records)
    print(f"episodes            {len(records)} ({incomplete} capped)")
    print(f"wall time           {wall:.2f} s (whole process)")
    print(f"agent-steps         {agent_steps}")
    print(f"agent-steps/s       {agent_steps / wall:,.0f}")
    by_size = defaultdict(lambda: [0.0, 0, 0])
    for r in records:
        entry = by_size[(r["rows"], r["cols"])]
        entry[0] += r["wall_s"]
        entry[1] += r["steps"]
        entry[2] += r["steps"] * r["rows"] * r["cols"]
    print("grid   worker-s   steps     us/step   ns/cell-step")
    for (rows, cols), (seconds, steps, cell_steps) in sorted(by_size.items()):
        print(
            f"{rows}x{cols:<4} {seconds:8.2f}   {steps:<8d}  {1e6 * seconds / steps:7.1f}   "
            f"{1e9 * seconds / cell_steps:8.1f}"
        )


if __name__ == "__main__":
    main()

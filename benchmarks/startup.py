"""Start-up and first-run times of ``bamax`` commands, as whole processes.

Measures, each as a separate process timed from launch to exit (wall seconds):

* ``bamax episode --size 10 --method bamax`` and ``--method collab-dfs`` with a warm kernel
  cache (one untimed run first), ``--repeat`` times each;
* with ``--benchmark``: the default ``bamax benchmark --no-plots`` in a **fresh clone** of
  this repository (``git clone`` of the committed HEAD into a temporary folder, so numba's
  kernel cache starts empty: compilation included), then the same command again in that
  clone (every kernel cached).

Usage: ``python benchmarks/startup.py [--repeat 5] [--benchmark]``. The load average is
printed before and after: timings are only meaningful on a quiet machine.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def timed(argv: list[str], cwd: Path, pythonpath: Path) -> float:
    """Wall seconds of ``python -m bamax.cli ARGV`` (fails loudly if the command fails)."""
    env = {**os.environ, "PYTHONPATH": str(pythonpath)}
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "bamax.cli", *argv], cwd=cwd, env=env, check=True, capture_output=True)
    return time.perf_counter() - start


def episode_times(method: str, repeat: int, tmp: Path) -> list[float]:
    argv = ["episode", "--size", "10", "--method", method, "--out", str(tmp / f"{method}.json")]
    timed(argv, tmp, ROOT)  # warm the kernel cache
    return [timed(argv, tmp, ROOT) for _ in range(repeat)]


def benchmark_times(tmp: Path) -> tuple[float, float]:
    clone = tmp / "clone"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
    first = timed(["benchmark", "--no-plots", "--out", str(tmp / "first")], clone, clone)
    later = timed(["benchmark", "--no-plots", "--out", str(tmp / "later")], clone, clone)
    return first, later


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="timed runs per episode command (default 5)")
    parser.add_argument("--benchmark", action="store_true", help="also time the default benchmark in a fresh clone")
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        for method in ("bamax", "collab-dfs"):
            times = episode_times(method, args.repeat, tmp)
            print(
                f"bamax episode --size 10 --method {method:10s}  min {min(times):.2f} s  "
                f"median {statistics.median(times):.2f} s  max {max(times):.2f} s  ({len(times)} runs, warm cache)"
            )
        if args.benchmark:
            first, later = benchmark_times(tmp)
            print(f"bamax benchmark --no-plots, fresh clone (compilation included): {first:.1f} s")
            print(f"bamax benchmark --no-plots, same clone again (kernels cached):  {later:.1f} s")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()

"""The number docs/train-your-own.md reports: the MaskablePPO recipe, trained and scored.

Runs ``examples/sb3_maskable_ppo.py`` (SuperSuit + sb3-contrib MaskablePPO, parameter
sharing) once per training seed with the recipe's settings, and prints each run's
held-out score (bamax benchmark's evaluation mazes, never trained on) next to random
moves, ``nearest-frontier`` and ``bamax`` on the same mazes, then the mean over seeds.

Usage (needs the sb3 extra; about 4-6 minutes per seed on one free core)::

    python benchmarks/train_your_own.py [--seeds 0 1 2] [--total-timesteps 200000] [--out runs/recipe]
        [-- extra flags for the example, e.g. --obs-type image]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RECIPE = ROOT / "examples" / "sb3_maskable_ppo.py"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--total-timesteps", type=int, default=200_000)
    parser.add_argument("--out", default="runs/recipe")
    args, extra = parser.parse_known_args()
    extra = [flag for flag in extra if flag != "--"]
    runs = []
    for seed in args.seeds:
        out = Path(args.out) / f"seed{seed}"
        command = [
            sys.executable,
            str(RECIPE),
            "--seed",
            str(seed),
            "--total-timesteps",
            str(args.total_timesteps),
            "--out",
            str(out),
            *extra,
        ]
        print("$", " ".join(command), flush=True)
        subprocess.run(command, check=True)
        runs.append(json.loads((out / "results.json").read_text()))
    names = list(runs[0]["held_out"])
    print(f"\nheld-out mean steps over {len(runs)} training seed(s) ({runs[0]['config']['eval_mazes']} mazes each):")
    for name in names:
        steps = [run["held_out"][name]["mean_steps"] for run in runs]
        done = [run["held_out"][name]["completed"] for run in runs]
        each = ", ".join(f"{s:.1f}" for s in steps)
        print(
            f"  {name:18s} {sum(steps) / len(steps):6.1f}  (per seed: {each}; completed "
            f"{100 * sum(done) / len(done):.1f} %)"
        )
    seconds = [run["train_seconds"] for run in runs]
    print(f"training time per run: {', '.join(f'{s:.0f} s' for s in seconds)}")


if __name__ == "__main__":
    main()

"""``bamax train-seeds``: the same training run for several seeds, locally or as Ray tasks.

Each seed ``S`` is one ``bamax train --seed S --out OUT/seed-S`` run with the other flags
passed through (``--recipe``, ``--size``, ``--episodes``, ``--reward``, ``--agents``,
``--set``), in its own process. Without ``--ray`` the seeds run one after another on this machine; with
``--ray [ADDRESS]`` each seed is a Ray task (:mod:`.ray_runner`) on a local instance or a
cluster - then ``OUT`` must be a folder every node can write (a shared filesystem).
With the paper recipe a run folder that already holds a ``config.json`` is continued with
``--resume``, so rerunning the command, or Ray rerunning a task whose worker died, picks
each seed up from its last checkpoint; a ``bamax``-recipe run (a few minutes, not
resumable) that has its ``summary.json`` is done and skipped, one without it starts again.
A progress bar counts finished seeds; at the end one line per seed repeats the last line ``bamax train`` printed.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from bamax.core.errors import BamaxError
from bamax.experiments import ray_runner

PASSED_FLAGS = ("recipe", "size", "episodes", "reward", "agents", "comm_range", "stall")


def train_arguments(args, seed: int) -> list[str]:
    """``bamax train`` arguments for one seed (the run folder decides ``--resume``)."""
    argv = ["train", "--seed", str(seed), "--out", str(Path(args.out) / f"seed-{seed}")]
    for flag in PASSED_FLAGS:
        value = getattr(args, flag, None)
        if value is not None:
            argv += [f"--{flag.replace('_', '-')}", str(value)]
    for override in getattr(args, "set", None) or []:
        argv += ["--set", override]
    return argv


def train_one(job: tuple[int, list[str]]) -> tuple[int, int, str]:
    """Run ``bamax train`` for one seed in a child process: ``(seed, exit status, last line)``."""
    seed, argv = job
    out = Path(argv[argv.index("--out") + 1])
    paper = "--recipe" in argv and argv[argv.index("--recipe") + 1] == "paper"
    if not paper and (out / "summary.json").exists():
        return seed, 0, f"seed {seed}: already trained in {out}"
    if paper and (out / "config.json").exists():
        argv = [*argv, "--resume"]
    done = subprocess.run([sys.executable, "-m", "bamax.cli", *argv], capture_output=True, text=True)
    lines = (done.stdout + done.stderr if done.returncode else done.stdout).strip().splitlines()
    errors = [line for line in lines if line.startswith("error:")]
    return seed, done.returncode, (errors or lines or [""])[-1]


def check_flags(args, seed: int) -> None:
    """Bad training flags fail here, once, before anything runs - checked as ``bamax train``
    checks them (its config, the overrides, then the config's ``check``)."""
    from bamax.learner.recipes import config_from_args

    config_from_args(args, size=10 if args.size is None else args.size, seed=seed)


def main(args) -> int:
    seeds = list(dict.fromkeys(args.seeds))
    check_flags(args, seeds[0])
    jobs = [(seed, train_arguments(args, seed)) for seed in seeds]
    ray = None
    if getattr(args, "ray", None) is not None:
        ray = ray_runner.connect(args.ray, verbose=getattr(args, "verbose", False))
    Path(args.out).mkdir(parents=True, exist_ok=True)
    from tqdm import tqdm

    results = {}
    with tqdm(total=len(jobs), unit="seed", file=sys.stderr, desc="train-seeds") as bar:

        def on_done(result):
            results[result[0]] = result
            bar.update(1)

        if ray:
            ray_runner.run_tasks(ray, train_one, jobs, on_done)
        else:
            for job in jobs:
                on_done(train_one(job))
    failed = [results[s] for s in seeds if results[s][1] != 0]
    for seed in seeds:
        print(f"seed {seed}: {results[seed][2]}")
    if failed:
        seed, status, line = failed[0]
        message = line.removeprefix("error: ") or f"exit status {status}"
        raise BamaxError(f"training seed {seed} failed ({len(failed)} of {len(seeds)} seeds): {message}")
    return 0

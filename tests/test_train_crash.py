"""``bamax train`` killed with SIGKILL at random moments resumes to the uninterrupted result
(issue 5, item 4).

A tiny run (G4, 24 episodes, a checkpoint every 4) is SIGKILLed twice - once at a random
moment after its first checkpoint, once at a random moment of the resumed run (possibly
still starting up) - then resumed with ``--resume`` to the end. Training is
deterministic (seeded torch, numpy and replay sampling; the checkpoint holds the
optimiser, replay buffer and RNG states), so the final weights must equal, bit for bit,
those of an uninterrupted run of the same config (run in-process from the run's own
``config.json``), with the same episode count. (A kill during an atomic write may leave
a ``.NAME.*.tmp`` file behind; it is never read, and the target file is either the old
or the new version.)
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

FLAGS = [
    "--recipe",
    "paper",
    "--size",
    "4",
    "--episodes",
    "24",
    "--seed",
    "3",
    "--agents",
    "2",
    "--set",
    "num_envs=4",
    "--set",
    "checkpoint_interval=4",
    "--set",
    "eval_interval=0",
    "--set",
    "eval_mazes=2",
    "--set",
    "batch_size=16",
    "--set",
    "learning_starts=4",
    "--set",
    "buffer_size=1000",
]


def start(out: Path, resume: bool) -> subprocess.Popen:
    argv = [sys.executable, "-m", "bamax.cli", "train", *FLAGS, "--out", str(out)] + (["--resume"] if resume else [])
    return subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def kill_after(proc: subprocess.Popen, ready, delay: float) -> bool:
    """SIGKILL ``proc`` ``delay`` s after ``ready()`` holds; False if it finished first."""
    deadline = time.monotonic() + 60
    while not ready() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(delay)
    if proc.poll() is not None:
        return False
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    return True


def weights(path: Path) -> dict:
    from bamax.models.checkpoint import read_safetensors

    return read_safetensors(path)[0]


def test_sigkilled_training_resumes_to_the_uninterrupted_weights(tmp_path):
    rng = np.random.default_rng(int.from_bytes(os.urandom(4), "little"))  # random kill points
    out = tmp_path / "killed"
    first = start(out, resume=False)
    checkpointed = lambda: (out / "state" / "latest.json").exists()  # noqa: E731
    kill_after(first, checkpointed, float(rng.uniform(0.0, 1.5)))
    second = start(out, resume=True)
    kill_after(second, lambda: True, float(rng.uniform(0.5, 4.0)))
    last = start(out, resume=True)
    _, err = last.communicate(timeout=120)
    assert last.returncode == 0, err

    from bamax.learner.paper.train import TrainConfig, train

    config = TrainConfig(**json.loads((out / "config.json").read_text()))
    full = train(config, tmp_path / "full", progress=False)
    assert full.counters.episodes == 24
    assert json.loads((out / "summary.json").read_text())["episodes"] == 24
    resumed, reference = weights(out / "model.safetensors"), weights(tmp_path / "full" / "model.safetensors")
    assert resumed.keys() == reference.keys()
    for name in reference:
        assert torch.equal(resumed[name], reference[name]), name

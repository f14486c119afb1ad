"""Training speed of the BAMAX learner on this machine.

Measures, on G10 with 4 agents and the default :class:`~bamax.learner.paper.train.TrainConfig`:

* **env transitions/s**: agent steps of training rounds (``num_envs`` mazes in lockstep,
  epsilon-greedy decisions with batched inference, planner steps, replay writes), no
  gradient updates;
* **gradient updates/s**: DQN updates (batch sampling, image rebuild, forward/backward
  of online and target networks, Adam) on a filled buffer.

Usage: ``python benchmarks/train_speed.py [--rounds 4] [--updates 100] [--threads 1]``.
Timings are noisy when other processes share the cores; run it on a quiet machine.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--updates", type=int, default=100)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--local-obs", default="paper")
    args = parser.parse_args()

    from bamax.learner.paper.train import TrainConfig, Trainer

    config = TrainConfig(threads=args.threads, learning_starts=10**9, local_obs=args.local_obs)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(config, Path(tmp))
        trainer.run_round(config.num_envs, lambda loss: None)  # warm-up (numba, torch)
        steps0, start = trainer.counters.env_steps, time.perf_counter()
        for _ in range(args.rounds):
            trainer.run_round(config.num_envs, lambda loss: None)
        env_rate = (trainer.counters.env_steps - steps0) / (time.perf_counter() - start)
        trainer.update()
        start = time.perf_counter()
        for _ in range(args.updates):
            trainer.update()
        update_rate = args.updates / (time.perf_counter() - start)
    print(f"G{config.size}, {config.agents} agents, {config.num_envs} mazes in lockstep, {args.threads} thread(s)")
    print(f"env transitions/s (no updates): {env_rate:,.0f}")
    print(f"gradient updates/s (batch {config.batch_size}): {update_rate:,.1f}")


if __name__ == "__main__":
    main()

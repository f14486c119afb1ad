"""Agent-steps per second of the lockstep world, next to a one-maze-at-a-time loop.

Both runs step the same 100 G60 mazes (4 agents each) with the same pre-drawn random
actions (uniform over the six directions, so many are collisions with walls, as a
random policy's would be): once as one ``World`` of ``B = 100`` mazes, once as 100
``World`` objects with ``B = 1`` stepped in a Python loop. Only ``World.step`` is
timed (maze generation and action drawing are not). ``max_steps`` is raised above the
step count so that no maze finishes early and every timed step does full work.

    python benchmarks/world_speed.py [--mazes 100] [--size 60] [--agents 4] [--steps 1000]

An agent-step is one agent's action in one maze in one step (``B * k`` per world step).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bamax.maze import generate_maze, start_cells
from bamax.world import World


def make_worlds(mazes, starts, batched: bool, max_steps: int) -> list[World]:
    if batched:
        return [World(mazes, starts, max_steps=max_steps)]
    return [World([m], s[None, :], max_steps=max_steps) for m, s in zip(mazes, starts)]


def time_lockstep(mazes, starts, actions: np.ndarray) -> float:
    """Seconds to step all mazes as one batched world."""
    (world,) = make_worlds(mazes, starts, True, len(actions) + 1)
    began = time.perf_counter()
    for step_actions in actions:
        world.step(step_actions)
    return time.perf_counter() - began


def time_one_at_a_time(mazes, starts, actions: np.ndarray) -> float:
    """Seconds to step every maze as its own ``B = 1`` world, one after another."""
    worlds = make_worlds(mazes, starts, False, len(actions) + 1)
    began = time.perf_counter()
    for b, world in enumerate(worlds):
        for step_actions in actions[:, b : b + 1]:
            world.step(step_actions)
    return time.perf_counter() - began


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mazes", type=int, default=100)
    parser.add_argument("--size", type=int, default=60)
    parser.add_argument("--agents", type=int, default=4)
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=3, help="best of this many timings")
    args = parser.parse_args()

    seeds = range(10_000_000, 10_000_000 + args.mazes)
    mazes = [generate_maze(args.size, args.size, s) for s in seeds]
    starts = np.stack([start_cells(args.size, args.size, s, args.agents) for s in seeds])
    actions = np.random.default_rng(0).integers(0, 6, size=(args.steps, args.mazes, args.agents))
    agent_steps = args.steps * args.mazes * args.agents

    lockstep = min(time_lockstep(mazes, starts, actions) for _ in range(args.repeats))
    single = min(time_one_at_a_time(mazes, starts, actions) for _ in range(max(1, args.repeats - 1)))
    print(f"{args.mazes} G{args.size} mazes x {args.agents} agents x {args.steps} random steps "
          f"({agent_steps:,} agent-steps; best of {args.repeats} lockstep, {max(1, args.repeats - 1)} loop)")
    print(f"lockstep world (B={args.mazes}):      {agent_steps / lockstep:12,.0f} agent-steps/s  ({lockstep:.2f} s)")
    print(f"one maze at a time (B=1 loop): {agent_steps / single:12,.0f} agent-steps/s  ({single:.2f} s)")
    print(f"lockstep speed-up:             {single / lockstep:12.1f} x")


if __name__ == "__main__":
    main()

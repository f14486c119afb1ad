"""Agent-steps per second of the lockstep world, next to a one-maze-at-a-time loop.

Both runs step the same 100 G60 mazes (4 agents each) with the same pre-drawn random
actions (uniform over the six directions, so many are collisions with walls, as a
random policy's would be): once as one ``World`` of ``B = 100`` mazes, once as 100
``World`` objects with ``B = 1`` stepped in a Python loop. Only ``World.step`` is
timed (maze generation and action drawing are not). ``max_steps`` is raised above the
step count so that no maze finishes early and every timed step does full work.

    python benchmarks/world_speed.py [--mazes 100] [--size 60] [--agents 4] [--steps 1000]
                                     [--vector-envs 256] [--vector-size 10] [--vector-steps 2000]
                                     [--comm-range R]

An agent-step is one agent's action in one maze in one step (``B * k`` per world step).

Then :func:`bamax.vector_env` (``--vector-envs`` G``--vector-size`` envs, same agents) is
stepped ``--vector-steps`` times with random *masked* actions (a random open side per
agent, drawn from the returned ``action_mask``, as an RL user's untrained policy would):
the timing covers drawing the actions, ``step`` (observations, rewards, auto-resets with
their maze generation) - everything after ``reset`` (one untimed step first loads the
compiled kernels); the time in auto-resets is reported too, and the time their mazes take to generate (the same mazes
generated again after the run, in one call: an auto-reset generates its mazes inside the
compiled call that writes the world's rows).

``--comm-range R`` (default ``inf``) runs everything under SPEC section 10's communication
range: each agent's own map, merged at the end of every step (the vector env's ``dict``
observations then hold one map per agent).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from bamax.maze import generate_maze, start_cells
from bamax.world import World


def make_worlds(mazes, starts, batched: bool, max_steps: int, comm_range="inf") -> list[World]:
    if batched:
        return [World(mazes, starts, max_steps=max_steps, comm_range=comm_range)]
    return [World([m], s[None, :], max_steps=max_steps, comm_range=comm_range) for m, s in zip(mazes, starts)]


def time_lockstep(mazes, starts, actions: np.ndarray, comm_range="inf") -> float:
    """Seconds to step all mazes as one batched world."""
    (world,) = make_worlds(mazes, starts, True, len(actions) + 1, comm_range)
    began = time.perf_counter()
    for step_actions in actions:
        world.step(step_actions)
    return time.perf_counter() - began


def time_one_at_a_time(mazes, starts, actions: np.ndarray, comm_range="inf") -> float:
    """Seconds to step every maze as its own ``B = 1`` world, one after another."""
    worlds = make_worlds(mazes, starts, False, len(actions) + 1, comm_range)
    began = time.perf_counter()
    for b, world in enumerate(worlds):
        for step_actions in actions[:, b : b + 1]:
            world.step(step_actions)
    return time.perf_counter() - began


def time_vector_env(
    num_envs: int, size: int, agents: int, steps: int, comm_range="inf"
) -> tuple[float, float, float, int]:
    """Seconds for ``steps`` random masked steps of a vector env, seconds of that spent in
    auto-resets, seconds the mazes of those auto-resets take to generate, and the number of
    episodes that ended.

    An auto-reset generates its mazes inside the kernel that writes the world's rows, so
    their share is timed apart: each auto-reset's seeds are kept and, after the run, the
    same mazes are generated again in one call of :func:`bamax.maze.generator.paper_mazes`.
    """
    import bamax
    from bamax.maze.generator import paper_mazes

    env = bamax.vector_env(num_envs, size, size, agents, comm_range=comm_range)
    restart = env._restart
    restarting, batches = [0.0], []

    def timed_restart(envs):
        began = time.perf_counter()
        restart(envs)
        restarting[0] += time.perf_counter() - began
        batches.append(env.maze_seeds[envs])

    env._restart = timed_restart
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    env.step(np.zeros((num_envs, agents), dtype=np.int64))  # load the kernels (not the throughput)
    obs, _ = env.reset(seed=0)
    restarting[0], batches = 0.0, []
    ended = 0
    began = time.perf_counter()
    for _ in range(steps):
        actions = (rng.random(obs["action_mask"].shape) * obs["action_mask"]).argmax(-1)
        obs, _, terminated, truncated, _ = env.step(actions)
        ended += int((terminated | truncated).sum())
    wall = time.perf_counter() - began
    seeds = np.concatenate(batches) if batches else np.zeros(0, dtype=np.int64)
    paper_mazes(size, size, seeds[:1], agents)  # load the kernel
    began = time.perf_counter()
    paper_mazes(size, size, seeds, agents)  # the same mazes, in one call: their generation alone
    return wall, restarting[0], time.perf_counter() - began, ended


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mazes", type=int, default=100)
    parser.add_argument("--size", type=int, default=60)
    parser.add_argument("--agents", type=int, default=4)
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=3, help="best of this many timings")
    parser.add_argument("--vector-envs", type=int, default=256)
    parser.add_argument("--vector-size", type=int, default=10)
    parser.add_argument("--vector-steps", type=int, default=2000)
    parser.add_argument("--comm-range", default="inf", help="an integer >= 0 or inf (SPEC section 10)")
    args = parser.parse_args()
    from bamax.core.conditions import check_comm_range

    comm_range = check_comm_range(args.comm_range)

    seeds = range(10_000_000, 10_000_000 + args.mazes)
    mazes = [generate_maze(args.size, args.size, s) for s in seeds]
    starts = np.stack([start_cells(args.size, args.size, s, args.agents) for s in seeds])
    actions = np.random.default_rng(0).integers(0, 6, size=(args.steps, args.mazes, args.agents))
    agent_steps = args.steps * args.mazes * args.agents

    lockstep = min(time_lockstep(mazes, starts, actions, comm_range) for _ in range(args.repeats))
    single = min(time_one_at_a_time(mazes, starts, actions, comm_range) for _ in range(max(1, args.repeats - 1)))
    print(
        f"{args.mazes} G{args.size} mazes x {args.agents} agents x {args.steps} random steps, comm range "
        f"{comm_range} ({agent_steps:,} agent-steps; best of {args.repeats} lockstep, {max(1, args.repeats - 1)} loop)"
    )
    print(f"lockstep world (B={args.mazes}):      {agent_steps / lockstep:12,.0f} agent-steps/s  ({lockstep:.2f} s)")
    print(f"one maze at a time (B=1 loop): {agent_steps / single:12,.0f} agent-steps/s  ({single:.2f} s)")
    print(f"lockstep speed-up:             {single / lockstep:12.1f} x")

    wall, restarting, generating, ended = time_vector_env(
        args.vector_envs, args.vector_size, args.agents, args.vector_steps, comm_range
    )
    vector_steps = args.vector_steps * args.vector_envs * args.agents
    print(
        f"vector_env: {args.vector_envs} G{args.vector_size} envs x {args.agents} agents x {args.vector_steps} "
        f"random masked steps ({ended} episodes ended and auto-reset)"
    )
    print(
        f"vector_env:                    {vector_steps / wall:12,.0f} agent-steps/s  ({wall:.2f} s, of which "
        f"{restarting:.2f} s in auto-resets; generating their mazes takes {generating:.2f} s)"
    )
    print(f"vector_env without maze generation (estimate): {vector_steps / (wall - generating):12,.0f} agent-steps/s")
    print(f"load average: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()

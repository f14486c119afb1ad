"""How much a one-step look-ahead adds to ``bamax``, with and without seeing the hidden walls.

The *rollout policy* of ``bamax``: every step, one agent (the next in index order, cycling,
that has two or more open sides onto unexplored cells) tries each of those sides in a copy
of the episode that ``bamax`` then plays to its end, and takes the side whose copy ends
soonest (``bamax``'s own choice on ties). Since ``bamax``'s own choice is always one of the
tries, on the true maze the rollout policy is never slower than ``bamax`` (each step keeps
the best completion found so far). The copies are played on

- ``true``: the true maze (a teacher that sees the walls no agent has seen yet: what
  centralized training's rollouts see);
- ``open``: the agents' map with every unseen side open (the free-space assumption);
- ``imagined``: the unseen sides of ``--samples`` other ``paper`` mazes of the same size
  (open where that would cut the maze in two), the tries' lengths summed over them.

Usage (``paper`` mazes of ``bamax benchmark``'s seeds; ``--seed 900`` are the development
mazes of docs/learner.md)::

    python scripts/lookahead.py --size 20 --mazes 10 --seed 900 --walls true open imagined

prints one line per kind of copy: mean steps and steps / lower bound of ``bamax`` and of its
rollout policy on the same mazes.
"""

from __future__ import annotations

import argparse
import copy
import time

import numpy as np

from bamax.core.rng import method_keys
from bamax.core.seeds import evaluation_seeds
from bamax.experiments.lower_bound import lower_bounds
from bamax.explorers import make_explorer
from bamax.maze.families import generate_maze
from bamax.world import World

#: Seeds of the ``imagined`` mazes (apart from every seed set of ``bamax.core.seeds``).
IMAGINED_BASE = 900_000_000


def finish(world: World, explorer) -> int:
    """Play ``world`` to its end with ``explorer`` (compiled); its length."""
    explorer.run_until(world, world.max_steps)
    return int(world.steps[0])


def unseen_sides(world: World) -> np.ndarray:
    """``(N, 6)``: the sides of maze 0 between two unexplored cells (nobody has seen them)."""
    unexplored = ~world.explored[0]
    return unexplored[:, None] & (world.nbr >= 0) & unexplored[np.maximum(world.nbr, 0)]


def connected(world: World) -> bool:
    """Whether maze 0's open sides join every cell."""
    from bamax.maze.types import _component_count  # the maze checks' own count

    return _component_count(world.open_sides[0], world.nbr) == 1


def copies(world: World, walls: str, samples: int, key: int) -> list[World]:
    """The worlds the tries are played in: copies of ``world`` with its unseen sides per ``walls``."""
    if walls == "true":
        return [world]  # (every try plays its own copy)
    hidden = unseen_sides(world)
    out = []
    for j in range(1 if walls == "open" else samples):
        dream = copy.deepcopy(world)
        if walls == "imagined":
            other = generate_maze(world.rows, world.cols, IMAGINED_BASE + key * samples + j).open_sides
            dream.open_sides[0][hidden] = other[hidden]
        if walls == "open" or not connected(dream):
            dream.open_sides[0][hidden] = True
        out.append(dream)
    return out


def rollout_episode(size: int, seed: int, agents: int, walls: str, samples: int) -> tuple[int, int, int]:
    """``(bamax's steps, the rollout policy's steps, the lower bound)`` on the maze of ``seed``."""
    world = World.from_mazes([generate_maze(size, size, seed)], agents)
    explorer = make_explorer("bamax")
    explorer.reset(world, method_keys(0, np.array([seed]), explorer.name))
    alone = finish(copy.deepcopy(world), copy.deepcopy(explorer))
    turn = 0
    while not world.done[0]:
        t, sides = world.t, world.open_unexplored_sides()[0]
        order = [(turn + j) % agents for j in range(agents)]
        chooser = next((i for i in order if world.active[0, i] and sides[i].sum() >= 2), None)
        explorer.override = None
        if chooser is not None:
            turn = chooser + 1
            dreams = copies(world, walls, samples, key=(seed % 100_000) * 100_000 + t)

            def length(move, chooser=chooser, dreams=dreams, t=t):
                total = 0
                for dream in dreams:
                    trial = copy.deepcopy(explorer)
                    trial.override = None if move is None else np.array([[t, chooser, move]], dtype=np.int64)
                    total += finish(copy.deepcopy(dream), trial)
                return total

            best, best_move = length(None), None
            for move in np.flatnonzero(sides[chooser]):
                tried = length(int(move))
                if tried < best:
                    best, best_move = tried, int(move)
            if best_move is not None:
                explorer.override = np.array([[t, chooser, best_move]], dtype=np.int64)
        explorer.run_until(world, t + 1)
    return alone, int(world.steps[0]), int(lower_bounds(world)[0])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=20, help="grid G_D (default 20)")
    parser.add_argument("--mazes", type=int, default=10, help="mazes (default 10)")
    parser.add_argument("--agents", type=int, default=4, help="team size (default 4)")
    parser.add_argument("--seed", type=int, default=None, help="benchmark seed of the mazes (default: evaluation set)")
    kinds = ["true", "open", "imagined"]
    parser.add_argument("--walls", nargs="+", default=kinds, choices=kinds, help="where the copies play")
    parser.add_argument("--samples", type=int, default=4, help="imagined mazes per try (default 4)")
    args = parser.parse_args(argv)
    seeds = evaluation_seeds(args.mazes, args.seed)
    for walls in args.walls:
        start = time.perf_counter()
        runs = np.array([rollout_episode(args.size, s, args.agents, walls, args.samples) for s in seeds])
        alone, rolled, bound = runs.mean(0)
        print(
            f"{walls:9s} G{args.size} k={args.agents} {args.mazes} mazes: bamax {alone:.1f} steps "
            f"({alone / bound:.3f} x LB), rollout policy {rolled:.1f} ({rolled / bound:.3f} x LB) "
            f"[{time.perf_counter() - start:.0f} s]"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Score a policy on held-out mazes, next to bamax's own methods on the very same mazes.

A *policy* here is any function ``act(observations, action_masks) -> actions`` over a
batch: ``observations`` ``(n, C, H, W)`` float32 (the ``image`` or ``ego`` observation of
:mod:`bamax.envs.observations`), ``action_masks`` ``(n, 6)`` bool, ``actions`` ``(n,)`` ints.
Every agent of the team is driven by it (parameter sharing).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from bamax.core.errors import BamaxError
from bamax.core.seeds import evaluation_seeds
from bamax.envs.observations import action_masks, observations
from bamax.maze.families import generate_maze
from bamax.maze.types import start_cells
from bamax.runner import run_method
from bamax.world.lockstep import World

Policy = Callable[[np.ndarray, np.ndarray], np.ndarray]


def held_out_seeds(n: int) -> list[int]:
    """``n`` evaluation mazes (``bamax benchmark``'s default set: never drawn in training)."""
    return evaluation_seeds(n)


def run_policy(
    act: Policy,
    rows: int,
    cols: int,
    num_agents: int,
    seeds: Sequence[int],
    max_steps: int | None = None,
    obs_type: str = "image",
) -> list[dict]:
    """The metrics of ``act`` driving every agent on the mazes (and starts) of ``seeds``."""
    if obs_type not in ("image", "ego"):
        raise BamaxError(f"run_policy shows policies the 'image' or 'ego' observation, got {obs_type!r}")
    results, agents = [], list(range(num_agents))
    for seed in seeds:
        maze = generate_maze(rows, cols, int(seed))
        world = World([maze], start_cells(rows, cols, int(seed), num_agents)[None, :], max_steps=max_steps)
        while not world.done[0]:
            views = np.stack([o["observation"] for o in observations(obs_type, world, maze, agents)])
            actions = np.asarray(act(views, action_masks(world)), dtype=np.int64)
            world.step(actions.reshape(1, num_agents))
        results.append(world.metrics(0))
    return results


def run_methods(
    methods: Sequence[str], rows: int, cols: int, num_agents: int, seeds: Sequence[int], max_steps: int | None = None
) -> dict[str, list[dict]]:
    """Each bamax method's metrics on the same mazes (one lockstep batch per method)."""
    out = {}
    for method in methods:
        world = run_method(method, rows, cols, list(seeds), num_agents, max_steps=max_steps)
        out[method] = [world.metrics(b) for b in range(len(seeds))]
    return out


def random_policy(seed: int = 0) -> Policy:
    """Uniform among open sides (the "random" line every learning curve is read against)."""
    rng = np.random.default_rng(seed)

    def act(observations: np.ndarray, masks: np.ndarray) -> np.ndarray:
        scores = rng.random(masks.shape) * masks
        return scores.argmax(-1)

    return act


def summary(metrics: list[dict]) -> dict:
    """Mean steps (capped episodes count at the cap), completion rate and episode count."""
    steps = np.array([m["steps"] for m in metrics], dtype=float)
    completed = np.array([m["completed"] for m in metrics], dtype=bool)
    return {"mean_steps": float(steps.mean()), "completed": float(completed.mean()), "episodes": len(metrics)}


BASELINES = ("nearest-frontier", "bamax")


def compare(
    name: str,
    act: Policy,
    rows: int,
    cols: int,
    num_agents: int,
    seeds: Sequence[int],
    obs_type: str = "image",
    random_seed: int = 0,
) -> dict[str, dict]:
    """:func:`summary` of ``act`` (as ``name``), random moves and :data:`BASELINES` on ``seeds``."""
    results = {
        name: summary(run_policy(act, rows, cols, num_agents, seeds, obs_type=obs_type)),
        "random": summary(run_policy(random_policy(random_seed), rows, cols, num_agents, seeds)),
    }
    for method, metrics in run_methods(BASELINES, rows, cols, num_agents, seeds).items():
        results[method] = summary(metrics)
    return results


def format_scores(results: dict[str, dict]) -> str:
    """One line per policy: mean steps and completion rate."""
    return "\n".join(
        f"{name:18s} mean steps {score['mean_steps']:6.1f}  completed {100 * score['completed']:5.1f} %"
        for name, score in results.items()
    )

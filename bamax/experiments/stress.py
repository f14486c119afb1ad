"""Stress test of the coverage guarantee (issue 5): many random episodes, every method.

A **case** is one batch: ``B`` mazes of one grid, family and shape (SPEC section 9),
``k`` agents, one method, optional random agent failures, stepped in lockstep in one
:class:`~bamax.world.World`. Each
episode of a case is checked twice, independently of the code under test:

1. **Replay**: its ``bamax-episode/1`` record passes :func:`bamax.world.episode_file.check_episode`
   (legal moves, no shared cells, coverage and counted metrics).
2. **Coverage**: every cell a surviving agent can reach in the true maze (a plain BFS
   here, not the world's) is explored, and the episode did not end on the cap.

Backtrack-assisted methods (:data:`GUARANTEED`) must pass both; the classical paper
baselines and ``bamax-no-backtrack`` (:data:`BEST_EFFORT`) promise nothing under
failures, so their capped episodes are counted, not failed (replay must still pass).

Caps: the SPEC default ``4 * cells`` for the real methods; ``10 * cells`` for the
adversarial policies and the untrained network (:data:`ADVERSARIES`), whose every
new cell may cost ``patience`` wasted turns plus the walk back (docs/guarantees.md);
``cells`` for ``bamax-no-backtrack``, which loops by design (its episodes are only
replay-checked, and a long cap would only burn network inference).

Unreliable moves (SPEC section 10): two thirds of the case groups draw a stall
probability ``P`` in ``[0.05, 0.5]`` (its own stream: the grids, mazes and failures are
those of the same seed without stalls), the rest run with ``P = 0``. A stall leaves a move
undone, so an episode takes about ``1 / (1 - P)`` times its steps: the caps above are
scaled by that factor (the guarantee is still "before the cap, every reachable cell").

Communication range (SPEC section 10): the case groups also draw a range ``R``, ``inf`` a
third of the time, else an integer ``0..6`` (its own stream again), which the methods that
decide from their own maps (``Explorer.own_maps``) play; the others play ``inf``. The caps
stay: with ``R = 0`` every agent explores on its own, but the episode ends when the union
of what they explored covers the maze, which comes no later than one agent alone would.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from bamax.maze.families import FAMILIES
from bamax.maze.shapes import SHAPES, cell_count, shape_fits
from bamax.world.lockstep import NEVER

GUARANTEED = [
    "nearest-frontier",
    "pocket",
    "minpos",
    "hungarian",
    "bamax-paper",
    "bamax",
    "pocket-assigned",
    "random-assigned",
    "bamax-untrained",
    "assisted-random",
    "assisted-worst",
    "assisted-wall",
]
BEST_EFFORT = ["dfs", "bfs", "collab-dfs", "collab-bfs", "bamax-no-backtrack"]
ADVERSARIES = {"assisted-random", "assisted-worst", "assisted-wall", "bamax-untrained", "bamax-no-backtrack"}


@dataclass(frozen=True)
class Case:
    rows: int
    cols: int
    agents: int
    method: str
    seeds: tuple
    failures: bool
    fail_seed: int
    family: str = "paper"
    shape: str = "rect"
    stall: float = 0.0
    comm_range: int | str = "inf"

    @property
    def cells(self) -> int:
        """Cells of the case's shape (the cap counts the bounding grid, as SPEC's default)."""
        return cell_count(self.shape, self.rows, self.cols)

    @property
    def cap(self) -> int:
        if self.method == "bamax-no-backtrack":  # loops by design; replay-checked only
            base = self.rows * self.cols
        else:
            base = (10 if self.method in ADVERSARIES else 4) * self.rows * self.cols
        return math.ceil(base / (1.0 - self.stall))


def available(methods) -> list[str]:
    """The methods of ``methods`` this install can run (``bamax`` needs the shipped model)."""
    out = []
    for name in methods:
        try:
            make_stress_explorer(name)
        except Exception:  # noqa: BLE001 - a missing model or torch: skip the method
            continue
        out.append(name)
    return out


def make_stress_explorer(name: str):
    """The explorer behind a stress method name (adversaries are not in the registry)."""
    from bamax.explorers import make_explorer

    if name.startswith("assisted-"):
        from bamax.explorers.assisted import adversarial_explorer

        return adversarial_explorer(name.removeprefix("assisted-"))
    if name in ("bamax-untrained", "bamax-no-backtrack"):
        import torch

        from bamax.explorers.learned import BamaxNoBacktrackExplorer, BamaxPaperExplorer
        from bamax.models.paper_network import BamaxQNetwork

        torch.manual_seed(12345)  # the untrained network: fixed random weights
        cls = BamaxPaperExplorer if name == "bamax-untrained" else BamaxNoBacktrackExplorer
        explorer = cls(network=BamaxQNetwork(), mask="none")
        explorer.name = name
        return explorer
    return make_explorer(name)


def failure_schedule(case: Case) -> np.ndarray | None:
    """``(B, k)`` fail-at steps: half the mazes get failures, each agent with p = 0.35."""
    if not case.failures:
        return None
    rng = np.random.default_rng([case.fail_seed, case.rows, case.cols, case.agents])
    b, k = len(case.seeds), case.agents
    horizon = max(2, 2 * case.cells // k)
    steps = rng.integers(1, horizon, (b, k))
    fails = (rng.random((b, k)) < 0.35) & (rng.random((b, 1)) < 0.5)
    return np.where(fails, steps, NEVER)


def reachable_cells(world, b: int) -> np.ndarray:
    """Cells a survivor of maze ``b`` can reach at the end (BFS on the true maze, failed
    agents' cells are walls) plus every explored cell."""
    n = world.num_cells
    blocked = np.zeros(n, dtype=bool)
    blocked[world.pos[b][world.failed[b]]] = True
    seen = np.zeros(n, dtype=bool)
    queue = deque(int(c) for c in world.pos[b][~world.failed[b]])
    for c in queue:
        seen[c] = True
    while queue:
        c = queue.popleft()
        for d in range(6):
            m = int(world.nbr[c, d])
            if m >= 0 and world.open_sides[b, c, d] and not seen[m] and not blocked[m]:
                seen[m] = True
                queue.append(m)
    return seen | world.explored[b]


def run_case(case: Case) -> dict:
    """Run one case; returns counts and the problems found (empty = all good)."""
    import time

    from bamax.runner import run_method
    from bamax.world.episode_file import EpisodeCheckError, check_episode, episode_record

    start = time.perf_counter()
    explorer = make_stress_explorer(case.method)
    world = run_method(
        explorer,
        case.rows,
        case.cols,
        list(case.seeds),
        case.agents,
        record=True,
        max_steps=case.cap,
        fail_at=failure_schedule(case),
        family=case.family,
        shape=case.shape,
        stall=case.stall,
        comm_range=case.comm_range,
    )
    guaranteed = case.method in GUARANTEED
    result: dict[str, Any] = {
        "method": case.method,
        "episodes": 0,
        "complete": 0,
        "unreachable": 0,
        "capped": 0,
        "failed_agents": int(world.failed.sum()),
        "stalled": int(case.stall > 0) * len(case.seeds),
        "stalls": int(world.stalls.sum()),
        "ranged": int(case.comm_range != "inf") * len(case.seeds),
        "problems": [],
        "seconds": 0.0,
    }
    for b, seed in enumerate(case.seeds):
        where = (
            f"{case.method} {case.family} {case.shape} {case.rows}x{case.cols} k={case.agents} seed={seed}"
            + (f" stall={case.stall}" if case.stall else "")
            + (f" comm_range={case.comm_range}" if case.comm_range != "inf" else "")
        )
        metrics = world.metrics(b)
        result["episodes"] += 1
        result[{"complete": "complete", "unreachable": "unreachable"}.get(metrics["end_reason"], "capped")] += 1
        try:
            check_episode(episode_record(world, b, case.method))
        except EpisodeCheckError as exc:
            result["problems"].append(f"{where}: replay: {exc}")
        if not guaranteed:
            continue
        missing = int((reachable_cells(world, b) & ~world.explored[b]).sum())
        if missing or metrics["end_reason"] == "cap":
            result["problems"].append(
                f"{where}: {metrics['end_reason']} after {metrics['steps']} steps, {missing} reachable cells unexplored"
            )
    result["seconds"] = time.perf_counter() - start
    return result


def random_cases(
    count: int, methods: list[str], seed: int = 0, batch: int = 6, stalls: bool = True, comm_ranges: bool = True
) -> list[Case]:
    """``count`` episodes' worth of cases: random grids 1x2..60x60 (square and not), a
    random family and a random shape that fits the grid (``rect`` half the time),
    k = 1..min(8, cells), every method on the same mazes, failure and stall draws
    (``stalls``: :func:`random_stall`; else none) and communication ranges (``comm_ranges``:
    :func:`random_comm_range`, for the methods that play one; else ``inf``)."""
    rng = np.random.default_rng(seed)
    cases: list[Case] = []
    group = 0
    while len(cases) * batch < count:
        rows, cols = _shape(rng)
        family, shape = random_kind(rng, rows, cols)
        k = int(rng.integers(1, min(8, cell_count(shape, rows, cols)) + 1))
        seeds = tuple(int(s) for s in rng.integers(0, 2**31, batch))
        failures = bool(rng.random() < 0.6)
        stall = random_stall(seed, group) if stalls else 0.0
        comm_range = random_comm_range(seed, group) if comm_ranges else "inf"
        for method in methods:
            reach = comm_range if plays_comm_range(method) else "inf"
            cases.append(
                Case(rows, cols, k, method, seeds, failures, seed * 100_003 + group, family, shape, stall, reach)
            )
        group += 1
    return cases


def random_stall(seed: int, group: int) -> float:
    """A case group's stall probability: 0 a third of the time, else uniform in ``[0.05, 0.5]``
    (two decimals), from its own stream so that the other draws do not change."""
    rng = np.random.default_rng([seed, group, 10])
    return 0.0 if rng.random() < 1 / 3 else round(float(rng.uniform(0.05, 0.5)), 2)


def random_comm_range(seed: int, group: int) -> int | str:
    """A case group's communication range: ``inf`` a third of the time, else ``0..6``, from
    its own stream (the grids, mazes, failures and stalls of a seed stay what they were)."""
    rng = np.random.default_rng([seed, group, 11])
    return "inf" if rng.random() < 1 / 3 else int(rng.integers(0, 7))


def plays_comm_range(method: str) -> bool:
    """Whether the stress method decides from its agents' own maps (``Explorer.own_maps``)."""
    try:
        return bool(getattr(make_stress_explorer(method), "own_maps", False))
    except Exception:  # noqa: BLE001 - a method this install cannot build plays nothing
        return False


def random_kind(rng: np.random.Generator, rows: int, cols: int) -> tuple[str, str]:
    """A uniformly drawn family; shape ``rect`` half the time, else one of the others that fits."""
    family = FAMILIES[int(rng.integers(len(FAMILIES)))]
    others = [s for s in SHAPES[1:] if shape_fits(s, rows, cols)]
    if rng.random() < 0.5 or not others:
        return family, "rect"
    return family, others[int(rng.integers(len(others)))]


def _shape(rng: np.random.Generator) -> tuple[int, int]:
    """Mostly small grids (cheap, crowded: where the corner cases are), some up to 60x60."""
    kind = rng.random()
    if kind < 0.05:
        return (1, int(rng.integers(2, 12))) if rng.random() < 0.5 else (int(rng.integers(2, 12)), 1)
    if kind < 0.1:
        return 60, 60
    top = 12 if kind < 0.75 else 61
    rows = int(rng.integers(1, top))
    cols = rows if rng.random() < 0.4 else int(rng.integers(1, top))
    if rows * cols < 2:
        cols = 2
    return rows, cols


def summarise(results: list[dict]) -> dict:
    """Per-method totals and the list of all problems."""
    table: dict[str, dict] = {}
    for r in results:
        row = table.setdefault(
            r["method"],
            {
                "episodes": 0,
                "complete": 0,
                "unreachable": 0,
                "capped": 0,
                "failed_agents": 0,
                "stalled": 0,
                "stalls": 0,
                "ranged": 0,
                "failures": 0,
                "seconds": 0.0,
            },
        )
        for key in ("episodes", "complete", "unreachable", "capped", "failed_agents", "stalled", "stalls", "ranged"):
            row[key] += r[key]
        row["seconds"] += r["seconds"]
        row["failures"] += len(r["problems"])
    problems = [p for r in results for p in r["problems"]]
    return {"methods": table, "problems": problems, "episodes": sum(r["episodes"] for r in results)}

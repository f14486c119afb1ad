"""Compiled episodes of the frontier explorers (nearest-frontier, pocket, minpos, hungarian) equal step-by-step play."""

from __future__ import annotations

import numpy as np
import pytest

from bamax.core.rng import method_keys
from bamax.explorers import make_explorer
from bamax.explorers.assisted import AssistedExplorer, adversarial_explorer, first_unexplored_policy
from bamax.explorers.frontier import HungarianExplorer, MinPosExplorer, NearestFrontierExplorer
from bamax.explorers.pocket import PocketExplorer, pocket_policy
from bamax.runner import run_method, run_world
from bamax.search import frontier, hungarian
from bamax.search.astar import path_step
from bamax.world import World

METHODS = ["nearest-frontier", "pocket", "minpos", "hungarian"]
SEEDS = list(range(1000, 1012))
FAILURES = np.array([[0, 10**9, 10**9, 5], [3, 3, 40, 10**9], [10**9] * 4, [7, 1, 2, 60]] * 3)


def short_stall(cls, limit: int):
    """``cls`` with a convoy after ``limit`` steps without a new cell, so the convoy runs often
    (with the default limit it hardly ever does on small mazes)."""

    class ShortStall(cls):
        def reset(self, world, keys):
            super().reset(world, keys)
            self.convoy.limit = limit

    return ShortStall()


def assert_same_play(make, rows, cols, k, **options):
    """``run_until`` leaves the world as ``act`` / ``World.step`` one step at a time; returns both explorers."""
    compiled_explorer, stepwise_explorer = make(), make()
    assert compiled_explorer.compiled_episodes
    compiled = run_method(compiled_explorer, rows, cols, SEEDS, k, record=True, **options)
    world = World.from_seeds(rows, cols, SEEDS, k, record=True, **options)
    keys = method_keys(0, np.array(SEEDS), stepwise_explorer.name)
    stepwise = run_world(world, stepwise_explorer, keys, on_step=lambda w: None)
    assert compiled.t == stepwise.t
    for b in range(len(SEEDS)):
        assert compiled.metrics(b) == stepwise.metrics(b)
        assert compiled.positions(b) == stepwise.positions(b)
    if hasattr(stepwise_explorer, "idle"):
        np.testing.assert_array_equal(compiled_explorer.idle, stepwise_explorer.idle)
    assert compiled_explorer.convoy.convoy_steps == stepwise_explorer.convoy.convoy_steps
    return compiled_explorer, compiled


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(
    "options",
    [
        {},
        {"max_steps": 23},
        {"fail_at": FAILURES},
        {"family": "rooms", "shape": "ring"},
        {"family": "braid", "shape": "blob", "fail_at": FAILURES},
    ],
)
def test_compiled_episodes_equal_step_by_step_play(method, options):
    """Metrics, trajectories, caps, failures mid-episode (between compiled stretches), a shape, a family."""
    _, world = assert_same_play(lambda: make_explorer(method), 9, 8, 4, **options)
    if "fail_at" in options:
        assert world.failed.any()
    if "max_steps" in options:
        assert (world.end_reason == 3).any()  # some maze hit the cap


@pytest.mark.parametrize("cls", [NearestFrontierExplorer, PocketExplorer, MinPosExplorer, HungarianExplorer])
@pytest.mark.parametrize("limit", [0, 2])
@pytest.mark.parametrize("options", [{}, {"fail_at": FAILURES}])
def test_convoys_in_compiled_episodes_equal_step_by_step_play(cls, limit, options):
    """The convoy rule (path planning, re-planning after a failure, the moves along the path)."""
    explorer, _ = assert_same_play(lambda: short_stall(cls, limit), 10, 10, 4, **options)
    assert explorer.convoy.convoy_steps > 0


def test_one_agent_and_eight_agents_and_the_one_step_pocket_rule():
    assert_same_play(lambda: make_explorer("nearest-frontier"), 7, 9, 1, family="open", shape="hexagon")
    assert_same_play(lambda: make_explorer("pocket"), 7, 9, 8, family="perfect")
    assert_same_play(lambda: make_explorer("minpos"), 7, 9, 8, family="braid", shape="hexagon")
    assert_same_play(lambda: make_explorer("hungarian"), 7, 9, 1, family="open", shape="hexagon")
    assert_same_play(lambda: make_explorer("hungarian"), 7, 9, 8, family="braid", shape="hexagon")
    assert_same_play(lambda: PocketExplorer(lookahead=False), 9, 8, 4)


@pytest.mark.parametrize("fail_at", [None, np.array([[10**9, 30, 10**9, 10**9], [5, 10**9, 10**9, 80]] * 2)])
def test_hungarian_maze_step_after_step_gives_the_step_by_step_targets(fail_at):
    """The compiled targets with their memory kept from step to step of each maze (as in an
    episode; forgotten when an agent fails) equal ``HungarianExplorer.targets`` at every step,
    through refreshes of the lower bounds, re-searches and the last frontier cells; the first
    moves it decides without A* are A*'s."""
    world = World.from_seeds(24, 24, [5, 6, 7, 8], 4, fail_at=fail_at)
    explorer = HungarianExplorer()
    explorer.reset(world, method_keys(0, np.array([5, 6, 7, 8]), explorer.name))
    scratch = [hungarian.hungarian_scratch(world.num_cells, 4) for _ in range(world.num_mazes)]
    failed = world.failed.copy()
    refreshed = endgame = decided = undecided = 0
    while not world.done.all():
        blocked = np.zeros((world.num_mazes, world.num_cells), dtype=bool)
        b_failed, i_failed = np.nonzero(world.failed)
        blocked[b_failed, world.pos[b_failed, i_failed]] = True
        want = np.where(world.active, explorer.targets(world, blocked), -1)
        astar = path_step(world, want, blocked=blocked)
        for b in np.flatnonzero(~world.done):
            memory = scratch[b][5:10]
            if (world.failed[b] != failed[b]).any():
                hungarian.hungarian_forget(*memory)
            work = memory[2][frontier.WORK]
            got, first = np.empty(4, dtype=np.int64), np.empty(4, dtype=np.int64)
            hungarian.hungarian_maze(
                world.nbr,
                world.open_sides[b],
                world.explored[b],
                world.explored_count[b],
                world.pos[b],
                world.active[b],
                blocked[b],
                *scratch[b],
                got,
                first,
            )
            np.testing.assert_array_equal(got[world.active[b]], want[b][world.active[b]])
            forced = first >= 0
            np.testing.assert_array_equal(first[forced], astar[b][forced])
            decided += forced.sum()
            undecided += (first == hungarian.UNDECIDED).sum()
            refreshed += memory[2][frontier.WORK] < work
            endgame += 0 < memory[2][frontier.FRONTIER] < world.active[b].sum()
        failed = world.failed.copy()
        info = world.step(explorer.act(world))
        explorer.update(world, info)
    assert refreshed > 0 and endgame > 0 and decided > 0 and undecided > 0
    if fail_at is not None:
        assert world.failed.any()


@pytest.mark.parametrize(
    "make",
    [
        lambda: NearestFrontierExplorer(patience=3),
        lambda: NearestFrontierExplorer(stall_limit=5),
        lambda: NearestFrontierExplorer(assistance="assigned"),
        lambda: NearestFrontierExplorer(claims=True),
        lambda: adversarial_explorer("random"),
        lambda: AssistedExplorer(lambda world, deciding: np.zeros(deciding.shape, dtype=np.int64)),
        lambda: AssistedExplorer(pocket_policy(), assistance="assigned", claims=True, patience=3),
    ],
)
def test_other_configurations_keep_the_python_path(make):
    explorer = make()
    assert not explorer.compiled_episodes
    if hasattr(explorer, "run_until"):
        with pytest.raises(TypeError):
            explorer.run_until(World.from_seeds(5, 5, [1], 2), 3)


def test_the_compiled_configurations():
    assert make_explorer("nearest-frontier").compiled_episodes
    assert make_explorer("pocket").compiled_episodes
    assert make_explorer("minpos").compiled_episodes
    assert make_explorer("hungarian").compiled_episodes
    assert AssistedExplorer(first_unexplored_policy()).compiled_episodes
    for name in ("bamax", "pocket-assigned", "random-assigned"):  # tests/test_assigned_episodes.py
        assert make_explorer(name).compiled_episodes

"""The assisted explorer's guarantee: any policy, deadlocks, failures (issue 5, items 1-2)."""

from __future__ import annotations

import numpy as np
import pytest

from bamax.explorers.assisted import POLICIES, AssistedExplorer, ConvoyRule, adversarial_explorer
from bamax.maze import Maze, generate_maze
from bamax.runner import run_method
from bamax.search.bfs import nearest_unexplored_path
from bamax.world import World
from bamax.world.lockstep import NEVER

SEEDS = list(range(300, 312))
SHAPES = [((1, 2), 1), ((2, 3), 6), ((4, 4), 8), ((3, 11), 4), ((9, 7), 2)]


@pytest.mark.parametrize("kind", sorted(POLICIES))
@pytest.mark.parametrize("shape,k", SHAPES)
def test_any_policy_covers_every_cell(kind, shape, k):
    rows, cols = shape
    world = run_method(adversarial_explorer(kind), rows, cols, SEEDS, k, max_steps=10 * rows * cols)
    assert world.completed.all(), world.steps


@pytest.mark.parametrize("kind", sorted(POLICIES))
def test_convoy_mode_alone_explores_everything_within_the_bound(kind):
    """stall_limit=0: every step is a convoy step; each one must make the front advance."""
    rows, cols, k = 6, 8, 5
    n = rows * cols
    world = run_method(adversarial_explorer(kind, stall_limit=0), rows, cols, SEEDS, k, max_steps=n * n)
    assert world.completed.all()
    # between two new cells a convoy costs at most N - 1 steps
    for b in range(len(SEEDS)):
        coverage = np.array(world.metrics(b)["coverage"])
        gaps = np.diff(np.flatnonzero(np.diff(coverage) > 0))
        assert gaps.size == 0 or gaps.max() <= n - 1


@pytest.mark.parametrize("patience", [1, 2, 5])
def test_a_wall_policy_is_overridden_after_patience_turns(patience):
    """1x2 grid, one agent: it bumps the wall ``patience`` times, then the planner moves it."""
    world = run_method(adversarial_explorer("wall", patience=patience), 1, 2, [0, 1, 2], 1)
    assert world.completed.all()
    assert (world.steps == patience + 1).all()
    assert (world.collisions.sum(1) == patience).all()


def test_a_policy_that_always_explores_is_never_overridden():
    """nearest-frontier's rule chooses open unexplored sides only: no idle turns ever."""
    explorer = adversarial_explorer("first-unexplored")
    run_method(explorer, 12, 12, SEEDS, 4)
    assert (explorer.idle == 0).all()


def corridor_maze(cols: int) -> Maze:
    """A 1 x cols corridor: every cell open east and west only (the single-file case)."""
    walls = np.full((1, cols), 63, dtype=np.uint8)
    walls[0, :-1] &= ~np.uint8(1)  # east open
    walls[0, 1:] &= ~np.uint8(8)  # west open
    return Maze(1, cols, walls, seed=0)


def test_face_to_face_in_a_corridor_and_parked_agents_are_resolved():
    """Agents pushed into one corridor from both ends by a policy that always walks back."""
    maze = corridor_maze(9)
    starts = np.array([[0, 1, 7, 8]])
    world = World([maze], starts, max_steps=400)
    explorer = adversarial_explorer("worst")
    from bamax.runner import run_world

    run_world(world, explorer, np.array([5], dtype=np.uint64))
    assert world.completed.all()


def test_convoy_path_ends_at_the_nearest_unexplored_cell_and_avoids_blocked_cells():
    world = World.from_seeds(7, 7, [5], 2)
    for _ in range(6):
        world.step(np.array([[0, 3]]))
    path = nearest_unexplored_path(world, 0, 0)
    assert world.explored[0, path[:-1]].all() and not world.explored[0, path[-1]]
    assert path[0] == world.pos[0, 0]
    for a, b in zip(path[:-1], path[1:]):
        d = int(np.flatnonzero(world.nbr[a] == b)[0])
        assert world.open_sides[0, a, d]
    blocked = np.zeros(world.num_cells, dtype=bool)
    blocked[path[1:]] = True
    other = nearest_unexplored_path(world, 0, 0, blocked)
    assert not np.isin(other[1:], path[1:]).any()


@pytest.mark.parametrize("method", ["nearest-frontier", "minpos", "hungarian"])
def test_frontier_methods_carry_the_convoy_rule(method):
    from bamax.explorers import make_explorer

    explorer = make_explorer(method)
    explorer.reset(World.from_seeds(4, 4, [1], 2), np.array([1], dtype=np.uint64))
    assert isinstance(explorer.convoy, ConvoyRule)
    world = run_method(method, 5, 6, SEEDS, 7, max_steps=4 * 30)
    assert world.completed.all()


def cut_maze() -> tuple[Maze, np.ndarray]:
    """A corridor where agent 0 stands between the others and the east end."""
    return corridor_maze(8), np.array([[3, 1]])


@pytest.mark.parametrize("method", ["nearest-frontier", "minpos", "hungarian", "assisted-random"])
def test_a_failed_agent_cutting_the_maze_ends_the_episode_as_unreachable(method):
    maze, starts = cut_maze()
    world = World([maze], starts, max_steps=1000, fail_at=np.array([[1, NEVER]]))
    from bamax.explorers import make_explorer
    from bamax.runner import run_world

    explorer = adversarial_explorer("random") if method == "assisted-random" else make_explorer(method)
    run_world(world, explorer, np.array([3], dtype=np.uint64))
    m = world.metrics(0)
    assert m["end_reason"] == "unreachable" and not m["completed"]
    assert m["unreachable_cells"] == 4  # cells 4..7 lie behind the failed agent on cell 3
    assert m["steps"] < 50
    assert world.explored[0, :3].all()


@pytest.mark.parametrize("kind", ["random", "first-unexplored"])
def test_random_failures_end_complete_or_unreachable_never_capped(kind):
    rng = np.random.default_rng(7)
    rows, cols, k = 8, 9, 6
    n = rows * cols
    fail_at = np.where(rng.random((len(SEEDS), k)) < 0.4, rng.integers(1, n, (len(SEEDS), k)), NEVER)
    world = run_method(adversarial_explorer(kind), rows, cols, SEEDS, k, fail_at=fail_at, max_steps=10 * n)
    reasons = {world.metrics(b)["end_reason"] for b in range(len(SEEDS))}
    assert reasons <= {"complete", "unreachable"}
    assert (world.explored | ~world.reachable).all()


def test_patience_must_be_positive():
    with pytest.raises(ValueError):
        AssistedExplorer(patience=0)


def test_a_maze_alone_equals_the_batch_for_an_adversary():
    batch = run_method(adversarial_explorer("random"), 9, 9, SEEDS, 3)
    alone = run_method(adversarial_explorer("random"), 9, 9, [SEEDS[4]], 3)
    assert alone.metrics(0) == batch.metrics(4)
    assert generate_maze(9, 9, SEEDS[4]) == batch.mazes[4]

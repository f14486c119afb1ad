"""The fast minpos / hungarian target choices against brute-force references.

Worlds are driven through real episodes (with and without failed agents); at every
step the explorer's targets are compared with a full computation over every frontier
cell and every agent's full known-graph distances.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from bamax.core.rng import method_keys, tie_keys
from bamax.explorers import make_explorer
from bamax.search import bfs
from bamax.world import World

CASES = [((5, 5), 3, None), ((8, 9), 4, None), ((10, 10), 4, 25), ((7, 12), 6, 15), ((6, 6), 2, None)]
SEEDS = [41, 42, 43]


def _blocked(world: World) -> np.ndarray:
    blocked = np.zeros((world.num_mazes, world.num_cells), dtype=bool)
    b, i = np.nonzero(world.failed)
    blocked[b, world.pos[b, i]] = True
    return blocked


def _full_distances(world: World, blocked: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    frontier = bfs.frontier_mask(world) & ~blocked
    sources = np.where(world.active, world.pos, -1)
    return bfs.known_distances_batch(world, sources, blocked=blocked), frontier


def minpos_reference(world: World, keys: np.ndarray, blocked: np.ndarray, scores=None) -> np.ndarray:
    """MinPos by its definition: every frontier cell, every agent's full distances. ``scores``
    (a list), if given, gets ``(agents ahead, distance, farthest frontier distance)`` of each
    active agent's best cell."""
    dist, frontier = _full_distances(world, blocked)
    k, n = world.num_agents, world.num_cells
    draws = tie_keys(keys, world.t, (k, n))
    out = np.full((world.num_mazes, k), -1)
    for b in range(world.num_mazes):
        for i in np.flatnonzero(world.active[b]):
            best = None
            for f in np.flatnonzero(frontier[b]):
                di = dist[b, i, f]
                if di < 0:
                    continue
                ahead = sum(
                    1
                    for j in range(k)
                    if j != i and dist[b, j, f] >= 0 and (dist[b, j, f] < di or (dist[b, j, f] == di and j < i))
                )
                score = (ahead, di, -int(draws[b, i, f]), f)
                best = score if best is None or score < best else best
            out[b, i] = -1 if best is None else best[3]
            if scores is not None and best is not None:
                scores.append((best[0], best[1], dist[b, i][frontier[b]].max()))
    return out


def optimal_assignment_cost(world: World, b: int, blocked: np.ndarray) -> int:
    """Minimum total distance of a matching of the active agents to all reachable frontier cells."""
    dist, frontier = _full_distances(world, blocked)
    agents = np.flatnonzero(world.active[b])
    cells = np.flatnonzero(frontier[b])
    cost = dist[b][agents][:, cells].astype(np.int64)
    cells = cells[(cost >= 0).any(0)]
    cost = dist[b][agents][:, cells].astype(np.int64)
    cost[cost < 0] = 1 << 30
    rows, cols = linear_sum_assignment(cost)
    return int(cost[rows, cols].sum())


def _episode(method, shape, k, fail_step, seeds=SEEDS):
    """Yield (world, explorer, blocked) at every step of an episode of ``method``."""
    rows, cols = shape
    fail_at = None
    if fail_step is not None:
        fail_at = np.full((len(seeds), k), np.iinfo(np.int64).max)
        fail_at[:, k - 1] = fail_step
    world = World.from_seeds(rows, cols, seeds, k, fail_at=fail_at)
    explorer = make_explorer(method)
    explorer.reset(world, method_keys(0, np.array(seeds), method))
    while not world.done.all():
        yield world, explorer, _blocked(world)
        explorer.update(world, world.step(explorer.act(world)))


@pytest.mark.parametrize("shape,k,fail_step", CASES)
def test_minpos_targets_equal_the_brute_force_definition(shape, k, fail_step):
    checked = 0
    for world, explorer, blocked in _episode("minpos", shape, k, fail_step):
        got = np.where(world.active, explorer.targets(world, blocked), -1)
        np.testing.assert_array_equal(got, minpos_reference(world, explorer.keys, blocked))
        checked += 1
    assert checked > 5


def test_minpos_targets_equal_the_definition_when_agents_are_ahead_everywhere():
    """The searches' early stops (every frontier cell scored; every farther one with as many
    agents ahead as the best) are exercised: late in episodes on larger mazes, agents with
    someone ahead at every frontier cell, and frontier cells farther than their best."""
    stops_possible = 0
    for world, explorer, blocked in _episode("minpos", (16, 16), 4, None, seeds=[5, 6, 7]):
        if world.explored_count.min() < 0.8 * world.num_cells:
            continue
        scores = []
        got = np.where(world.active, explorer.targets(world, blocked), -1)
        np.testing.assert_array_equal(got, minpos_reference(world, explorer.keys, blocked, scores))
        stops_possible += sum(ahead > 0 and farthest > distance for ahead, distance, farthest in scores)
    assert stops_possible > 20


@pytest.mark.parametrize("shape,k,fail_step", CASES)
def test_hungarian_matching_is_optimal_and_sends_agents_to_distinct_cells(shape, k, fail_step):
    distinct_checked = 0
    for world, explorer, blocked in _episode("hungarian", shape, k, fail_step):
        target = explorer.targets(world, blocked)
        dist, frontier = _full_distances(world, blocked)
        for b in np.flatnonzero(~world.done):
            agents = np.flatnonzero(world.active[b])
            reachable = np.flatnonzero(frontier[b] & (dist[b][agents] >= 0).any(0))
            if reachable.size == 0:
                continue
            cells = target[b, agents]
            assert frontier[b, cells].all()
            if reachable.size >= agents.size and (dist[b][agents][:, reachable] >= 0).all():
                assert len(set(cells.tolist())) == agents.size  # never two agents on one cell
                total = int(dist[b, agents, cells].sum())
                assert total == optimal_assignment_cost(world, b, blocked)
                distinct_checked += 1
    assert distinct_checked > 5


@pytest.mark.parametrize("method", ["minpos", "hungarian"])
def test_targets_are_deterministic_and_do_not_change_the_world(method):
    for world, explorer, blocked in _episode(method, (9, 9), 4, None):
        before = (world.pos.copy(), world.explored.copy())
        first = explorer.targets(world, blocked)
        np.testing.assert_array_equal(first, explorer.targets(world, blocked))
        np.testing.assert_array_equal(before[0], world.pos)
        np.testing.assert_array_equal(before[1], world.explored)

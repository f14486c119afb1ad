"""The layered lower bound: equals a brute-force networkx computation, never exceeds any method."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest

from bamax.core.errors import BamaxError
from bamax.experiments.lower_bound import layered_bound, lower_bound, lower_bounds
from bamax.explorers import make_explorer
from bamax.maze import generate_maze, start_cells
from bamax.maze.hexgrid import neighbour_table
from bamax.runner import run_method
from bamax.world import World

CANDIDATE_METHODS = [
    "random",
    "dfs",
    "bfs",
    "collab-dfs",
    "collab-bfs",
    "nearest-frontier",
    "minpos",
    "hungarian",
    "bamax",
]


def installed(names):
    found = []
    for name in names:
        try:
            make_explorer(name)
        except BamaxError:
            continue
        found.append(name)
    return found


def brute_force_bound(maze, starts) -> int:
    """The bound straight from its definition, with networkx distances."""
    nbr = neighbour_table(maze.rows, maze.cols)
    graph = nx.Graph()
    graph.add_nodes_from(range(maze.num_cells))
    for cell in range(maze.num_cells):
        for d in range(6):
            if maze.open_sides[cell, d]:
                graph.add_edge(cell, int(nbr[cell, d]))
    dist = nx.multi_source_dijkstra_path_length(graph, set(int(s) for s in starts))
    k = len(starts)
    best = 0
    for r in range(maze.num_cells):
        far = sum(1 for c in range(maze.num_cells) if dist[c] > r)
        if far == 0:
            break
        best = max(best, r + math.ceil(far / k))
    return best


@pytest.mark.parametrize("rows,cols,k", [(1, 2, 1), (1, 9, 2), (3, 7, 3), (5, 5, 4), (6, 4, 1), (8, 8, 4), (7, 9, 8)])
def test_equals_brute_force(rows, cols, k):
    for seed in range(6):
        maze = generate_maze(rows, cols, seed)
        starts = start_cells(rows, cols, seed, k)
        assert lower_bound(maze, starts) == brute_force_bound(maze, starts)


def test_layered_bound_of_any_distances_follows_its_definition():
    # Missing cells (-1) do not count; gaps in the distances and one agent per cell too.
    rng = np.random.default_rng(5)
    for _ in range(300):
        dist = rng.integers(-1, int(rng.integers(1, 40)), size=int(rng.integers(1, 120)))
        k = int(rng.integers(1, 12))
        cells = dist[dist >= 0]
        expected = max((r + math.ceil((cells > r).sum() / k) for r in range(cells.max(initial=0))), default=0)
        assert layered_bound(dist, k) == expected


def test_equals_brute_force_for_clustered_starts():
    # Starts packed into one corner make the distance layers (not the cell count) decide.
    maze = generate_maze(9, 9, 3)
    for starts in ([0, 1, 2, 3], [0, 9, 1], [40]):
        assert lower_bound(maze, starts) == brute_force_bound(maze, starts)


def test_corridor_bound_is_the_walk_to_its_far_end():
    # A 1x12 maze is a corridor; four agents on cells 0..3 need 8 steps to reach cell 11,
    # far more than the counting bound ceil(8 / 4) = 2.
    maze = generate_maze(1, 12, 0)
    assert lower_bound(maze, [0, 1, 2, 3]) == 8
    assert lower_bound(maze, [4, 5, 6, 7]) == 4  # cells 0 and 11 are 4 away


def test_starts_on_every_cell_need_no_step():
    maze = generate_maze(2, 3, 1)
    assert lower_bound(maze, list(range(6))) == 0


def test_batched_bounds_equal_single_ones():
    world = World.from_seeds(7, 6, [11, 12, 13, 14], 3)
    single = [lower_bound(world.mazes[b], world.starts[b]) for b in range(4)]
    assert lower_bounds(world).tolist() == single


@pytest.mark.parametrize("size", [5, 8])
def test_never_exceeds_any_methods_steps(size):
    seeds = list(range(100, 108))
    for method in installed(CANDIDATE_METHODS):
        for k in (1, 4):
            world = run_method(method, size, size, seeds, k)
            bounds = lower_bounds(world)
            steps = np.array([world.metrics(b)["steps"] for b in range(len(seeds))])
            assert (bounds <= steps).all(), (method, k, bounds, steps)
            assert (bounds > 0).all()

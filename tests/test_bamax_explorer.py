"""pocket rule, coordinated assistance, claims and the egocentric views of ``bamax``."""

from itertools import permutations

import networkx as nx
import numpy as np
import pytest

from bamax.explorers import make_explorer
from bamax.explorers.assisted import RESERVED_COST, AssistedExplorer, assigned_targets, claimed_choices
from bamax.explorers.pocket import pocket_policy
from bamax.features.moves import (
    NOTHING_AHEAD,
    NUM_FEATURES,
    lookahead_values,
    move_features,
    patch_offsets,
    patch_table,
    pocket_counts,
)
from bamax.maze.hexgrid import cube_coords
from bamax.runner import run_method
from bamax.world import World


def _mid_episode(size=8, seeds=range(6), agents=3, steps=6, method="nearest-frontier"):
    """Worlds part-way through an episode (explored regions with frontiers)."""
    world = World.from_seeds(size, size, list(seeds), agents)
    explorer = make_explorer(method)
    explorer.reset(world, np.arange(len(seeds), dtype=np.uint64))
    for _ in range(steps):
        world.step(explorer.act(world))
    return world


def test_pocket_counts_and_lookahead_match_a_direct_count():
    world = _mid_episode()
    counts, ahead = pocket_counts(world), lookahead_values(world)
    nbr = world.nbr
    for b in range(world.num_mazes):
        unexplored = lambda c: c >= 0 and not world.explored[b, c]  # noqa: E731, B023 (used in this iteration)
        for i in range(world.num_agents):
            for d in range(6):
                c = nbr[world.pos[b, i], d]
                if c < 0:
                    assert counts[b, i, d] == 0
                    continue
                assert counts[b, i, d] == sum(unexplored(x) for x in nbr[c])
                values = [sum(unexplored(y) and y != c for y in nbr[x]) for x in nbr[c] if unexplored(x)]
                assert ahead[b, i, d] == (min(values) if values else NOTHING_AHEAD)


def test_pocket_policy_takes_the_fewest_unexplored_cells_around():
    world = _mid_episode(steps=3)
    deciding = world.active & world.open_unexplored_sides().any(-1)
    policy = pocket_policy()
    policy.reset(world, np.arange(world.num_mazes, dtype=np.uint64))
    moves = policy(world, deciding)
    counts = pocket_counts(world)
    options = world.open_unexplored_sides()
    for b, i in zip(*np.nonzero(deciding)):
        assert options[b, i, moves[b, i]]
        assert counts[b, i, moves[b, i]] == counts[b, i][options[b, i]].min()


def _known_graph(world, b):
    graph = nx.Graph()
    for c in np.flatnonzero(world.explored[b]):
        for d in np.flatnonzero(world.open_sides[b, c]):
            graph.add_edge(int(c), int(world.nbr[c, d]))
    return graph


def test_assigned_targets_are_a_minimum_cost_matching():
    """Brute force over every frontier cell, with networkx distances, agrees on the cost."""
    for seed in range(3):
        world = _mid_episode(seeds=range(seed * 5, seed * 5 + 5), agents=3, steps=4 + seed)
        assisted = world.active.copy()
        assisted[:, 0] = False  # agent 0 decides, the others are assisted
        deciding = world.active & ~assisted & world.open_unexplored_sides().any(-1)
        target = assigned_targets(world, assisted, deciding)
        for b in range(world.num_mazes):
            graph = _known_graph(world, b)
            frontier = [c for c in graph if not world.explored[b, c]]
            reserved = (
                {int(world.nbr[world.pos[b, 0], d]) for d in np.flatnonzero(world.open_unexplored_sides()[b, 0])}
                if deciding[b, 0]
                else set()
            )
            agents = [i for i in range(world.num_agents) if assisted[b, i]]
            dist = {i: nx.single_source_shortest_path_length(graph, int(world.pos[b, i])) for i in agents}
            cost = lambda i, f: dist[i].get(f, 1 << 30) + RESERVED_COST * (f in reserved)  # noqa: E731, B023
            best = min(sum(cost(i, f) for i, f in zip(agents, combo)) for combo in permutations(frontier, len(agents)))
            got = [int(target[b, i]) for i in agents]
            assert len(set(got)) == len(got)
            assert sum(cost(i, f) for i, f in zip(agents, got)) == best


def test_claims_never_send_two_agents_into_one_cell():
    world = _mid_episode(size=6, seeds=range(20), agents=4, steps=2)
    deciding = world.active & world.open_unexplored_sides().any(-1)
    scores = np.zeros(deciding.shape + (6,))  # every agent prefers the same order
    actions, still = claimed_choices(world, scores, deciding)
    for b in range(world.num_mazes):
        cells = [world.nbr[world.pos[b, i], actions[b, i]] for i in np.flatnonzero(still[b])]
        assert len(cells) == len(set(cells))
        assert (actions[b][~still[b]] == -1).all()


def test_patch_table_lists_the_cells_within_the_radius():
    rows, cols = 9, 11
    table, cube = patch_table(rows, cols, 3), cube_coords(rows, cols)
    assert table.shape == (rows * cols, 37) and len(patch_offsets(3)) == 37
    for c in (0, 4 * cols + 5, rows * cols - 1):
        near = {int(x) for x in np.flatnonzero(np.abs(cube - cube[c]).max(1) <= 3)}
        assert {int(x) for x in table[c] if x >= 0} == near


def test_move_features_against_a_direct_computation():
    world = _mid_episode(size=10, seeds=range(4), agents=4, steps=5)
    which = world.active
    features = move_features(world, which)
    assert features.shape == (int(which.sum()), 6, NUM_FEATURES)
    cube = cube_coords(world.rows, world.cols)
    hexd = lambda a, b: int(np.abs(cube[a] - cube[b]).max())  # noqa: E731
    for row, (b, i) in enumerate(zip(*np.nonzero(which))):
        others = [int(world.pos[b, j]) for j in range(world.num_agents) if j != i]
        for d in range(6):
            c = int(world.nbr[world.pos[b, i], d])
            if c < 0:
                continue
            f = features[row, d]
            assert f[2] == pytest.approx(min(1.0, min(hexd(c, o) for o in others) / 10))
            assert f[4] == sum(hexd(c, o) <= 2 for o in others) and f[5] == sum(hexd(c, o) <= 3 for o in others)
            unexplored3 = sum(1 for x in range(world.num_cells) if hexd(c, x) <= 3 and not world.explored[b, x])
            assert f[7] == pytest.approx(unexplored3 / 36)
            earlier = [int(world.pos[b, j]) for j in range(i)]
            assert f[9] == any(hexd(c, o) == 1 for o in earlier)


@pytest.mark.parametrize("method", ["pocket", "pocket-assigned", "random-assigned"])
def test_rule_explorers_complete(method):
    world = run_method(method, 12, 12, range(8), 4)
    assert world.completed.all()


def test_claims_need_scores():
    with pytest.raises(ValueError):
        AssistedExplorer(lambda world, deciding: deciding * 0, claims=True)

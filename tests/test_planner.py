"""The planner against networkx as an oracle on random known graphs."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from bamax.core.rng import method_keys, tie_draw
from bamax.explorers.random import RandomExplorer
from bamax.search import astar, bfs
from bamax.world import World

SHAPES = [(1, 2), (2, 3), (5, 5), (7, 4), (10, 10), (12, 17)]


def known_digraph(world: World, b: int, known: np.ndarray, blocked=None) -> nx.DiGraph:
    """Directed known graph: an edge leaves every known cell through each of its open sides."""
    g = nx.DiGraph()
    g.add_nodes_from(range(world.num_cells))
    for c in np.flatnonzero(known):
        for d in range(6):
            n = int(world.nbr[c, d])
            if world.open_sides[b, c, d] and (blocked is None or not blocked[n]):
                g.add_edge(int(c), n)
    if blocked is not None:
        g.remove_nodes_from(np.flatnonzero(blocked).tolist())
    return g


def random_world(rng: np.random.Generator, walk: bool) -> World:
    """A world part-explored either by a random walk or by a random (disconnected) map."""
    rows, cols = SHAPES[rng.integers(len(SHAPES))]
    k = int(rng.integers(1, min(4, rows * cols - 1) + 1))
    seeds = rng.integers(0, 10**6, size=3).tolist()
    world = World.from_seeds(rows, cols, seeds, k)
    if walk:
        explorer = RandomExplorer()
        explorer.reset(world, method_keys(0, np.array(seeds), "random"))
        for _ in range(int(rng.integers(0, 3 * rows * cols))):
            if world.done.all():
                break
            world.step(explorer.act(world))
    else:
        world.explored |= rng.random(world.explored.shape) < rng.random()
        world.visited |= rng.random(world.visited.shape) < 0.5
        world.visited[np.arange(world.num_mazes)[:, None], np.arange(k), world.pos] = True
    return world


def nearest_unknown_distance(g: nx.DiGraph, source: int, known: np.ndarray) -> float:
    lengths = nx.single_source_shortest_path_length(g, source)
    return min((d for c, d in lengths.items() if not known[c]), default=np.inf)


def check_nearest_step(world, b, i, step, known, blocked=None):
    g = known_digraph(world, b, known, blocked)
    src = int(world.pos[b, i])
    best = nearest_unknown_distance(g, src, known)
    if np.isinf(best):
        assert step == bfs.STAY
        return
    assert 0 <= step < 6 and world.open_sides[b, src, step]
    first = int(world.nbr[src, step])
    assert blocked is None or not blocked[first]
    rest = 0 if not known[first] else nearest_unknown_distance(g, first, known)
    assert rest == best - 1, "the first move must lie on a shortest path to the nearest frontier"


@pytest.mark.parametrize("walk", [True, False])
def test_nearest_unexplored_step_matches_networkx(walk):
    rng = np.random.default_rng(11 if walk else 12)
    for _ in range(25):
        world = random_world(rng, walk)
        b_count, k = world.pos.shape
        which = rng.random((b_count, k)) < 0.8
        keys = np.arange(b_count, dtype=np.uint64) if rng.random() < 0.5 else None
        steps = bfs.nearest_unexplored_step(world, which, keys=keys)
        for b in range(b_count):
            for i in range(k):
                if not which[b, i]:
                    assert steps[b, i] == bfs.STAY
                else:
                    check_nearest_step(world, b, i, steps[b, i], world.explored[b])


def test_private_and_blocked_variants_match_networkx():
    rng = np.random.default_rng(5)
    for _ in range(20):
        world = random_world(rng, walk=bool(rng.integers(2)))
        b_count, k = world.pos.shape
        blocked = rng.random((b_count, world.num_cells)) < 0.15
        blocked[np.arange(b_count)[:, None], world.pos] = False
        which = np.ones((b_count, k), bool)
        private = bfs.nearest_unexplored_step(world, which, private=True)
        avoiding = bfs.nearest_unexplored_step(world, which, blocked=blocked)
        for b in range(b_count):
            for i in range(k):
                check_nearest_step(world, b, i, private[b, i], world.visited[b, i])
                check_nearest_step(world, b, i, avoiding[b, i], world.explored[b], blocked[b])


def test_path_step_is_a_shortest_path_first_move():
    rng = np.random.default_rng(7)
    for _ in range(25):
        world = random_world(rng, walk=bool(rng.integers(2)))
        b_count, k = world.pos.shape
        target = rng.integers(-1, world.num_cells, size=(b_count, k))
        steps = astar.path_step(world, target)
        for b in range(b_count):
            g = known_digraph(world, b, world.explored[b])
            for i in range(k):
                src, dst = int(world.pos[b, i]), int(target[b, i])
                reachable = dst >= 0 and nx.has_path(g, src, dst)
                if dst < 0 or dst == src or not reachable:
                    assert steps[b, i] == bfs.STAY
                    continue
                first = int(world.nbr[src, steps[b, i]])
                assert world.open_sides[b, src, steps[b, i]]
                expected = nx.shortest_path_length(g, src, dst)
                assert expected == 1 + (0 if first == dst else nx.shortest_path_length(g, first, dst))


def test_known_distances_match_networkx():
    rng = np.random.default_rng(3)
    for _ in range(20):
        world = random_world(rng, walk=bool(rng.integers(2)))
        sources = world.pos
        batch = bfs.known_distances_batch(world, sources)
        for b in range(world.num_mazes):
            single = bfs.known_distances(world, b, sources[b])
            np.testing.assert_array_equal(single, batch[b])
            g = known_digraph(world, b, world.explored[b])
            for s, src in enumerate(sources[b]):
                lengths = nx.single_source_shortest_path_length(g, int(src))
                expected = np.full(world.num_cells, bfs.UNREACHABLE)
                expected[list(lengths)] = list(lengths.values())
                np.testing.assert_array_equal(single[s], expected)


def test_frontier_mask_is_unexplored_cells_behind_known_open_sides():
    rng = np.random.default_rng(9)
    world = random_world(rng, walk=True)
    mask = bfs.frontier_mask(world)
    for b in range(world.num_mazes):
        expected = np.zeros(world.num_cells, bool)
        for c in np.flatnonzero(world.explored[b]):
            for d in np.flatnonzero(world.open_sides[b, c]):
                expected[world.nbr[c, d]] = True
        np.testing.assert_array_equal(mask[b], expected & ~world.explored[b])


def test_nearest_step_ignores_walls_of_unexplored_cells():
    """Changing sides between two unexplored cells never changes a planned move."""
    rng = np.random.default_rng(21)
    for _ in range(10):
        world = random_world(rng, walk=True)
        which = np.ones(world.pos.shape, bool)
        before = bfs.nearest_unexplored_step(world, which)
        unknown = ~world.explored  # (B, N)
        both_unknown = unknown[:, :, None] & np.where(world.nbr >= 0, unknown[:, world.nbr], False)
        world.open_sides ^= both_unknown & (rng.random(both_unknown.shape) < 0.5)
        np.testing.assert_array_equal(bfs.nearest_unexplored_step(world, which), before)


def test_distances_stopped_at_the_frontier_keep_frontier_distances_exact():
    rng = np.random.default_rng(4)
    for _ in range(10):
        world = random_world(rng, walk=True)
        frontier = bfs.frontier_mask(world)
        full = bfs.known_distances_batch(world, world.pos)
        early = bfs.known_distances_batch(world, world.pos, frontier=frontier)
        np.testing.assert_array_equal(np.where(frontier[:, None, :], full, 0), np.where(frontier[:, None, :], early, 0))


def test_tie_draw_equals_tie_keys():
    from bamax.core.rng import splitmix64, tie_keys

    keys = np.array([5, 2**63 + 7, 123456789], dtype=np.uint64)
    expected = tie_keys(keys, 37, (4, 10)).reshape(3, -1)
    mixed = splitmix64(keys)
    got = [[tie_draw(mixed[b], 37, 40, s) for s in range(40)] for b in range(3)]
    np.testing.assert_array_equal(np.array(got, dtype=np.uint64), expected)


def test_pruned_nearest_searches_give_the_plain_answers():
    """Bounds learnt by earlier searches (lower) and an upper bound of the source's distance
    prune ``_nearest_unexplored`` without changing its answer, as cells get explored and
    agents fail (what compiled episodes rely on)."""
    from bamax.explorers import make_explorer

    seeds = list(range(40, 46))
    fail_at = np.array([[10**9, 30, 10**9, 10**9], [5, 10**9, 10**9, 12]] * 3)
    world = World.from_seeds(12, 12, seeds, 4, fail_at=fail_at)
    explorer = make_explorer("nearest-frontier")
    explorer.reset(world, method_keys(0, np.array(seeds), explorer.name))
    n = world.num_cells
    seen, queue, first, depth = np.zeros(n, bool), np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64)
    lower = np.zeros((len(seeds), n), dtype=np.int64)
    pruned = 0
    while not world.done.all():
        orders = bfs.direction_orders(explorer.keys, world.t, world.num_mazes, world.num_agents)
        blocked = bfs._blocked(world, world.failed_cells())
        for b, i in zip(*np.nonzero(world.active)):
            args = (
                world.nbr,
                world.open_sides[b],
                world.explored[b],
                world.pos[b, i],
                orders[b, i],
                blocked[b],
                seen,
                queue,
                first,
                depth,
            )
            plain = bfs._nearest_unexplored(*args, lower[b], -1, False)
            if plain[1] < 0:
                continue
            for slack in (0, 1, 3):
                assert bfs._nearest_unexplored(*args, lower[b], plain[2] + slack, True) == plain
            pruned += 1
        explorer.update(world, world.step(explorer.act(world)))
    assert pruned > 1000 and world.failed.any()
    assert (lower > 1).any()  # the searches learnt more than the trivial bounds


# -- A* and its heap against the plain binary-heap A* (the BFS explorers' paths depend on its ties)
def _plain_push(heap, key, cell):
    """Textbook binary min-heap of ``(key, cell)``: the new entry swaps up while its parent is larger."""
    heap.append((key, cell))
    i = len(heap) - 1
    while i > 0 and heap[(i - 1) // 2][0] > heap[i][0]:
        heap[(i - 1) // 2], heap[i] = heap[i], heap[(i - 1) // 2]
        i = (i - 1) // 2


def _plain_pop(heap):
    """Pop the root; the last entry swaps down with its smaller child (the left one on ties)."""
    top, last = heap[0], heap.pop()
    if heap:
        heap[0] = last
        i = 0
        while 2 * i + 1 < len(heap):
            child = 2 * i + 1
            if child + 1 < len(heap) and heap[child + 1][0] < heap[child][0]:
                child += 1
            if heap[i][0] <= heap[child][0]:
                break
            heap[i], heap[child] = heap[child], heap[i]
            i = child
    return top


def _plain_astar(nbr, cube, open_sides, known, source, target, blocked):
    """The A* ``_astar_path`` reproduces: same keys, a textbook heap; the path as a list, None if unreachable."""
    if source == target:
        return []
    scale = 1
    while scale <= nbr.shape[0]:
        scale <<= 1
    mask = scale - 1

    def h(a):
        return int(np.abs(cube[a] - cube[target]).max())

    g, parent, heap = {source: 0}, {source: -1}, []
    _plain_push(heap, h(source) * scale + mask, source)
    while heap:
        key, c = _plain_pop(heap)
        if c == target:
            path = [c]
            while parent[path[-1]] != source:
                path.append(parent[path[-1]])
            return path[::-1]
        if mask - (key & mask) > g[c] or not known[c]:
            continue
        for d in range(6):
            n = int(nbr[c, d])
            if n < 0 or not open_sides[c, d] or blocked[n] or (not known[n] and n != target):
                continue
            if n in g and g[n] <= g[c] + 1:
                continue
            g[n], parent[n] = g[c] + 1, c
            _plain_push(heap, (g[n] + h(n)) * scale + mask - g[n], n)
    return None


def test_heap_pops_equal_keys_in_the_order_of_a_textbook_binary_heap():
    rng = np.random.default_rng(11)
    heap_key, heap_cell = np.empty(400, np.int64), np.empty(400, np.int64)
    for _ in range(30):
        plain, size, popped, ties = [], 0, [], 0
        for cell in range(300):
            if size and rng.random() < 0.45:
                key, got, size = astar._heap_pop(heap_key, heap_cell, size)
                popped.append((key, got))
                ties += popped[-1] != _plain_pop(plain)
            else:
                key = int(rng.integers(0, 8))  # few keys: many ties
                size = astar._heap_push(heap_key, heap_cell, size, key, cell)
                _plain_push(plain, key, cell)
        assert ties == 0


def test_astar_paths_are_those_of_the_textbook_heap_astar():
    """Same path, tie for tie, on random known maps (with frontier targets and blocked cells);
    and where the BFS legs skip the search (a target next door) they give the same answer."""
    from bamax.explorers.classical import _next_door
    from bamax.maze.hexgrid import cube_coords

    rng = np.random.default_rng(5)
    checked = next_door = 0
    for _ in range(40):
        world = random_world(rng, walk=bool(rng.integers(2)))
        n = world.num_cells
        cube = cube_coords(world.rows, world.cols).astype(np.int64)
        g, parent, _, heap_key, heap_cell = astar.astar_scratch(n)
        path = np.zeros((1, n), dtype=np.int64)
        for b in range(world.num_mazes):
            blocked = rng.random(n) < 0.05
            for _ in range(15):
                source, target = (int(c) for c in rng.integers(0, n, size=2))
                if blocked[source]:
                    continue
                expected = _plain_astar(
                    world.nbr, cube, world.open_sides[b], world.explored[b], source, target, blocked
                )
                args = (world.nbr, cube, world.open_sides[b], world.explored, b, source, target, blocked)
                length = astar._astar_path(*args, g, parent, heap_key, heap_cell, path, 0)
                assert length == (-1 if expected is None else len(expected))
                assert path[0, : max(length, 0)].tolist() == (expected or [])
                checked += expected is not None and len(expected) > 1
                if _next_door(world.nbr, world.open_sides[b], world.explored, b, source, target, blocked, path, 0):
                    assert expected == [target] == path[0, :1].tolist()
                    next_door += 1
    assert checked > 200 and next_door > 10

import numpy as np
import pytest

from bamax.maze import generate_maze
from bamax.maze.hexgrid import neighbour_table
from bamax.runner import run_method
from bamax.world import STAY, World


def open_maze(rows, cols):
    """A maze with every in-grid side open (valid: connected, enough open sides)."""
    from bamax.maze import Maze

    nbr = neighbour_table(rows, cols)
    walls = ((nbr < 0) << np.arange(6)).sum(1).astype(np.uint8)
    return Maze(rows, cols, walls.reshape(rows, cols), seed=0)


def test_agents_act_in_index_order():
    maze = open_maze(1, 3)  # cells 0 - 1 - 2 in a row
    # agent 0 at cell 1 moves E into 2 while agent 1 at 2 moves W into 1: agent 0 acts
    # first, finds 2 occupied and collides; agent 1 then also finds 1 occupied.
    w = World([maze], np.array([[1, 2]]))
    info = w.step(np.array([[0, 3]]))
    assert info.collided.tolist() == [[True, True]]
    # agent 1 moving away first lets agent 0 follow only if agent 1 acts first: it doesn't.
    w = World([maze], np.array([[0, 1]]))
    info = w.step(np.array([[0, 0]]))  # 0 -> 1 (occupied by agent 1 at that moment), 1 -> 2
    assert info.moved.tolist() == [[False, True]]
    w = World([maze], np.array([[1, 0]]))
    info = w.step(np.array([[0, 0]]))  # agent 0: 1 -> 2, then agent 1: 0 -> 1 (just vacated)
    assert info.moved.tolist() == [[True, True]]
    assert w.pos.tolist() == [[2, 1]]


def test_walls_and_border_are_collisions_and_stay_is_not():
    maze = generate_maze(5, 5, 2)
    w = World.from_mazes([maze], 1)
    here = int(w.pos[0, 0])
    closed = np.nonzero(~maze.open_sides[here])[0]
    info = w.step(np.array([[closed[0]]]))
    assert info.collided[0, 0] and w.pos[0, 0] == here and w.collisions.sum() == 1
    info = w.step(np.array([[STAY]]))
    assert not info.collided.any() and w.collisions.sum() == 1


def test_backtrack_trips_and_moves_are_counted_from_the_trajectory():
    maze = open_maze(1, 5)
    w = World([maze], np.array([[0]]))
    # Out to 2, back to 0 and over 1, 2 to 3 (trip 1: four moves through explored
    # cells), then back to 2 and over 3 to 4 (trip 2: two moves).
    for action in [0, 0, 3, 3, 0, 0, 0, 3, 0, 0]:
        w.step(np.array([[action]]))
    m = w.metrics(0)
    assert m["completed"] and m["steps"] == 10
    assert m["backtrack_moves"] == 6 and m["backtracks"] == 2
    assert m["coverage"] == [1, 2, 3, 3, 3, 3, 3, 4, 4, 4, 5]


def test_cap_makes_an_episode_incomplete():
    w = run_method("random", 8, 8, [0], 4, max_steps=3)
    m = w.metrics(0)
    assert m["steps"] == 3 and not m["completed"] and m["end_reason"] == "cap"
    assert len(m["coverage"]) == 4


def test_lockstep_batch_equals_single_mazes():
    seeds = [3, 4, 5]
    batch = run_method("random", 9, 7, seeds, 3)
    for i, s in enumerate(seeds):
        alone = run_method("random", 9, 7, [s], 3)
        assert alone.metrics(0) == batch.metrics(i)


def test_failed_agent_blocks_and_episode_ends_when_reachable_cells_are_explored():
    # 1x4 corridor 0-1-2-3; agent 0 at cell 1 fails at once and cuts cell 0 off from
    # agent 1 (at 2), which explores 3 and then has nothing reachable left.
    maze = open_maze(1, 4)
    w = World([maze], np.array([[1, 2]]), fail_at=np.array([[0, 10**9]]))
    assert w.failed[0, 0] and w.reachable_count[0] == 3
    w.step(np.array([[3, 0]]))
    m = w.metrics(0)
    assert w.done[0] and not m["completed"] and m["end_reason"] == "unreachable"
    assert m["unreachable_cells"] == 1 and m["steps"] == 1


def test_all_agents_failed_ends_at_once():
    maze = generate_maze(6, 6, 1)
    w = World.from_mazes([maze], 2, fail_at=np.array([[2, 2]]))
    w.step(np.array([[STAY, STAY]]))
    assert not w.done[0]
    w.step(np.array([[0, 0]]))
    m = w.metrics(0)
    assert w.done[0] and m["end_reason"] == "unreachable" and m["steps"] == 2 and m["coverage"][-1] == 2


def test_bad_world_input():
    maze = generate_maze(3, 3, 0)
    with pytest.raises(ValueError):
        World([maze], np.array([[0, 0]]))  # shared start
    with pytest.raises(ValueError):
        World([maze], np.array([[0, 99]]))
    w = World.from_mazes([maze], 2)
    with pytest.raises(ValueError):
        w.step(np.array([[6, 0]]))


def test_coverage_rows_of_compiled_episodes_read_like_stepped_rows():
    """Compiled episodes hand ``World.coverage`` whole buffers; each maze's counts read by
    ``metrics`` (straight from them) and the per-step rows agree, held after a maze's end."""
    from bamax.core.rng import method_keys
    from bamax.explorers import make_explorer
    from bamax.runner import run_world

    mazes = [generate_maze(7, 7, s) for s in range(4)]
    world = World.from_mazes(mazes, 2, fail_at=np.array([[5, 10**9], [10**9, 10**9], [9, 10**9], [10**9, 10**9]]))
    run_world(world, make_explorer("collab-dfs"), method_keys(0, np.arange(4), "collab-dfs"))
    assert len(set(world.steps.tolist())) > 1  # mazes ending at different steps: some rows are held
    per_maze = [world.metrics(b)["coverage"] for b in range(4)]  # before any row is materialised
    assert len(world.coverage) == world.t + 1
    rows = np.stack(list(world.coverage))
    assert rows.shape == (world.t + 1, 4)
    for b in range(4):
        assert per_maze[b] == rows[: world.steps[b] + 1, b].tolist()
        assert (rows[world.steps[b] :, b] == world.explored_count[b]).all()
    assert (np.diff(rows, axis=0) >= 0).all()


def test_start_cells_of_one_maze_must_be_distinct():
    from bamax.core.errors import BamaxError

    mazes = [generate_maze(5, 5, s) for s in range(2)]
    World(mazes, np.array([[0, 1, 2], [2, 0, 1]]))  # the same cells in two mazes are fine
    with pytest.raises(BamaxError, match="distinct"):
        World(mazes, np.array([[0, 1, 2], [3, 4, 3]]))


def test_actions_of_any_dtype_make_the_moves_of_their_int64_values():
    """``World.step`` takes any numeric array: ``2.7`` moves as ``2``, a negative value (``-0.5``
    too) stays, as ``np.where(acting, actions, STAY).astype(int64)`` always made them."""
    rng = np.random.default_rng(3)
    worlds = [World.from_seeds(6, 6, [4, 5], 3) for _ in range(4)]
    for _ in range(15):
        moves = rng.integers(-1, 6, size=(2, 3))
        fractions = np.where(moves >= 0, moves + 0.7 * (moves < 5), -0.5)  # 5.7 is no direction
        for world, actions in zip(worlds, (moves, moves.astype(np.int32), fractions, moves.astype(np.int8))):
            info = world.step(actions)
        assert info.moved.dtype == bool
    for world in worlds[1:]:
        np.testing.assert_array_equal(world.pos, worlds[0].pos)
        np.testing.assert_array_equal(world.collisions, worlds[0].collisions)
        np.testing.assert_array_equal(world.explored, worlds[0].explored)
    assert worlds[0].collisions.sum() > 0 and worlds[0].explored.sum() > 6

"""Episode records (SPEC section 6) and the independent replay checker."""

import copy
import json

import numpy as np
import pytest

from bamax.core.errors import BamaxError
from bamax.experiments.episode import parse_failures, run_episode
from bamax.maze import Maze, generate_maze
from bamax.runner import run_method
from bamax.world import World
from bamax.world.episode_file import EpisodeCheckError, check_episode, episode_record, load_episode, save_episode


@pytest.fixture(scope="module")
def complete_record():
    """A finished ``random`` episode on G8 (random walks cover 64 cells well within 4N)."""
    for seed in range(20):
        world = run_episode(generate_maze(8, 8, seed), "random", 4)
        if world.completed[0]:
            return episode_record(world, 0, "random")
    pytest.fail("no random episode on G8 completed")


def _problems(record, **kwargs):
    with pytest.raises(EpisodeCheckError) as caught:
        check_episode(record, **kwargs)
    return " | ".join(caught.value.problems)


def test_record_follows_spec(complete_record):
    r = complete_record
    spec = ["format", "maze", "method", "agents", "starts", "positions", "steps", "completed", "metrics"]
    assert list(r) == spec + ["run_seed", "comm_range", "stall"]  # SPEC section 6, then section 10's conditions
    assert (r["run_seed"], r["comm_range"], r["stall"], r["metrics"]["stalls"]) == (0, "inf", 0.0, 0)
    assert r["format"] == "bamax-episode/1" and r["method"] == "random" and r["agents"] == 4
    assert r["positions"][0] == r["starts"]
    assert len(r["positions"]) == r["steps"] + 1 == r["metrics"]["steps"] + 1
    assert r["completed"] is True and r["metrics"]["coverage"][-1] == 64
    assert Maze.from_dict(r["maze"]) == generate_maze(8, 8, r["maze"]["seed"])
    check_episode(r)


@pytest.mark.parametrize("shape,agents", [((7, 13), 3), ((20, 20), 4), ((1, 9), 2), ((5, 5), 25)])
def test_checker_accepts_real_random_episodes(shape, agents):
    for seed in (0, 1):
        world = run_episode(generate_maze(*shape, seed), "random", agents)
        check_episode(episode_record(world, 0, "random"))


def test_checker_accepts_every_available_classical_method():
    from bamax.explorers import available_methods

    methods = [m for m in available_methods() if not m.startswith("bamax")]
    world_by_method = {m: run_method(m, 9, 9, [3, 4], 4, record=True) for m in methods}
    for method, world in world_by_method.items():
        for b in range(2):
            check_episode(episode_record(world, b, method))


def _tamper(record, change):
    bad = copy.deepcopy(record)
    change(bad)
    return bad


def _first_move(record):
    """(step, agent) of the first successful move."""
    pos = record["positions"]
    for t in range(1, len(pos)):
        for i in range(record["agents"]):
            if pos[t][i] != pos[t - 1][i]:
                return t, i
    raise AssertionError("no move")


def test_checker_rejects_a_teleport(complete_record):
    def teleport(r):
        t, i = _first_move(r)
        rows = r["maze"]["rows"]
        here = r["positions"][t - 1][i]
        far = [(here[0] + rows // 2) % rows, here[1]]
        for step in r["positions"][t:]:
            step[i] = far

    assert "teleport" in _problems(_tamper(complete_record, teleport))


def test_checker_rejects_a_move_through_a_wall():
    from bamax.maze.hexgrid import neighbour_table

    maze = generate_maze(6, 6, 2)
    inner_wall = ~maze.open_sides & (neighbour_table(6, 6) >= 0)
    cell, side = (int(x) for x in np.argwhere(inner_wall)[0])
    there = int(neighbour_table(6, 6)[cell, side])
    record = _handmade(maze, [[cell], [there]])
    assert "through the wall" in _problems(record, seeded_starts=False)


def test_checker_rejects_shared_cells(complete_record):
    def share(r):
        for step in r["positions"][3:]:
            step[1] = step[0]

    assert "share a cell" in _problems(_tamper(complete_record, share))


@pytest.mark.parametrize(
    "change,words",
    [
        (lambda r: r.update(steps=r["steps"] + 1), "steps is"),
        (lambda r: r["metrics"].update(steps=r["steps"] - 1), "metrics.steps"),
        (lambda r: r.update(completed=False), "completed is"),
        (lambda r: r["metrics"].update(completed=1), "metrics.completed"),
        (lambda r: r["metrics"]["coverage"].__setitem__(2, r["metrics"]["coverage"][2] + 1), "coverage"),
        (lambda r: r["metrics"]["coverage"].pop(), "coverage"),
        (lambda r: r["metrics"].update(backtrack_moves=r["metrics"]["backtrack_moves"] + 1), "backtrack_moves"),
        (lambda r: r["metrics"].update(backtracks=r["metrics"]["backtracks"] - 1), "backtracks"),
        (lambda r: r["metrics"].update(collisions=-1), "collisions"),
        (lambda r: r["metrics"].pop("coverage"), "lack key"),
        (lambda r: r.update(format="bamax-episode/0"), "format"),
        (lambda r: r.pop("starts"), "missing key"),
        (lambda r: r["starts"].reverse(), "starts"),
        (lambda r: r["positions"].append(r["positions"][-1]), "positions go on"),
        (lambda r: r["maze"]["walls"][0].__setitem__(0, 0), "maze"),
        (lambda r: r["positions"][4].__setitem__(0, [99, 0]), "not a cell"),
        (lambda r: r.update(agents=0), "agents"),
    ],
)
def test_checker_rejects_tampered_records(complete_record, change, words):
    assert words in _problems(_tamper(complete_record, change))


def _handmade(maze, cell_steps):
    """A record of given flat-cell positions ``[[cell per agent], ...]`` with metrics replayed by World."""
    cols = maze.cols
    positions = [[[c // cols, c % cols] for c in step] for step in cell_steps]
    steps = len(positions) - 1
    return {
        "format": "bamax-episode/1",
        "maze": maze.to_dict(),
        "method": "handmade",
        "agents": len(cell_steps[0]),
        "starts": positions[0],
        "positions": positions,
        "steps": steps,
        "completed": False,
        "metrics": {
            "steps": steps,
            "completed": False,
            "backtracks": 0,
            "backtrack_moves": 0,
            "collisions": 0,
            "coverage": [len(set(sum(cell_steps[: t + 1], []))) for t in range(steps + 1)],
        },
    }


def test_index_order_rule_matches_the_world():
    """Agent 0 may take the cell agent 1 left this step only if agent 1 moved first: never.

    Agent 1 may take the cell agent 0 left this step: agent 0 acted first.
    """
    maze = generate_maze(1, 4, 0)  # a corridor 0-1-2-3 (all inner sides open)
    assert maze.open_sides[1, 0] and maze.open_sides[2, 3]
    follow_lower = _handmade(maze, [[1, 0], [2, 1]])  # 0 leaves 1, then 1 enters it
    follow_lower["metrics"].update(backtrack_moves=1, backtracks=1)  # cell 1 was explored
    check_episode(follow_lower, seeded_starts=False)
    follow_higher = _handmade(maze, [[0, 1], [1, 2]])  # 0 enters 1 before 1 has left
    assert "occupied" in _problems(follow_higher, seeded_starts=False)
    # The world agrees: in the second case agent 0 collides and stays.
    world = World([maze], np.array([[0, 1]]), record=True)
    world.step(np.array([[0, 0]]))
    assert world.pos[0].tolist() == [0, 2] and world.collisions[0].tolist() == [1, 0]
    world = World([maze], np.array([[1, 0]]), record=True)
    world.step(np.array([[0, 0]]))
    assert world.pos[0].tolist() == [2, 1]


def test_backtrack_trips_are_counted_per_agent_run():
    maze = generate_maze(1, 4, 0)
    # agent 0: 0 -> 1 (new) -> 0 (explored: trip 1) -> 1 (explored, same trip) -> 2 (new)
    # -> stays -> 1 (explored: trip 2)
    record = _handmade(maze, [[0], [1], [0], [1], [2], [2], [1]])
    record["metrics"].update(backtrack_moves=3, backtracks=2)
    check_episode(record, seeded_starts=False)
    record["metrics"].update(backtracks=1)
    assert "metrics.backtracks" in _problems(record, seeded_starts=False)


def test_episode_command_replays_the_benchmark_episode(tmp_path):
    """``bamax episode --rows R --cols C --seed s`` is the benchmark's episode of maze ``s``."""
    from bamax.cli import main

    seeds = [10_000_000, 10_000_001, 10_000_002]
    batch = run_method("random", 9, 11, seeds, 3, record=True)
    out = tmp_path / "e.json"
    assert (
        main(
            [
                "episode",
                "--rows",
                "9",
                "--cols",
                "11",
                "--seed",
                str(seeds[1]),
                "--agents",
                "3",
                "--method",
                "random",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert load_episode(out) == json.loads(json.dumps(episode_record(batch, 1, "random")))


def test_save_is_json_and_roundtrips(tmp_path, complete_record):
    path = tmp_path / "e.json"
    save_episode(complete_record, path)
    assert json.loads(path.read_text()) == complete_record
    check_episode(load_episode(path))
    assert not list(tmp_path.glob(".*tmp"))


def test_failure_flags_parse_strictly():
    assert parse_failures(["1@5", "0@5", "2@9"], 3) == {5: [1, 0], 9: [2]}
    for bad in ["1", "a@3", "1@", "@2", "1@2@3", "-1@3", "1@-3", "3@4", "1@0", "1.5@2"]:
        with pytest.raises(BamaxError):
            parse_failures([bad], 3)

"""Communication range (SPEC section 10): per-agent maps, merge groups, and the methods that use them."""

from __future__ import annotations

import json
import re

import networkx as nx
import numpy as np
import pytest

from bamax.cli import main
from bamax.core.conditions import check_comm_range
from bamax.core.errors import BamaxError
from bamax.core.rng import method_keys
from bamax.experiments import benchmark, report
from bamax.explorers import check_comm_range_method, make_explorer
from bamax.maze.hexgrid import hex_distance
from bamax.runner import run_method, run_world
from bamax.world.episode_file import EpisodeCheckError, check_episode, episode_record, load_episode
from bamax.world.lockstep import World

SEEDS = list(range(5))


def _metrics(world: World) -> list[dict]:
    return [world.metrics(b) for b in range(world.num_mazes)]


def _without_known(records: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "known_by_all_steps"} for r in records]


def _random_world(rng: np.random.Generator, comm_range: int, k: int = 5) -> World:
    """A recorded random-walk episode on a small maze, some agents failing on the way."""
    seeds = rng.integers(0, 1000, size=3).tolist()
    fail_at = np.where(rng.random((3, k)) < 0.3, rng.integers(1, 40, size=(3, k)), np.iinfo(np.int64).max)
    world = World.from_seeds(7, 8, seeds, k, record=True, comm_range=comm_range, fail_at=fail_at, max_steps=80)
    run_world(world, make_explorer("random"), method_keys(0, np.array(seeds), "random"))
    return world


def _oracle_groups(world: World, maze: int, step: int, cells: np.ndarray) -> list:
    """Groups of two or more surviving agents by networkx connected components of "within R"."""
    alive = [i for i in range(world.num_agents) if world.fail_at[maze, i] > step]
    graph = nx.Graph()
    graph.add_nodes_from(alive)
    for a in alive:
        for b in alive:
            gap = hex_distance(np.array(cells[a]), np.array(cells[b]), world.rows, world.cols)
            if a < b and gap <= int(world.comm_range):
                graph.add_edge(a, b)
    return sorted(sorted(c) for c in nx.connected_components(graph) if len(c) > 1)


@pytest.mark.parametrize("comm_range", [0, 1, 2, 4])
def test_merge_groups_are_the_connected_components_of_within_r(comm_range):
    world = _random_world(np.random.default_rng(comm_range), comm_range)
    for b in range(world.num_mazes):
        groups = world.merge_groups(b)
        assert len(groups) == world.metrics(b)["steps"] + 1  # step 0 (the start) included
        for t, found in enumerate(groups):
            cells = world.history[t][b]
            assert found == _oracle_groups(world, b, t, cells), (b, t)
    if comm_range == 0:
        assert all(g == [] for b in range(world.num_mazes) for g in world.merge_groups(b))
    if comm_range == 4:  # the check can fail: some groups did form
        assert any(g for b in range(world.num_mazes) for g in world.merge_groups(b))


def _replay_maps(world: World, maze: int) -> tuple[np.ndarray, int | None]:
    """Every agent's map rebuilt from positions and merge groups alone (what an episode file holds)."""
    k, n = world.num_agents, world.num_cells
    known = np.zeros((k, n), dtype=bool)
    reachable = world.reachable[maze]
    known_by_all = None
    for t, groups in enumerate(world.merge_groups(maze)):
        cells = world.history[t][maze]
        known[np.arange(k), cells] = True
        for group in groups:
            known[group] = known[group].any(0)
        alive = [i for i in range(k) if world.fail_at[maze, i] > t]
        if known_by_all is None and all(known[i][reachable].all() for i in alive):
            known_by_all = t
    return known, known_by_all


@pytest.mark.parametrize("comm_range", [0, 2, 3])
def test_every_agent_map_rebuilds_from_positions_and_groups(comm_range):
    world = _random_world(np.random.default_rng(10 + comm_range), comm_range, k=4)
    for b in range(world.num_mazes):
        known, known_by_all = _replay_maps(world, b)
        np.testing.assert_array_equal(known, world.known[b])
        assert world.metrics(b)["known_by_all_steps"] == known_by_all
    assert (world.known >= world.visited).all()
    assert (world.known.any(1) == world.explored).all()  # the union of the maps is the true map


def test_known_by_all_is_reached_when_everyone_talks():
    world = run_method("collab-dfs", 8, 8, SEEDS, 3, comm_range=20)  # 20 spans the grid: one group
    for b in range(world.num_mazes):
        record = world.metrics(b)
        assert record["known_by_all_steps"] == record["steps"]  # every map is the shared map


def test_unlimited_range_allocates_nothing_and_records_nothing():
    world = run_method("collab-dfs", 8, 8, SEEDS, 3)
    assert world.comm_range == "inf" and world.shared_map
    assert world.known is None and world.known_by_all is None and world.merge_labels is None
    assert all("known_by_all_steps" not in r for r in _metrics(world))
    with pytest.raises(BamaxError, match="finite comm_range"):
        world.merge_groups(0)


@pytest.mark.parametrize("private, collab", [("dfs", "collab-dfs"), ("bfs", "collab-bfs")])
def test_range_zero_turns_a_collaborative_baseline_into_its_private_one(private, collab):
    explorer = make_explorer(collab)
    explorer.name = private  # the same tie-break streams
    alone = _metrics(run_method(private, 10, 10, SEEDS, 4, comm_range=0))
    assert _metrics(run_method(explorer, 10, 10, SEEDS, 4, comm_range=0)) == alone
    assert _metrics(run_method(collab, 10, 10, SEEDS, 4, comm_range=0)) != _metrics(
        run_method(collab, 10, 10, SEEDS, 4)
    )


@pytest.mark.parametrize("method", ["collab-dfs", "nearest-frontier", "pocket", "minpos", "hungarian"])
def test_a_range_spanning_the_grid_is_the_shared_map(method):
    """One group always: every map is the shared map, so step-by-step play on the agents' own
    maps (per-group assignment, per-agent features and searches) gives the paper's episode."""
    shared = _metrics(run_method(method, 10, 10, SEEDS, 4))
    assert _without_known(_metrics(run_method(method, 10, 10, SEEDS, 4, comm_range=19))) == shared
    apart = _metrics(run_method(method, 10, 10, SEEDS, 4, comm_range=1))
    assert _without_known(apart) != shared  # the range matters (the check can fail)
    assert all(r["completed"] for r in apart)


@pytest.mark.parametrize("method", ["nearest-frontier", "pocket", "minpos", "hungarian"])
def test_an_agent_alone_explores_its_own_map_to_the_end(method):
    """``R = 0`` with one agent failing early: the survivors know nothing of each other and each
    stops only when its own map is complete; the union still covers every reachable cell."""
    fail_at = np.full((len(SEEDS), 3), np.iinfo(np.int64).max)
    fail_at[:, 2] = 5
    world = run_method(method, 8, 8, SEEDS, 3, comm_range=0, fail_at=fail_at, max_steps=1000, record=True)
    for b, record in enumerate(_metrics(world)):
        assert record["end_reason"] in ("complete", "unreachable"), record["end_reason"]
        assert all(g == [] for g in world.merge_groups(b))
    np.testing.assert_array_equal(world.known, world.visited)  # R = 0: a map is what its agent stood on


def test_assignment_is_among_agents_that_can_talk():
    """Two groups of a maze are matched apart: the same frontier cell may be every group's target."""
    from bamax.explorers.frontier import HungarianExplorer

    world = World.from_seeds(9, 9, [3], 4, comm_range=1)
    explorer = HungarianExplorer()
    explorer.reset(world, method_keys(0, np.array([3]), "hungarian"))
    blocked = np.zeros((1, world.num_cells), dtype=bool)
    grouped = explorer._group_targets(world, blocked)
    for root in np.unique(world.group_of[0]):
        members = np.flatnonzero(world.group_of[0] == root)
        alone = explorer.targets_of(
            world, world.open_sides, world.known[:, root], world.pos, (world.group_of == root), blocked, explorer.keys
        )
        np.testing.assert_array_equal(grouped[0, members], alone[0, members])


@pytest.mark.parametrize("method", ["dfs", "bfs"])
def test_private_baselines_ignore_the_range(method):
    shared = _metrics(run_method(method, 10, 10, SEEDS, 4))
    assert _without_known(_metrics(run_method(method, 10, 10, SEEDS, 4, comm_range=2))) == shared


def test_a_method_without_own_maps_is_refused():
    """Every registered method plays a finite range; an explorer that reads the shared map only
    (here an adversary of the stress test, ``own_maps`` false) is still refused."""
    from bamax.explorers.assisted import adversarial_explorer

    explorer = adversarial_explorer("worst")
    check_comm_range_method(explorer, "inf")
    with pytest.raises(BamaxError, match="'assisted-worst' does not support a finite --comm-range"):
        check_comm_range_method(explorer, 3)
    with pytest.raises(BamaxError, match="does not support"):
        run_method(explorer, 6, 6, [0], 2, comm_range=0)


@pytest.mark.parametrize(
    "value, expected", [("inf", "inf"), (float("inf"), "inf"), (0, 0), (np.int64(3), 3), ("12", 12), (" 5 ", 5)]
)
def test_comm_range_values(value, expected):
    assert check_comm_range(value) == expected


@pytest.mark.parametrize("value", [-1, "-1", 2.0, 2.5, True, "infinite", "", None, "1e3", float("nan")])
def test_bad_comm_range_values(value):
    with pytest.raises(BamaxError, match="comm_range must be an integer >= 0 or inf"):
        check_comm_range(value)


# -- records, files, command line --------------------------------------------------------------
def _fails_cleanly(capsys, args, words):
    code = main(args)
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), (args, lines)
    assert words in lines[0]


@pytest.mark.parametrize("value", ["-1", "2.5", "infinite", "", "1e3"])
def test_bad_comm_range_flags_exit_2(tmp_path, capsys, value):
    _fails_cleanly(capsys, ["episode", "--size", "5", "--method", "dfs", "--comm-range", value], "--comm-range")
    out = ["--out", str(tmp_path / "b")]
    _fails_cleanly(capsys, ["benchmark", "--sizes", "5", "--comm-range", value, *out], "--comm-range")
    _fails_cleanly(capsys, ["generalise", "--size", "5", "--comm-range", value, *out], "--comm-range")
    assert not (tmp_path / "b").exists()


def test_unconverted_method_is_refused_on_every_command(tmp_path, capsys, monkeypatch):
    from bamax.explorers.learned import RandomAssignedExplorer

    monkeypatch.setattr(RandomAssignedExplorer, "own_maps", False)  # as if it read the shared map
    words = "'random-assigned' does not support a finite --comm-range"
    _fails_cleanly(capsys, ["episode", "--size", "5", "--method", "random-assigned", "--comm-range", "2"], words)
    out = ["--out", str(tmp_path / "b")]
    named = ["--methods", "dfs,random-assigned"]
    _fails_cleanly(capsys, ["benchmark", "--sizes", "5", *named, "--comm-range", "2", *out], words)
    _fails_cleanly(capsys, ["generalise", "--size", "5", *named, "--comm-range", "0", *out], words)
    assert not (tmp_path / "b").exists()


def test_episode_file_carries_the_groups_and_replays(tmp_path, capsys):
    first, again = tmp_path / "a.json", tmp_path / "b.json"
    args = ["episode", "--size", "9", "--seed", "4", "--method", "collab-bfs", "--agents", "4", "--run-seed", "1"]
    assert main(args + ["--comm-range", "3", "--fail", "2@30", "--out", str(first)]) == 0
    assert "comm range 3" in capsys.readouterr().out
    record = load_episode(first)
    check_episode(record)
    assert record["comm_range"] == 3 and len(record["merge_groups"]) == record["steps"] + 1
    assert any(record["merge_groups"])
    (tmp_path / "maze.json").write_text(json.dumps(record["maze"]))
    replay = ["episode", "--maze", str(tmp_path / "maze.json"), "--method", "collab-bfs", "--agents", "4"]
    assert main(replay + ["--run-seed", "1", "--comm-range", "3", "--fail", "2@30", "--out", str(again)]) == 0
    assert load_episode(again) == record
    tampered = [list(g) for g in record["merge_groups"]]
    t = next(i for i, g in enumerate(tampered) if g)
    tampered[t] = []
    for change, words in (
        ({"merge_groups": tampered}, f"merge_groups[{t}]"),
        ({"merge_groups": record["merge_groups"][:-1]}, "merge_groups must list"),
        ({"comm_range": -3}, "comm_range must be"),
        ({"comm_range": "inf"}, "merge_groups belong to a finite comm_range"),
    ):
        with pytest.raises(EpisodeCheckError, match=re.escape(words)):
            check_episode({**record, **change})


def test_episode_checker_recounts_known_by_all():
    world = run_method("collab-dfs", 6, 6, [2], 3, record=True, comm_range=12)
    record = episode_record(world, 0, "collab-dfs")
    check_episode(record)
    assert record["metrics"]["known_by_all_steps"] == record["steps"]
    wrong = {**record, "metrics": {**record["metrics"], "known_by_all_steps": None}}
    with pytest.raises(EpisodeCheckError, match="known_by_all_steps"):
        check_episode(wrong)


def _sweep(tmp_path, *extra):
    args = ["benchmark", "--methods", "collab-dfs,dfs", "--sizes", "6", "--mazes", "3", "--agents", "3"]
    return main(args + ["--workers", "1", "--no-plots", "--out", str(tmp_path), *extra])


def test_benchmark_records_carry_the_range_and_resume_keys(tmp_path, capsys):
    assert _sweep(tmp_path, "--comm-range", "2") == 0
    records = benchmark.read_results(tmp_path / benchmark.RESULTS)
    assert len(records) == 6 and {r["comm_range"] for r in records} == {2}
    assert all("known_by_all_steps" in r for r in records)
    for r in records:
        again = run_method(r["method"], 6, 6, [r["maze_seed"]], 3, comm_range=2).metrics(0)
        assert (again["steps"], again["known_by_all_steps"]) == (r["steps"], r["known_by_all_steps"])
    assert "Communication range R = 2" in (tmp_path / "table.md").read_text()
    assert json.loads((tmp_path / "summary.json").read_text())["comm_range"] == 2
    one = records[0]
    assert report.episode_key(one) != report.episode_key({**one, "comm_range": "inf"})
    assert report.episode_key(one) != report.episode_key({**one, "comm_range": 3})
    capsys.readouterr()
    _fails_cleanly(capsys, ["benchmark", "--methods", "collab-dfs,dfs", "--sizes", "6", "--mazes", "3",
                            "--agents", "3", "--resume", "--out", str(tmp_path)], "comm_range 2")  # fmt: skip
    assert _sweep(tmp_path, "--comm-range", "2", "--resume") == 0
    assert "0 to run" in capsys.readouterr().err
    for field, value in (("comm_range", -1), ("comm_range", "2"), ("known_by_all_steps", -1)):
        with pytest.raises(BamaxError, match=field):
            benchmark.check_record({**one, field: value}, "line 1")


def test_default_benchmark_methods_under_a_range_keep_the_converted_ones(tmp_path, capsys, monkeypatch):
    from bamax.explorers.learned import BamaxPaperExplorer

    args = ["benchmark", "--sizes", "5", "--mazes", "1", "--agents", "2", "--workers", "1", "--no-plots"]
    assert main(args + ["--comm-range", "1", "--out", str(tmp_path / "all")]) == 0
    methods = {r["method"] for r in benchmark.read_results(tmp_path / "all" / benchmark.RESULTS)}
    assert {"bamax", "bamax-paper", "pocket", "hungarian"} <= methods
    assert "skipping" not in capsys.readouterr().err
    monkeypatch.setattr(BamaxPaperExplorer, "own_maps", False)  # a method that cannot play a range is skipped
    assert main(args + ["--comm-range", "1", "--out", str(tmp_path / "some")]) == 0
    kept = {r["method"] for r in benchmark.read_results(tmp_path / "some" / benchmark.RESULTS)}
    assert kept == methods - {"bamax-paper"}
    assert "skipping bamax-paper" in capsys.readouterr().err

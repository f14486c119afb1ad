"""The world, methods, lower bound, episodes, env and pictures on shaped mazes (SPEC section 9)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bamax.experiments.lower_bound import lower_bound, lower_bounds
from bamax.maze import FAMILIES, SHAPES, make_generator
from bamax.runner import run_method
from bamax.world import World
from bamax.world.episode_file import check_episode, episode_record

#: Backtrack-assisted methods: full coverage on every family, shape and team size
#: (docs/guarantees.md).
GUARANTEED = ["nearest-frontier", "minpos", "hungarian", "bamax"]
#: The paper's baselines promise nothing (docs/guarantees.md); the shared-map ones finish
#: these 4-agent G20 mazes, the private-map ones only where paths are short.
COLLAB = ["collab-dfs", "collab-bfs"]
BEST_EFFORT = ["dfs", "bfs"]


def every_kind(rows=20, cols=20, seed=10_000_000):
    return [
        make_generator(f, rows, cols, s)(seed + i) for i, (f, s) in enumerate((f, s) for f in FAMILIES for s in SHAPES)
    ]


def _check(world, method, expect_complete=True):
    for b, maze in enumerate(world.mazes):
        record = episode_record(world, b, method)
        check_episode(record)  # legal moves, only shape cells, recounted coverage
        assert not world.explored[b][~maze.exists].any()
        if expect_complete:
            assert world.completed[b], (method, maze.family, maze.shape, maze.seed)
            assert world.metrics(b)["coverage"][-1] == maze.cell_count


@pytest.mark.parametrize("method", GUARANTEED + COLLAB + BEST_EFFORT)
def test_every_method_on_every_family_and_shape(method):
    mazes = every_kind()
    world = run_method(method, 20, 20, [m.seed for m in mazes], 4, mazes=mazes, record=True)
    _check(world, method, expect_complete=method not in BEST_EFFORT)
    if method in BEST_EFFORT:  # on the paper's family they finish (its Table 1 setting)
        assert all(world.completed[b] for b, m in enumerate(mazes) if m.family in ("paper", "open"))


@pytest.mark.parametrize("agents", [1, 8, 16])
@pytest.mark.parametrize("method", GUARANTEED + COLLAB + BEST_EFFORT)
def test_team_sizes_on_perfect_mazes(method, agents):
    mazes = [make_generator("perfect", 20, 20, s)(10_000_000 + i) for i, s in enumerate(SHAPES)]
    world = run_method(method, 20, 20, [m.seed for m in mazes], agents, mazes=mazes, record=True)
    _check(world, method, expect_complete=method in GUARANTEED)


def test_missing_cells_do_not_count():
    maze = make_generator("paper", 12, 12, "ring")(3)
    world = World.from_mazes([maze], 3)
    assert world.cell_counts[0] == maze.cell_count < 144
    assert world.exists[0][world.starts[0]].all()
    run = run_method("nearest-frontier", 12, 12, [3], 3, mazes=[maze])
    metrics = run.metrics(0)
    assert metrics["completed"] and metrics["coverage"][-1] == maze.cell_count
    assert metrics["unreachable_cells"] == 0
    with pytest.raises(Exception, match="shape"):
        World([maze], np.array([[int(np.nonzero(~maze.exists)[0][0])]]))


def test_lower_bound_counts_shape_cells_only():
    maze = make_generator("perfect", 9, 9, "hexagon")(1)
    starts = maze.starts(1)
    # One agent: it must stand on every cell of the shape, so at least N - 1 steps are a
    # valid bound only if nothing outside the shape is counted: the layered bound sits
    # between the farthest cell and N - 1.
    bound = lower_bound(maze, starts)
    assert bound <= maze.cell_count - 1
    world = run_method("nearest-frontier", 9, 9, [1], 1, mazes=[maze])
    assert lower_bounds(world)[0] == bound <= world.steps[0]
    rect = make_generator("perfect", 9, 9)(1)
    assert lower_bound(rect, rect.starts(1)) > bound  # 81 cells need more than 61


def test_episode_replays_shaped_mazes_from_the_command_line(tmp_path):
    from bamax.cli import main

    out = tmp_path / "e.json"
    assert (
        main(
            [
                "episode",
                "--size",
                "14",
                "--seed",
                "4",
                "--family",
                "braid",
                "--shape",
                "ring",
                "--method",
                "nearest-frontier",
                "--out",
                str(out),
                "--png",
                str(tmp_path / "e.png"),
            ]
        )
        == 0
    )
    record = json.loads(out.read_text())
    assert (record["maze"]["family"], record["maze"]["shape"]) == ("braid", "ring")
    check_episode(record)
    assert main(["episode", "--maze", str(tmp_path / "nope.json"), "--family", "braid", "--method", "dfs"]) == 2


def test_the_checker_rejects_an_agent_on_a_missing_cell():
    maze = make_generator("paper", 10, 10, "lshape")(2)
    world = run_method("nearest-frontier", 10, 10, [2], 2, mazes=[maze], record=True)
    record = episode_record(world, 0, "nearest-frontier")
    record["positions"][-1][0] = [0, 9]  # the missing top-right quadrant
    with pytest.raises(Exception, match="shape"):
        check_episode(record)


def test_pictures_draw_missing_cells_as_background():
    from bamax.viz.render import BACKGROUND, WALL, MazeCanvas

    ring = make_generator("paper", 15, 15, "ring")(1)
    canvas = MazeCanvas(ring)
    ids = canvas.colour_ids(np.ones(ring.num_cells, bool), np.zeros(0, np.int64))
    centre = canvas.centres()[7 * 15 + 7].astype(int)  # the hole of the ring
    x, y = centre
    hole = ids[y - 3 : y + 4, x - 3 : x + 4]
    assert (hole == BACKGROUND).all()
    rect = MazeCanvas(make_generator("paper", 15, 15)(1)).colour_ids(np.ones(225, bool), np.zeros(0, np.int64))
    assert (rect == WALL).sum() > (ids == WALL).sum()  # fewer walls: the hole is not walled in


def test_parallel_env_on_a_ring_and_a_png_mask(tmp_path):
    import imageio.v3 as iio
    from pettingzoo.test import parallel_api_test

    import bamax
    from bamax.maze import load_mask_file

    env = bamax.parallel_env(9, 9, num_agents=3, family="perfect", shape="ring")
    parallel_api_test(env, num_cycles=200)
    obs, _ = env.reset(seed=5)
    cells = obs["agent_0"]["cells"]
    assert cells.sum() == env.maze.cell_count and cells[4, 4] == 0
    image = np.full((7, 8), 255, dtype=np.uint8)
    image[3, 2:6] = 0
    iio.imwrite(tmp_path / "plan.png", image)
    env = bamax.parallel_env(7, 8, num_agents=2, mask=load_mask_file(tmp_path / "plan.png"))
    parallel_api_test(env, num_cycles=200)

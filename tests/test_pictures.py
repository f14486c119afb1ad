"""Pictures a person reads: legend and counter panel, trails, only the walls the team has seen."""

import subprocess
import sys

import imageio.v3 as iio
import numpy as np
import pytest

from bamax.core.errors import BamaxError
from bamax.maze import generate_maze
from bamax.runner import run_method
from bamax.viz.render import (
    GRID,
    PLAIN,
    UNEXPLORED,
    WALL,
    MazeCanvas,
    PictureOptions,
    canvas_for,
    explored_over_time,
    palette,
    picture_ids,
    render_frame,
)


def _episode(size=7, agents=3, seed=2, method="collab-dfs"):
    world = run_method(method, size, size, [seed], agents, record=True)
    return generate_maze(size, size, seed), np.stack([h[0] for h in world.history])


def test_only_seen_walls_are_drawn():
    maze = generate_maze(6, 6, 1)
    canvas = MazeCanvas(maze)
    explored = np.zeros(36, bool)
    explored[[0, 1, 7]] = True
    seen = canvas.colour_ids(explored, np.array([0]), true_maze=False)
    true = canvas.colour_ids(explored, np.array([0]), true_maze=True)
    hidden = (true == WALL) & (seen != WALL)
    assert hidden.any() and not ((seen == WALL) & (true != WALL)).any()
    # A hidden wall is drawn as the open side would be: outline or cell colour, never a wall.
    assert set(np.unique(seen[hidden])) <= {GRID, UNEXPLORED, 0}
    # With everything explored, every wall is seen.
    full = np.ones(36, bool)
    assert np.array_equal(
        canvas.colour_ids(full, np.array([0]), true_maze=False), canvas.colour_ids(full, np.array([0]))
    )
    # Walls far from the explored cells are hidden: nothing of cell 35 (bottom right) shows.
    centre = np.round(canvas.centres()[35]).astype(int)
    x, y = centre
    r = int(canvas.radius)
    assert not (seen[y - r : y + r, x - r : x + r] == WALL).any() and (true[y - r : y + r, x - r : x + r] == WALL).any()


def test_legend_panel_counter_and_trails():
    maze, cells = _episode()
    canvas = canvas_for(maze)
    t = 10
    plain = picture_ids(maze, cells, t, PLAIN)
    assert plain.shape == (canvas.height, canvas.width)
    first = explored_over_time(maze.num_cells, cells)
    assert np.array_equal(plain, canvas.colour_ids(first <= t, cells[t]))
    with_legend = picture_ids(maze, cells, t, PictureOptions(true_maze=True))
    assert with_legend.shape[0] > canvas.height and np.array_equal(with_legend[: canvas.height], plain)
    panel = with_legend[canvas.height :]
    for i in range(3):  # each agent's swatch in its colour
        assert (panel == 5 + i).sum() >= 64
    assert (panel == WALL).sum() > 50  # the text
    # A different step changes the counter text only.
    other = picture_ids(maze, cells, t + 1, PictureOptions(true_maze=True))[canvas.height :]
    assert not np.array_equal(other, panel)
    trail = picture_ids(maze, cells, t, PictureOptions(legend=False, true_maze=True, trail=5))
    changed = trail != plain
    assert changed.any() and set(np.unique(trail[changed])) <= {5, 6, 7}
    # Agents stay on top of their trails.
    tokens = np.isin(canvas.slot, maze.num_cells + cells[t])
    assert np.array_equal(trail[tokens], plain[tokens])


def test_png_with_defaults_has_legend(tmp_path):
    from bamax.viz.render import save_episode_png

    maze, cells = _episode()
    save_episode_png(maze, cells, tmp_path / "e.png")
    image = iio.imread(tmp_path / "e.png")[..., :3]
    canvas = canvas_for(maze)
    assert image.shape[0] > canvas.height
    assert np.array_equal(image[: canvas.height], render_frame(maze, np.ones(maze.num_cells, bool), cells[-1]))


@pytest.mark.parametrize("trail", [-2, 1.5, True, "3"])
def test_bad_picture_options(trail):
    with pytest.raises(BamaxError, match="trail"):
        PictureOptions(trail=trail)


def test_episode_picture_flags(tmp_path):
    gif, png = tmp_path / "e.gif", tmp_path / "e.png"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "bamax.cli",
            "episode",
            "--size",
            "6",
            "--method",
            "dfs",
            "--agents",
            "2",
            "--gif",
            str(gif),
            "--png",
            str(png),
            "--trail",
            "all",
            "--true-maze",
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    frames = iio.imread(gif, index=None)
    assert frames.shape[1] > canvas_for(generate_maze(6, 6, 0)).height  # the legend panel
    plain = subprocess.run(
        [
            sys.executable,
            "-m",
            "bamax.cli",
            "episode",
            "--size",
            "6",
            "--method",
            "dfs",
            "--agents",
            "2",
            "--png",
            str(png),
            "--no-legend",
            "--true-maze",
        ],
        capture_output=True,
        text=True,
    )
    assert plain.returncode == 0 and iio.imread(png).shape[0] == canvas_for(generate_maze(6, 6, 0)).height
    for bad in ("-1", "x", "1.5"):
        out = tmp_path / f"bad{bad}.png"
        run = subprocess.run(
            [
                sys.executable,
                "-m",
                "bamax.cli",
                "episode",
                "--size",
                "6",
                "--method",
                "dfs",
                "--png",
                str(out),
                "--trail",
                bad,
            ],
            capture_output=True,
            text=True,
        )
        assert run.returncode == 2 and run.stderr.startswith("error: ") and run.stderr.count("\n") == 1
        assert not out.exists()


def test_env_render_shows_the_panel():
    import bamax

    env = bamax.parallel_env(6, 6, 2, render_mode="rgb_array")
    env.reset(seed=0)
    image = env.render()
    assert image.shape[0] > canvas_for(env.maze).height
    env.picture_options = PLAIN
    assert env.render().shape[0] == canvas_for(env.maze).height
    assert palette(2).shape == (7, 3)

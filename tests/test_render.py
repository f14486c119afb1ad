"""Hex-maze pictures: geometry of the drawing, colours of states, PNG and GIF files."""

import imageio.v3 as iio
import numpy as np
import pytest

from bamax.maze import generate_maze
from bamax.maze.hexgrid import neighbour_table
from bamax.viz.render import (
    AGENT_COLOURS,
    EXPLORED,
    PLAIN,
    UNEXPLORED,
    WALL,
    MazeCanvas,
    episode_frames,
    explored_over_time,
    frame_steps,
    palette,
    render_frame,
    save_episode_gif,
    save_episode_png,
    save_maze_png,
)

SQRT3 = np.sqrt(3)


@pytest.fixture(scope="module", params=[(10, 10), (7, 5), (1, 6), (60, 60)])
def canvas(request):
    return MazeCanvas(generate_maze(*request.param, seed=4))


def _pixel(canvas, xy):
    return int(np.floor(xy[1])), int(np.floor(xy[0]))


def test_every_cell_centre_lies_in_its_own_cell(canvas):
    n = canvas.num_cells
    for cell, xy in enumerate(canvas.centres()):
        assert canvas.slot[_pixel(canvas, xy)] == n + cell  # the core slot of that cell


def test_walls_are_drawn_exactly_on_closed_sides(canvas):
    """Just inside each side's midpoint: wall colour iff that side is closed."""
    maze, r = canvas.maze, canvas.radius
    ids = canvas.colour_ids(np.zeros(maze.num_cells, bool), np.zeros(0, np.int64))
    for cell, (x, y) in enumerate(canvas.centres()):
        for side in range(6):
            angle = np.deg2rad(-60 * side)
            inset = r * SQRT3 / 2 - 0.8  # the apothem, a pixel short of the edge
            px = _pixel(canvas, (x + inset * np.cos(angle), y + inset * np.sin(angle)))
            drawn = ids[px] == WALL
            assert drawn == (not maze.open_sides[cell, side]), (cell, side)


def test_neighbours_in_each_direction_are_drawn_in_that_direction(canvas):
    """The picture's geometry is SPEC section 1's: neighbour d lies at angle -60*d degrees."""
    maze = canvas.maze
    centres = canvas.centres()
    nbr = neighbour_table(maze.rows, maze.cols)
    for cell in range(maze.num_cells):
        for d in range(6):
            if nbr[cell, d] >= 0:
                dx, dy = centres[nbr[cell, d]] - centres[cell]
                assert np.isclose(np.hypot(dx, dy), canvas.radius * SQRT3)
                assert np.isclose(np.degrees(np.arctan2(dy, dx)) % 360, (-60 * d) % 360)


def test_frame_colours_follow_the_state():
    maze = generate_maze(6, 8, 1)
    canvas = MazeCanvas(maze)
    explored = np.zeros(maze.num_cells, bool)
    explored[[0, 5, 17, 30]] = True
    agents = np.array([5, 30, 2])
    image = canvas.frame(explored, agents)
    assert image.shape == (canvas.height, canvas.width, 3) and image.dtype == np.uint8
    colours = palette(3)
    for cell, xy in enumerate(canvas.centres()):
        got = tuple(image[_pixel(canvas, xy)])
        if cell in agents:
            assert got == AGENT_COLOURS[list(agents).index(cell)]
        else:
            assert got == tuple(colours[EXPLORED if explored[cell] else UNEXPLORED])
    # An agent is a token: the rim of its cell still shows the cell's own state.
    x, y = canvas.centres()[2]
    rim = _pixel(canvas, (x, y + canvas.radius * 0.8))
    assert tuple(image[rim]) == tuple(colours[UNEXPLORED])
    # render_frame (cached canvas) draws the same picture.
    assert np.array_equal(render_frame(maze, explored, agents), image)


def test_agent_colours_are_distinct_for_big_teams():
    colours = {tuple(c) for c in palette(40)}
    assert len(colours) == 5 + 40


def test_explored_over_time_and_frame_choice():
    cells = np.array([[0, 1], [2, 1], [2, 3], [0, 3]])
    assert explored_over_time(5, cells).tolist() == [0, 0, 1, 2, 4]
    assert frame_steps(9, 300).tolist() == list(range(10))
    chosen = frame_steps(1000, 50)
    assert len(chosen) == 50 and chosen[0] == 0 and chosen[-1] == 1000 and (np.diff(chosen) > 0).all()


def test_png_files(tmp_path):
    maze = generate_maze(9, 12, 3)
    save_maze_png(maze, tmp_path / "m.png")
    image = iio.imread(tmp_path / "m.png")
    canvas = MazeCanvas(maze)
    assert image.shape[:2] == (canvas.height, canvas.width)
    assert np.array_equal(image[..., :3], canvas.frame(np.ones(maze.num_cells, bool), np.zeros(0, np.int64)))
    cells = np.array([[0, 50], [1, 50], [13, 51]])
    save_episode_png(maze, cells, tmp_path / "e.png", options=PLAIN)
    final = iio.imread(tmp_path / "e.png")[..., :3]
    explored = np.zeros(maze.num_cells, bool)
    explored[[0, 1, 13, 50, 51]] = True
    assert np.array_equal(final, render_frame(maze, explored, cells[-1]))


def test_gif_frames_are_exact_and_subsampled(tmp_path):
    maze = generate_maze(5, 6, 2)
    rng = np.random.default_rng(0)
    cells = rng.integers(0, maze.num_cells, size=(40, 2))  # pictures do not check legality
    path = tmp_path / "e.gif"
    save_episode_gif(maze, cells, path, fps=10, max_frames=15, options=PLAIN)
    frames = iio.imread(path, index=None)[..., :3]
    expected = episode_frames(maze, cells, max_frames=15, options=PLAIN)
    assert frames.shape[0] == 15
    assert np.array_equal(frames, expected)
    first = explored_over_time(maze.num_cells, cells)
    assert np.array_equal(frames[-1], render_frame(maze, first <= 39, cells[39]))
    assert iio.immeta(path, index=0)["duration"] == 100  # milliseconds per frame at 10 fps

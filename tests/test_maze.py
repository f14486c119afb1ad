import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bamax.core.errors import MazeError
from bamax.maze import Maze, MazeGenerator, generate_maze, start_cells
from bamax.maze.hexgrid import neighbour_table, opposite
from bamax.maze.types import validate_walls


def _open(maze):
    return maze.open_sides


def check_rules(maze: Maze) -> None:
    """An independent statement of SPEC section 2, using networkx for connectivity."""
    import networkx as nx

    nbr = neighbour_table(maze.rows, maze.cols)
    is_open = _open(maze)
    assert not (is_open & (nbr < 0)).any(), "open side faces outside"
    g = nx.Graph()
    g.add_nodes_from(range(maze.num_cells))
    for cell in range(maze.num_cells):
        for d in range(6):
            if nbr[cell, d] >= 0:
                assert is_open[cell, d] == is_open[nbr[cell, d], opposite(d)]
                if is_open[cell, d]:
                    g.add_edge(cell, int(nbr[cell, d]))
        assert is_open[cell].sum() >= min(3, (nbr[cell] >= 0).sum())
    assert nx.is_connected(g)


@settings(max_examples=1000, deadline=None)
@given(rows=st.integers(1, 24), cols=st.integers(1, 24), seed=st.integers(0, 2**32))
def test_generated_mazes_satisfy_every_rule(rows, cols, seed):
    if rows * cols < 2:
        with pytest.raises(MazeError):
            MazeGenerator(rows, cols)
        return
    maze = generate_maze(rows, cols, seed)
    check_rules(maze)
    validate_walls(maze.walls)


@pytest.mark.parametrize("shape", [(60, 60), (1, 200), (200, 1), (7, 130)])
def test_large_and_thin_shapes(shape):
    check_rules(generate_maze(*shape, seed=11))


def test_same_seed_same_bytes_and_roundtrip(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    generate_maze(13, 17, 5).save(a)
    generate_maze(13, 17, 5).save(b)
    assert a.read_bytes() == b.read_bytes()
    assert Maze.load(a) == generate_maze(13, 17, 5)
    assert not generate_maze(13, 17, 6) == generate_maze(13, 17, 5)


def test_starts_are_distinct_pure_and_prefixes():
    s4 = start_cells(10, 10, 3, 4)
    assert len(set(s4.tolist())) == 4
    assert np.array_equal(s4, start_cells(10, 10, 3, 4))
    assert np.array_equal(start_cells(10, 10, 3, 8)[:4], s4)
    with pytest.raises(MazeError):
        start_cells(2, 2, 0, 5)
    with pytest.raises(MazeError):
        start_cells(2, 2, 0, 0)


def _dict(maze):
    return json.loads(maze.to_json())


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda d: d.pop("walls"), "lacks key"),
        (lambda d: d.update(format="bamax-maze/9"), "format"),
        (lambda d: d.update(rows=0), "rows"),
        (lambda d: d["walls"].pop(), "rows"),
        (lambda d: d["walls"][0].append(63), "row 0"),
        (lambda d: d["walls"][1].__setitem__(1, 64), "0..63"),
        (lambda d: d["walls"][1].__setitem__(1, "x"), "integer"),
        (lambda d: d["walls"][0].__setitem__(0, d["walls"][0][0] & ~(1 << 3)), "outside"),
        (lambda d: d["walls"][2].__setitem__(2, d["walls"][2][2] ^ 1), "symmetric|open sides"),
    ],
)
def test_bad_maze_files_are_rejected(mutate, message):
    data = _dict(generate_maze(6, 6, 1))
    mutate(data)
    with pytest.raises(MazeError, match=message):
        Maze.from_dict(data)


def test_disconnected_maze_is_rejected():
    # Two 2x4 halves, each fully open inside, joined by nothing.
    rows, cols = 2, 8
    nbr = neighbour_table(rows, cols)
    walls = np.zeros(rows * cols, dtype=np.uint8)
    for cell in range(rows * cols):
        for d in range(6):
            other = nbr[cell, d]
            if other < 0 or (cell % cols < 4) != (other % cols < 4):
                walls[cell] |= 1 << d
    with pytest.raises(MazeError, match="not connected|open sides"):
        validate_walls(walls.reshape(rows, cols))

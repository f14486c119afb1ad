"""Shapes and maze families (SPEC section 9): every family's rules on every shape.

The structural rules (walls, symmetry, mask, connectivity) are checked by the
independent oracle in ``maze_oracle.py`` (networkx, SPEC offsets restated); each
family's own rules are checked here from the maze's walls alone.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from maze_oracle import cell_graph, in_shape_degree, problems

from bamax.core.errors import MazeError
from bamax.maze import FAMILIES, SHAPES, Maze, generate_maze, load_mask_file, make_generator, shape_mask, start_cells
from bamax.maze.families import RoomsGenerator
from bamax.maze.shapes import cell_count, check_mask, shape_fits


def open_count(data: dict, r: int, c: int) -> int:
    return sum(1 for d in range(6) if not (data["walls"][r][c] >> d) & 1)


def check_family_rules(maze: Maze) -> None:
    data = maze.to_dict()
    assert problems(data) == []
    graph = cell_graph(data)
    cells = [(r, c) for r in range(maze.rows) for c in range(maze.cols) if maze.mask[r, c]]
    assert graph.number_of_nodes() == maze.cell_count == len(cells)
    if maze.family == "paper":
        assert all(open_count(data, r, c) >= min(3, in_shape_degree(data, r, c)) for r, c in cells)
    elif maze.family == "perfect":
        assert graph.number_of_edges() == len(cells) - 1  # connected + n-1 edges = a tree
    elif maze.family == "braid":
        assert all(open_count(data, r, c) >= min(2, in_shape_degree(data, r, c)) for r, c in cells)
    elif maze.family == "open":
        edges = sum(in_shape_degree(data, r, c) for r, c in cells) // 2
        walled = edges - graph.number_of_edges()
        assert walled == math.floor(0.15 * (edges - (len(cells) - 1)))
    elif maze.family == "rooms":
        room = RoomsGenerator(maze.rows, maze.cols, maze.shape, None if maze.shape != "custom" else maze.mask).layout(
            maze.seed
        )
        unit = {
            cell: ("room", room[cell[0] * maze.cols + cell[1]]) if room[cell[0] * maze.cols + cell[1]] >= 0 else cell
            for cell in cells
        }
        between = set()
        for a, b in graph.edges:
            if unit[a] == unit[b]:
                continue
            between.add((a, b))
        full = cell_graph({**data, "walls": [[0] * maze.cols for _ in range(maze.rows)]})
        for a, b in full.edges:  # every side inside one room is open
            if unit[a] == unit[b]:
                assert graph.has_edge(a, b)
        assert len(between) == len(set(unit.values())) - 1  # rooms contracted: a tree
    else:
        raise AssertionError(maze.family)


FITTING = [(f, s) for f in FAMILIES for s in SHAPES]


@settings(max_examples=1000, deadline=None, derandomize=True)
@given(kind=st.sampled_from(FITTING), rows=st.integers(1, 16), cols=st.integers(1, 16), seed=st.integers(0, 2**32))
def test_every_family_on_every_shape_keeps_its_rules(kind, rows, cols, seed):
    family, shape = kind
    if rows * cols < 2 or not shape_fits(shape, rows, cols):
        with pytest.raises(MazeError):
            make_generator(family, rows, cols, shape)
        return
    maze = generate_maze(rows, cols, seed, family, shape)
    assert (maze.family, maze.shape) == (family, shape)
    assert maze.cell_count == cell_count(shape, rows, cols)
    check_family_rules(maze)
    assert Maze.from_dict(json.loads(maze.to_json())) == maze


@pytest.mark.parametrize("family", FAMILIES)
def test_families_differ_in_the_way_they_promise(family):
    mazes = [generate_maze(20, 20, s, family, "rect") for s in range(5)]
    dead_ends = np.mean([(m.open_sides.sum(1) == 1).mean() for m in mazes])
    walls = np.mean([(~m.open_sides).sum() for m in mazes])
    expect = {
        "paper": dead_ends == 0,
        "perfect": dead_ends > 0.2,
        "braid": dead_ends == 0,
        "rooms": (np.array([(m.open_sides.sum(1) == 6).sum() for m in mazes]) > 0).all(),
        "open": walls < np.mean([(~generate_maze(20, 20, s).open_sides).sum() for s in range(5)]),
    }
    assert expect[family]


def test_shapes_look_like_their_names():
    hexagon, ring = shape_mask("hexagon", 21, 21), shape_mask("ring", 21, 21)
    assert hexagon.sum() == 3 * 10 * 11 + 1  # a full hexagon of radius 10
    assert ring.sum() == hexagon.sum() - (3 * 5 * 6 + 1) and not ring[10, 10]  # the hole
    lshape = shape_mask("lshape", 10, 10)
    assert lshape.sum() == 75 and not lshape[0, 9] and lshape[9, 9]
    a, b = shape_mask("blob", 20, 20, 1), shape_mask("blob", 20, 20, 2)
    assert a.sum() == b.sum() == 240 and not np.array_equal(a, b)
    assert np.array_equal(a, shape_mask("blob", 20, 20, 1))


def test_paper_rect_is_unchanged_and_its_file_is_v1_plus_the_new_fields():
    maze = generate_maze(10, 10, 3)
    data = json.loads(maze.to_json())
    assert data["format"] == "bamax-maze/2"
    assert (data["family"], data["shape"], data["mask"]) == ("paper", "rect", [[1] * 10] * 10)
    v1 = {k: data[k] for k in ("rows", "cols", "walls", "seed")} | {"format": "bamax-maze/1"}
    assert Maze.from_dict(v1) == maze  # readers keep accepting /1
    # A pinned digest of today's mazes: family paper, shape rect must stay bit for bit.
    import hashlib

    digest = hashlib.sha256(b"".join(generate_maze(20, 20, 10_000_000 + i).walls.tobytes() for i in range(20)))
    assert digest.hexdigest()[:16] == PAPER_G20_DIGEST
    assert start_cells(20, 20, 10_000_000, 4).tolist() == PAPER_G20_STARTS


PAPER_G20_DIGEST = "8e14ffe39b036033"  # computed with the generator before shapes existed
PAPER_G20_STARTS = [346, 62, 158, 145]


def test_starts_lie_on_the_shape_and_are_prefixes():
    maze = generate_maze(12, 12, 4, "perfect", "ring")
    starts = maze.starts(6)
    assert maze.exists[starts].all() and len(set(starts.tolist())) == 6
    assert maze.starts(3).tolist() == starts[:3].tolist()
    with pytest.raises(MazeError):
        maze.starts(maze.cell_count + 1)


def test_a_v2_file_whose_walls_contradict_its_mask_is_rejected():
    data = json.loads(generate_maze(8, 8, 1, "open", "lshape").to_json())
    r, c = 0, 3  # the last column of the L's top row: its E side faces the missing quadrant
    assert data["mask"][r][c + 1] == 0 and data["mask"][r][c] == 1
    data["walls"][r][c] &= ~1
    with pytest.raises(MazeError, match="missing cell"):
        Maze.from_dict(data)
    data = json.loads(generate_maze(8, 8, 1, "open", "lshape").to_json())
    data["mask"][3][4] = 1  # a cell next to the L that the walls (63) never connect
    with pytest.raises(MazeError, match="not connected"):
        Maze.from_dict(data)


# -- custom masks ---------------------------------------------------------------------------
def _bamax(args, cwd):
    return subprocess.run([sys.executable, "-m", "bamax.cli", *args], cwd=cwd, capture_output=True, text=True)


def test_text_and_png_masks_make_mazes(tmp_path):
    import imageio.v3 as iio

    (tmp_path / "plan.txt").write_text("#####..\n#..####\n#######\n")
    image = np.zeros((6, 9), dtype=np.uint8)
    image[1:5, 1:8] = 255
    image[2, 3:6] = 20  # a wall block in the middle of the floor plan
    iio.imwrite(tmp_path / "plan.png", image)
    for name in ("plan.txt", "plan.png"):
        out = _bamax(
            ["maze", "--mask", name, "--family", "rooms", "--seed", "2", "--out", "m.json", "--png", "m.png"], tmp_path
        )
        assert out.returncode == 0, out.stderr
        data = json.loads((tmp_path / "m.json").read_text())
        assert problems(data) == [] and data["shape"] == "custom"
        assert np.array_equal(np.array(data["mask"], bool), load_mask_file(tmp_path / name))
    assert load_mask_file(tmp_path / "plan.png").sum() == 4 * 7 - 3


@pytest.mark.parametrize(
    "text, why",
    [
        ("...\n...\n", "empty"),
        ("#.#\n", "disconnected"),
        ("..\n.#\n", "one cell"),
        ("", "empty"),
        ("#x\n", "not a cell"),
        ("##\n#\n", "same length"),
    ],
)
def test_bad_masks_exit_2_with_one_error_line(tmp_path, text, why):
    (tmp_path / "bad.txt").write_text(text)
    out = _bamax(["maze", "--mask", "bad.txt", "--out", "m.json"], tmp_path)
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and out.stderr.startswith("error:") and why in out.stderr
    assert not (tmp_path / "m.json").exists()


def test_mask_validation_in_python():
    with pytest.raises(MazeError, match="disconnected"):
        check_mask(np.array([[1, 0, 0, 1]]))
    assert check_mask(np.array([[1, 1], [0, 0]])).sum() == 2


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("shape", SHAPES)
def test_the_acceptance_command_writes_valid_files(tmp_path, family, shape):
    from bamax.cli import main

    assert (
        main(
            [
                "maze",
                "--family",
                family,
                "--shape",
                shape,
                "--size",
                "30",
                "--seed",
                "5",
                "--out",
                str(tmp_path / "m.json"),
            ]
        )
        == 0
    )
    data = json.loads((tmp_path / "m.json").read_text())
    assert data["format"] == "bamax-maze/2" and (data["family"], data["shape"]) == (family, shape)
    assert problems(data) == []

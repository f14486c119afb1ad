"""Untrusted input (issue 20, classes 5-8): hostile JSON and numbers, training values out of
range, the Python API's seeds/actions/masks, and images as masks."""

from __future__ import annotations

import json
import os
import re
import warnings

import numpy as np
import pytest

import bamax
from bamax.cli import main as cli_main
from bamax.core.untrusted import UntrustedFileError, json_depth, parse_json, read_bytes
from bamax.maze import Maze, generate_maze, load_mask_file


# -- the JSON layer (class 5) ----------------------------------------------------------------
@pytest.mark.parametrize(
    "text, message",
    [
        ("[" * 100_000, "nests brackets 100000 deep"),
        ('{"a": ' + "9" * 5000 + "}", "5000 digits"),
        ('{"a": -' + "9" * 21 + "}", "21 digits"),
        ("[1e999]", "too large for a float"),
        ("[NaN]", "NaN"),
        ("[Infinity]", "Infinity"),
        ("{", "not valid JSON"),
    ],
)
def test_hostile_json_is_one_clear_error(text, message):
    with pytest.raises(UntrustedFileError, match=message):
        parse_json(text, "the file")


def test_json_depth_ignores_brackets_inside_strings():
    assert json_depth(b'{"a": "[[[[", "b": ["\\"[[", 1]}') == 2
    assert parse_json('\ufeff{"a": [1, 2**0]}'.replace("2**0", "1"), "x") == {"a": [1, 1]}
    assert parse_json('{"big": 9223372036854775807}', "x") == {"big": 2**63 - 1}


def test_a_file_is_read_only_if_regular_and_small(tmp_path):
    with pytest.raises(UntrustedFileError, match="it is a folder"):
        read_bytes(tmp_path, "maze file", 100)
    with pytest.raises(UntrustedFileError, match="no such file"):
        read_bytes(tmp_path / "absent", "maze file", 100)
    big = tmp_path / "big.json"
    big.write_bytes(b" " * 101)
    with pytest.raises(UntrustedFileError, match="101 bytes; at most 100"):
        read_bytes(big, "maze file", 100)
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(UntrustedFileError, match="not a regular file"):  # never blocks on open
        read_bytes(fifo, "maze file", 100)


# -- maze files: family and shape labels (class 5) -------------------------------------------
def test_maze_files_of_every_shape_and_family_still_load(tmp_path):
    for family in ("paper", "perfect", "braid", "rooms", "open"):
        for shape in ("rect", "hexagon", "ring", "lshape", "blob"):
            maze = generate_maze(7, 7, 11, family, shape)
            maze.save(tmp_path / "m.json")
            loaded = Maze.load(tmp_path / "m.json")
            assert (loaded.family, loaded.shape) == (family, shape)
            assert np.array_equal(loaded.walls, maze.walls)


def test_the_family_names_of_the_reader_are_the_generators():
    from bamax.maze.families import FAMILIES
    from bamax.maze.types import FAMILY_NAMES

    assert FAMILY_NAMES == FAMILIES


@pytest.mark.parametrize(
    "edit, message",
    [
        ({"family": "spiral"}, "unknown maze family 'spiral'"),
        ({"shape": "donut"}, "unknown maze shape 'donut'"),
        ({"shape": "rect"}, "maze shape 'rect' contradicts the mask"),
        ({"shape": "hexagon"}, "maze shape 'hexagon' contradicts the mask"),
        ({"family": ["paper"]}, "must be a name"),
        ({"seed": 2**63}, "at most 2\\*\\*63 - 1"),
        ({"rows": "7"}, "rows must be an integer"),
    ],
)
def test_maze_files_with_wrong_labels_are_rejected(edit, message):
    data = {**generate_maze(7, 7, 3, "open", "lshape").to_dict(), **edit}
    with pytest.raises(bamax.BamaxError, match=message):
        Maze.from_dict(json.loads(json.dumps(data)))


def test_a_custom_mask_may_be_labelled_custom():
    mask = np.ones((4, 4), dtype=bool)
    mask[0, 0] = False
    data = generate_maze(4, 4, 2, mask=mask).to_dict()
    assert data["shape"] == "custom"
    assert Maze.from_dict(data).cell_count == 15


# -- results files (class 5; records reach the report only typed) ----------------------------
def test_a_record_of_the_wrong_type_names_its_line_and_field(tmp_path):
    from bamax.experiments.benchmark import read_results

    good = {
        "method": "dfs",
        "rows": 3,
        "cols": 3,
        "maze_seed": 1,
        "agents": 2,
        "run_seed": 0,
        "steps": 3,
        "completed": True,
        "backtracks": 0,
        "coverage": [2, 4, 6, 9],
        "lower_bound": 3,
    }
    path = tmp_path / "results.jsonl"
    path.write_text(json.dumps(good) + "\n" + json.dumps({**good, "steps": "many"}) + "\n")
    with pytest.raises(bamax.BamaxError, match="line 2: field 'steps' must be an integer, got 'many'"):
        read_results(path)
    path.write_text(json.dumps(good) + "\n" + json.dumps(good)[:-9] + "\n")  # a killed writer
    assert read_results(path) == [good]


# -- training values (class 6) ---------------------------------------------------------------
@pytest.mark.parametrize(
    "recipe, setting, message",
    [
        ("paper", "learning_rate=inf", "learning_rate must be a finite number"),
        ("paper", "learning_rate=-1", "learning_rate must be in \\(0, 1\\]"),
        ("paper", "target_update_interval=0", "target_update_interval must be in \\[1,"),
        ("paper", "seed=-1", "seed must be in \\[0, 2\\*\\*63 - 1\\]"),
        ("paper", "updates_per_step=-1", "updates_per_step must be in"),
        ("paper", "eps_start=5", "eps_start must be in \\[0, 1\\]"),
        ("paper", "eps_start=0.01", "eps_start \\(0.01\\) must be at least eps_end \\(0.05\\)"),
        ("paper", "gamma=nan", "gamma must be a finite number"),
        ("paper", "image_size=4096", "image_size must be in \\[16, 256\\]"),
        ("paper", "exploration_fraction=2", "exploration_fraction must be in"),
        ("bamax", "learning_rate=inf", "learning_rate must be a finite number"),
        ("bamax", "seed=-1", "seed must be in"),
        ("bamax", "hidden=0", "hidden must be in \\[1, 4096\\]"),
        ("bamax", "record_prob=nan", "record_prob must be a finite number"),
        ("bamax", "family=", "family must name at least one value"),
    ],
)
def test_bad_training_values_stop_before_any_file_is_written(tmp_path, capsys, recipe, setting, message):
    out = tmp_path / "run"
    code = cli_main(["train", "--recipe", recipe, "--set", setting, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1, err
    assert re.search(message, err), err
    assert not out.exists()


def test_every_numeric_training_field_has_a_range():
    import dataclasses

    from bamax.learner.paper.train import TRAIN_RANGES, TrainConfig

    numeric = {f.name for f in dataclasses.fields(TrainConfig) if f.type in ("int", "float")}
    assert numeric - set(TRAIN_RANGES) == {"size", "agents"}  # checked as grid and team


# -- the Python API (class 7) ----------------------------------------------------------------
@pytest.mark.parametrize("seed", [-1, "a", 1.5, 2**63, True, np.float64(2.0)])
def test_env_seeds_are_checked(seed):
    env = bamax.parallel_env(5, 5, num_agents=2)
    with pytest.raises(bamax.BamaxError, match="seed must be"):
        env.reset(seed=seed)
    venv = bamax.vector_env(2, 5, 5, num_agents=2)
    with pytest.raises(bamax.BamaxError, match="seed must be"):
        venv.reset(seed=seed)


def test_vector_env_seed_plus_env_index_stays_in_range():
    venv = bamax.vector_env(3, 5, 5, num_agents=2)
    with pytest.raises(bamax.BamaxError, match="2\\*\\*63 - 3"):
        venv.reset(seed=2**63 - 2)
    _, info = venv.reset(seed=2**63 - 3)
    assert info["maze_seed"].tolist() == [2**63 - 3, 2**63 - 2, 2**63 - 1]


@pytest.mark.parametrize("actions", [[0, 1], None, (0,), "E"])
def test_parallel_env_actions_must_be_a_dict(actions):
    env = bamax.parallel_env(5, 5, num_agents=2)
    env.reset(seed=0)
    with pytest.raises(bamax.BamaxError, match="actions must be a dict"):
        env.step(actions)


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.uint32, np.uint64, np.int8, np.int16, np.int32, np.int64])
def test_every_integer_dtype_is_an_action(dtype):
    venv = bamax.vector_env(2, 5, 5, num_agents=2)
    venv.reset(seed=4)
    reference = bamax.vector_env(2, 5, 5, num_agents=2)
    reference.reset(seed=4)
    actions = np.array([[0, 5], [3, 200 if np.iinfo(dtype).max >= 200 else 100]])
    got = venv.step(actions.astype(dtype))
    want = reference.step(actions.astype(np.int64))
    assert np.array_equal(got[1], want[1]) and np.array_equal(got[0]["agent_positions"], want[0]["agent_positions"])
    env = bamax.parallel_env(5, 5, num_agents=2)
    env.reset(seed=4)
    env.step({"agent_0": dtype(1), "agent_1": np.array(2, dtype=dtype)})


@pytest.mark.parametrize(
    "actions", [None, [[0, 1], [2]], np.zeros((2, 2)), np.zeros((2, 3), dtype=int), np.zeros((2, 2), dtype=bool)]
)
def test_vector_env_rejects_bad_action_arrays(actions):
    venv = bamax.vector_env(2, 5, 5, num_agents=2)
    venv.reset(seed=0)
    with pytest.raises(bamax.BamaxError, match="actions must be an integer array"):
        venv.step(actions)


@pytest.mark.parametrize(
    "mask, message",
    [
        (np.array([["1"] * 5] * 5), "dtype <U1"),
        (np.ones((5, 5)), "dtype float64"),
        (np.full((5, 5), 2), "only 0 and 1"),
        ([[1, 1], [1]], "2-D grid"),
    ],
)
def test_env_masks_must_be_bool_or_0_1(mask, message):
    with pytest.raises(bamax.BamaxError, match=message):
        bamax.parallel_env(5, 5, num_agents=2, mask=mask)


def test_an_int_mask_is_a_mask():
    mask = np.ones((5, 5), dtype=np.uint8)
    mask[0, 0] = 0
    env = bamax.parallel_env(5, 5, num_agents=2, mask=mask)
    env.reset(seed=0)
    assert not env.maze.exists.reshape(5, 5)[0, 0]


# -- images as masks (class 8) ---------------------------------------------------------------
def _png(tmp_path, name, pixels, **options):
    from PIL import Image

    path = tmp_path / name
    frames = [Image.fromarray(p) for p in pixels]
    frames[0].save(path, format="PNG", save_all=len(frames) > 1, append_images=frames[1:], **options)
    return path


def test_an_animated_png_is_rejected(tmp_path):
    frame = np.full((3, 4), 255, dtype=np.uint8)
    path = _png(tmp_path, "anim.png", [frame, frame])
    with pytest.raises(bamax.BamaxError, match="animated image \\(2 frames\\)"):
        load_mask_file(path)
    assert load_mask_file(_png(tmp_path, "one.png", [frame])).shape == (3, 4)


def test_a_huge_png_is_refused_from_its_header_without_a_warning(tmp_path, monkeypatch):
    from PIL import Image, ImageFile

    path = _png(tmp_path, "huge.png", [np.zeros((3000, 3000), dtype=np.uint8)])
    decoded = []
    monkeypatch.setattr(ImageFile.ImageFile, "load", lambda self: decoded.append(1))
    before = Image.MAX_IMAGE_PIXELS
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(bamax.BamaxError, match="more than 160000 pixels \\(from its header\\)"):
            load_mask_file(path)
        with pytest.raises(bamax.BamaxError, match="1x300 cells .* at most 200x200"):
            load_mask_file(_png(tmp_path, "wide.png", [np.zeros((1, 300), dtype=np.uint8)]))
    assert decoded == [] and Image.MAX_IMAGE_PIXELS == before


def test_a_palette_png_is_read_by_its_colours(tmp_path):
    from PIL import Image

    image = Image.new("P", (3, 2))
    image.putdata([0, 1, 1, 1, 1, 0])
    image.putpalette([0, 0, 0, 255, 255, 255])
    path = tmp_path / "palette.png"
    image.save(path)
    assert load_mask_file(path).tolist() == [[False, True, True], [True, True, False]]


def test_a_text_mask_with_a_byte_order_mark_is_read(tmp_path):
    path = tmp_path / "bom.txt"
    path.write_bytes("\ufeff###\n#.#\n".encode())
    assert load_mask_file(path).tolist() == [[True, True, True], [True, False, True]]


def test_a_folder_as_mask_is_a_folder(tmp_path, capsys):
    assert cli_main(["maze", "--mask", str(tmp_path), "--out", str(tmp_path / "m.json")]) == 2
    assert "is a folder" in capsys.readouterr().err

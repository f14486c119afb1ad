"""``bamax maze`` and ``bamax episode`` end to end: files per SPEC, bad input -> exit 2."""

import json
import os
import subprocess
import sys

import imageio.v3 as iio
import numpy as np
import pytest

from bamax.cli import main
from bamax.maze import Maze, generate_maze
from bamax.world.episode_file import check_episode, load_episode


def _run(args, cwd):
    """The real console entry point in a subprocess (what a user types)."""
    return subprocess.run(
        [sys.executable, "-m", "bamax.cli", *args], cwd=cwd, capture_output=True, text=True, timeout=120
    )


def _fails_cleanly(capsys, args):
    code = main(args)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, (args, err)
    assert len(lines) == 1 and lines[0].startswith("error: "), (args, err)
    assert "Traceback" not in err
    return lines[0]


def test_acceptance_commands_in_a_subprocess(tmp_path):
    maze = _run(["maze", "--size", "10", "--seed", "3", "--out", "m.json"], tmp_path)
    assert maze.returncode == 0, maze.stderr
    data = json.loads((tmp_path / "m.json").read_text())
    # SPEC section 9: a bamax-maze/2 file is the /1 fields plus family, shape and mask.
    assert set(data) == {"format", "rows", "cols", "walls", "seed", "family", "shape", "mask"}
    assert (data["format"], data["rows"], data["cols"], data["seed"]) == ("bamax-maze/2", 10, 10, 3)
    assert (data["family"], data["shape"], data["mask"]) == ("paper", "rect", [[1] * 10] * 10)
    assert Maze.from_dict(data) == generate_maze(10, 10, 3)

    episode = _run(
        ["episode", "--size", "20", "--seed", "7", "--method", "random", "--out", "e.json", "--gif", "e.gif"], tmp_path
    )
    assert episode.returncode == 0, episode.stderr
    assert len(episode.stdout.strip().splitlines()) == 1 and "random" in episode.stdout
    record = load_episode(tmp_path / "e.json")
    check_episode(record)
    assert (record["maze"]["rows"], record["maze"]["cols"], record["maze"]["seed"]) == (20, 20, 7)
    assert record["agents"] == 4 and record["method"] == "random"
    frames = iio.imread(tmp_path / "e.gif", index=None)
    assert frames.ndim == 4 and 2 <= len(frames) <= 300

    bad = _run(["episode", "--size", "0", "--method", "random"], tmp_path)
    assert bad.returncode == 2 and bad.stderr.startswith("error:") and len(bad.stderr.splitlines()) == 1


def test_maze_files_are_byte_identical_across_runs(tmp_path):
    for name in ("a.json", "b.json"):
        assert main(["maze", "--rows", "6", "--cols", "9", "--seed", "11", "--out", str(tmp_path / name)]) == 0
    assert (tmp_path / "a.json").read_bytes() == (tmp_path / "b.json").read_bytes()


def test_episode_from_a_maze_file_and_png(tmp_path, capsys):
    maze = generate_maze(7, 8, 5)
    maze.save(tmp_path / "m.json")
    out, png = tmp_path / "e.json", tmp_path / "e.png"
    assert (
        main(
            [
                "episode",
                "--maze",
                str(tmp_path / "m.json"),
                "--method",
                "random",
                "--agents",
                "2",
                "--run-seed",
                "4",
                "--max-steps",
                "30",
                "--out",
                str(out),
                "--png",
                str(png),
            ]
        )
        == 0
    )
    assert "wrote" in capsys.readouterr().out
    record = load_episode(out)
    check_episode(record)
    assert record["steps"] <= 30 and Maze.from_dict(record["maze"]) == maze
    assert iio.imread(png).shape[2] in (3, 4)
    # The same file without its seed starts from seed 0's starts (documented).
    data = maze.to_dict()
    del data["seed"]
    (tmp_path / "noseed.json").write_text(json.dumps(data))
    assert main(["episode", "--maze", str(tmp_path / "noseed.json"), "--method", "random", "--out", str(out)]) == 0
    check_episode(load_episode(out))


def _bad_maze_files(folder):
    walls = generate_maze(4, 4, 1).to_dict()
    asym = json.loads(json.dumps(walls))
    asym["walls"][1][1] ^= 1  # open/close side E of (1,1) only: its neighbour disagrees
    missing = {k: v for k, v in walls.items() if k != "walls"}
    files = {
        "asym.json": json.dumps(asym),
        "missing.json": json.dumps(missing),
        "broken.json": '{"format": "bam',
        "binary.json": "\x00\x01",
        "list.json": "[1, 2]",
    }
    for name, text in files.items():
        (folder / name).write_text(text)
    return {name: str(folder / name) for name in files}


BAD_EPISODE_ARGS = [
    ["--size", "0"],
    ["--size", "-3"],
    ["--size", "ten"],
    ["--size", "201"],
    ["--size", "1"],
    ["--rows", "5"],
    ["--size", "5", "--rows", "5", "--cols", "5"],
    ["--size", "5", "--agents", "0"],
    ["--size", "5", "--agents", "26"],
    ["--size", "5", "--agents", "2.5"],
    ["--size", "5", "--seed", "-1"],
    ["--size", "5", "--max-steps", "0"],
    ["--size", "5", "--run-seed", "x"],
    ["--size", "5", "--fail", "0@0"],
    ["--size", "5", "--fail", "zero@3"],
    ["--size", "5", "--fail", "9@3"],
    ["--size", "5", "--method", "no-such-method"],
    ["--maze", "does-not-exist.json"],
]


@pytest.mark.parametrize("args", BAD_EPISODE_ARGS, ids=" ".join)
def test_bad_episode_input_is_one_error_line(tmp_path, capsys, args):
    if "--method" not in args:
        args = args + ["--method", "random"]
    _fails_cleanly(capsys, ["episode", *args, "--out", str(tmp_path / "e.json")])
    assert not (tmp_path / "e.json").exists()


@pytest.mark.parametrize("name", ["asym.json", "missing.json", "broken.json", "binary.json", "list.json"])
def test_bad_maze_files_are_rejected(tmp_path, capsys, name):
    path = _bad_maze_files(tmp_path)[name]
    line = _fails_cleanly(capsys, ["episode", "--maze", path, "--method", "random"])
    words = {"asym.json": "symmetric", "missing.json": "walls", "broken.json": "JSON", "list.json": "object"}
    assert words.get(name, "") in line


@pytest.mark.parametrize(
    "args",
    [
        ["maze", "--size", "0", "--out", "m.json"],
        ["maze", "--size", "-3", "--out", "m.json"],
        ["maze", "--size", "4"],
        ["maze", "--size", "4", "--seed", "abc", "--out", "m.json"],
        ["episode", "--size", "5"],
        ["episode", "--size", "5", "--maze", "m.json", "--method", "random"],
        ["episode", "--maze", "m.json", "--seed", "2", "--method", "random"],
        ["nonsense"],
        [],
    ],
    ids=" ".join,
)
def test_other_bad_command_lines(tmp_path, capsys, args):
    generate_maze(3, 3, 0).save(tmp_path / "m.json")
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        _fails_cleanly(capsys, args)
    finally:
        os.chdir(cwd)


def test_unwritable_outputs_fail_before_running(tmp_path, capsys):
    folder_as_file = tmp_path / "plain"
    folder_as_file.write_text("x")
    for out in (tmp_path / "missing" / "e.json", tmp_path, folder_as_file / "e.json"):
        line = _fails_cleanly(capsys, ["episode", "--size", "6", "--method", "random", "--out", str(out)])
        assert "cannot write" in line
    _fails_cleanly(capsys, ["maze", "--size", "6", "--out", str(tmp_path / "missing" / "m.json")])
    _fails_cleanly(capsys, ["episode", "--size", "6", "--method", "random", "--gif", str(tmp_path / "no" / "a.gif")])


def test_a_failed_run_leaves_existing_outputs_intact(tmp_path, capsys):
    out, gif = tmp_path / "e.json", tmp_path / "e.gif"
    assert main(["episode", "--size", "6", "--method", "random", "--out", str(out), "--gif", str(gif)]) == 0
    before = out.read_bytes(), gif.read_bytes()
    for args in (["--agents", "0"], ["--agents", "99"], ["--method", "nope"], ["--fail", "9@2"]):
        full = ["episode", "--size", "6", "--method", "random", *args, "--out", str(out), "--gif", str(gif)]
        _fails_cleanly(capsys, full)
        assert (out.read_bytes(), gif.read_bytes()) == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp files left behind


def test_seed_defaults_to_zero(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    assert main(["episode", "--size", "5", "--method", "random", "--out", str(a)]) == 0
    assert main(["episode", "--size", "5", "--seed", "0", "--method", "random", "--out", str(b)]) == 0
    assert a.read_bytes() == b.read_bytes()
    assert np.array(load_episode(a)["maze"]["walls"]).shape == (5, 5)


def test_failed_agent_episode_ends_cleanly_and_replays(tmp_path):
    from bamax.world.episode_file import check_episode, load_episode

    out = tmp_path / "e.json"
    assert (
        main(
            [
                "episode",
                "--size",
                "8",
                "--seed",
                "2",
                "--method",
                "collab-dfs",
                "--fail",
                "0@4",
                "--fail",
                "2@1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    record = load_episode(out)
    check_episode(record)
    assert record["metrics"]["failures"] == [[0, 4], [2, 1]]
    assert record["positions"][-1][2] == record["positions"][0][2]  # failed at step 1: never moved


def test_version_is_the_packages():
    import tomllib
    from pathlib import Path

    import bamax

    project = tomllib.loads((Path(__file__).resolve().parent.parent / "pyproject.toml").read_text())["project"]
    assert bamax.__version__ == project["version"]
    assert _run(["--version"], cwd=".").stdout.strip() == f"bamax {project['version']}"

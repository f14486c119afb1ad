"""Bad input of every kind: one ``error:`` line, exit 2, nothing damaged, no code run (issue 5.3).

The CLI cases are benchmarks/bad_inputs.py's (the table of docs/errors.md), run
in-process here; one code-running checkpoint also runs in a real subprocess.
"""

from __future__ import annotations

import importlib.util
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bamax.cli import main
from bamax.core.errors import BamaxError, CheckpointError, MazeError

_SPEC = importlib.util.spec_from_file_location(
    "bad_inputs", Path(__file__).resolve().parent.parent / "benchmarks" / "bad_inputs.py"
)
bad_inputs = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(bad_inputs)


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bad")
    bad_inputs.make_files(folder)
    return folder


@pytest.mark.parametrize("what,argv", bad_inputs.CASES, ids=[c[0] for c in bad_inputs.CASES])
def test_cli_rejects_bad_input_with_one_error_line(what, argv, scratch, capsys, monkeypatch):
    monkeypatch.chdir(scratch)
    before = bad_inputs.fingerprint(scratch)
    capsys.readouterr()
    code = main(list(argv))
    err = capsys.readouterr().err
    assert bad_inputs.verdict(code, err, before, bad_inputs.fingerprint(scratch), scratch) == "", (code, err)


def test_a_code_running_checkpoint_never_runs_in_a_real_process(scratch):
    for name in ("exploit.pkl", "exploit.pt"):
        code, err = bad_inputs.run_case(["episode", "--size", "4", "--method", "bamax", "--checkpoint", name], scratch)
        assert code == 2 and err.startswith("error: ") and len(err.strip().splitlines()) == 1, err
        assert not (scratch / bad_inputs.MARKER).exists()


def test_the_exploit_is_real(tmp_path, monkeypatch):
    """Guard against a test that cannot fail: unpickling the crafted file does run code."""
    monkeypatch.chdir(tmp_path)
    pickle.loads(pickle.dumps(bad_inputs._Exploit())).close()
    assert (tmp_path / bad_inputs.MARKER).exists()


def test_checkpoint_loader_rejects_the_crafted_files(scratch):
    from bamax.models.checkpoint import load_policy

    for name in ("exploit.pkl", "exploit.pt", "random.safetensors", "truncated.safetensors", "wrongarch.safetensors"):
        with pytest.raises(CheckpointError):
            load_policy(scratch / name)
    assert not (scratch / bad_inputs.MARKER).exists()


# -- the Python API ----------------------------------------------------------------------
@pytest.mark.parametrize("rows,cols", [(0, 5), (5, -1), (1, 1), (201, 3), (2.5, 3), ("4", 4), (True, 4)])
def test_generate_maze_rejects_bad_shapes(rows, cols):
    from bamax.maze import generate_maze

    with pytest.raises(MazeError):
        generate_maze(rows, cols, 0)


@pytest.mark.parametrize("seed", [-1, 1.5, "7", None])
def test_generate_maze_rejects_bad_seeds(seed):
    from bamax.maze import generate_maze

    with pytest.raises(BamaxError):
        generate_maze(4, 4, seed)


def test_world_rejects_bad_arguments():
    from bamax.maze import generate_maze
    from bamax.world import World

    maze = generate_maze(3, 3, 1)
    cases = [
        lambda: World([], np.zeros((0, 1))),
        lambda: World([maze], np.array([[0, 0]])),  # shared start
        lambda: World([maze], np.array([[9]])),  # outside
        lambda: World([maze], np.zeros((1, 0))),  # no agents
        lambda: World([maze], np.arange(10).reshape(1, 10)),  # more agents than cells
        lambda: World([maze, generate_maze(3, 4, 1)], np.array([[0], [0]])),  # two shapes
        lambda: World([maze], np.array([[0]]), max_steps=0),
        lambda: World.from_seeds(3, 3, [1], 0),
    ]
    for make in cases:
        with pytest.raises(BamaxError):
            make()
    world = World([maze], np.array([[0]]))
    with pytest.raises(BamaxError):
        world.step(np.array([[6]]))


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(rows=0, cols=4),
        dict(rows=4, cols=4, num_agents=0),
        dict(rows=2, cols=2, num_agents=5),
        dict(rows=4, cols=4, max_steps=0),
        dict(rows=4, cols=4, render_mode="ansi"),
        dict(rows=300, cols=2),
        dict(rows=4, cols=4, obs_type="pixels"),
        dict(rows=4, cols=4, max_cycles=-1),
    ],
)
def test_parallel_env_rejects_bad_arguments(kwargs):
    import bamax

    with pytest.raises(BamaxError):
        env = bamax.parallel_env(**kwargs)
        env.reset(seed=0)


def test_bamax_errors_are_value_errors():
    assert issubclass(BamaxError, ValueError) and issubclass(MazeError, BamaxError)


def test_a_failed_maze_write_keeps_the_old_file(tmp_path):
    out = tmp_path / "m.json"
    assert main(["maze", "--size", "4", "--out", str(out)]) == 0
    before = out.read_bytes()
    assert main(["maze", "--size", "0", "--out", str(out)]) == 2
    assert main(["maze", "--size", "4", "--seed", "x", "--out", str(out)]) == 2
    assert out.read_bytes() == before


def test_console_script_prints_no_traceback(tmp_path):
    env = dict(os.environ)
    proc = subprocess.run(
        [sys.executable, "-m", "bamax.cli", "episode", "--maze", str(tmp_path / "none.json"), "--method", "dfs"],
        capture_output=True,
        text=True,
        env=env,
    )
    assert proc.returncode == 2 and proc.stderr.startswith("error: ") and "Traceback" not in proc.stderr


@pytest.mark.parametrize("what,code", bad_inputs.API_CASES, ids=[c[0] for c in bad_inputs.API_CASES])
def test_python_api_rejects_bad_input_with_bamax_error(what, code):
    assert bad_inputs.run_api_case(code).startswith("ok: "), bad_inputs.run_api_case(code)

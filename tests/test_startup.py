"""A fast start (issue 18, item 4): what a command imports, which kernels it loads, its collector.

Start-up is measured as whole processes by ``benchmarks/startup.py``; these tests hold the
properties those timings rest on, so that a change which breaks one fails here, not only
on a stopwatch.
"""

from __future__ import annotations

import gc
import json
import subprocess
import sys

import pytest

import bamax.cli
from bamax.cli import main

#: The whole-episode kernel of each compiled method family (the kernels a method plays).
EPISODE_KERNELS = {
    "bamax": "bamax.explorers.assigned_episodes.assigned_episodes",
    "collab-dfs": "bamax.explorers.classical._dfs_episodes",
    "collab-bfs": "bamax.explorers.classical._bfs_episodes",
    "nearest-frontier": "bamax.explorers.frontier_episodes.frontier_episodes",
}

#: Run in a fresh interpreter: ``report.py OUT METHOD...`` plays one episode per method, then
#: prints every bamax kernel that has a compiled or cache-loaded signature, and whether torch
#: was imported.
_EPISODE_THEN_REPORT = """
import json, sys
from bamax.cli import main
from numba.core.registry import CPUDispatcher
for method in sys.argv[2:]:
    assert main(["episode", "--size", "8", "--agents", "3", "--method", method, "--out", sys.argv[1]]) == 0
loaded = sorted({
    f"{value.py_func.__module__}.{value.py_func.__qualname__}"
    for name, module in list(sys.modules.items()) if name.startswith("bamax")
    for value in vars(module).values() if isinstance(value, CPUDispatcher) and value.signatures
})
print(json.dumps({"loaded": loaded, "torch": "torch" in sys.modules}))
"""


def _python(*args: str) -> str:
    done = subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def test_the_command_line_module_imports_no_numerics():
    """``bamax --help``, a bad flag and the parser need neither numpy nor numba (nor torch)."""
    code = (
        "import sys, bamax.cli, bamax.maze, bamax.maze.flags\n"
        "bamax.cli.build_parser()\n"
        "assert bamax.cli.main(['episode', '--size', '0']) == 2\n"
        "heavy = [m for m in ('numpy', 'numba', 'scipy', 'torch') if m in sys.modules]\n"
        "print(','.join(heavy) or 'none')\n"
    )
    assert _python("-c", code).strip() == "none"


def test_the_help_texts_names_are_the_generators_and_shapes():
    from bamax.maze.families import FAMILIES
    from bamax.maze.names import FAMILY_NAMES, SHAPE_NAMES
    from bamax.maze.shapes import SHAPES, shape_mask

    assert FAMILIES == FAMILY_NAMES
    assert SHAPES == SHAPE_NAMES
    for shape in SHAPE_NAMES:
        assert shape_mask(shape, 8, 8, 0).any()


def test_the_maze_package_loads_its_names_on_first_use():
    import bamax.maze
    from bamax.maze.families import generate_maze
    from bamax.maze.types import Maze

    assert bamax.maze.generate_maze is generate_maze and bamax.maze.Maze is Maze
    assert set(bamax.maze.__all__) <= set(dir(bamax.maze))
    with pytest.raises(AttributeError, match="no_such_name"):
        bamax.maze.no_such_name  # noqa: B018 - the attribute access is the test


def test_an_episode_loads_only_its_own_methods_kernels(tmp_path):
    """With a warm cache, ``bamax episode`` loads its method's episode kernel and none of
    another method's (each load costs start-up time); ``bamax`` never imports torch."""
    script = tmp_path / "report.py"
    script.write_text(_EPISODE_THEN_REPORT)
    out = str(tmp_path / "e.json")
    _python(str(script), out, "bamax", "collab-dfs")  # warm numba's cache: compiling marks callees too
    for method in ("bamax", "collab-dfs"):
        report = json.loads(_python(str(script), out, method).splitlines()[-1])
        loaded = set(report["loaded"])
        assert EPISODE_KERNELS[method] in loaded, loaded
        others = {kernel for name, kernel in EPISODE_KERNELS.items() if name != method}
        assert not loaded & others, loaded & others
        assert len(loaded) <= 8, loaded  # maze generation, one episode kernel, the replay
        assert not report["torch"]


@pytest.fixture
def restore_collector():
    """Undo what a command's own process does to the collector (this test process goes on)."""
    frozen_before = gc.get_freeze_count()
    yield frozen_before
    gc.unfreeze()
    gc.enable()


def test_a_commands_own_process_holds_the_collector_while_it_imports(tmp_path, monkeypatch, restore_collector):
    seen = {}
    real_import = bamax.cli.import_module

    def import_module(name):
        seen["importing"] = gc.isenabled()
        return real_import(name)

    monkeypatch.setattr(bamax.cli, "import_module", import_module)
    monkeypatch.setattr(sys, "argv", ["bamax", "maze", "--size", "6", "--out", str(tmp_path / "m.json")])
    assert main() == 0  # no arguments: the console script's call
    assert seen == {"importing": False}
    assert gc.isenabled()  # collected as usual after start-up, and left on at the end
    assert gc.get_freeze_count() > restore_collector  # start-up's objects frozen, so never walked again


def test_a_call_with_arguments_leaves_the_collector_alone(tmp_path, restore_collector):
    assert main(["maze", "--size", "6", "--out", str(tmp_path / "m.json")]) == 0
    assert gc.isenabled()
    assert gc.get_freeze_count() == restore_collector


def test_a_bad_command_line_still_ends_with_the_collector_on(monkeypatch, capsys, restore_collector):
    monkeypatch.setattr(sys, "argv", ["bamax", "episode", "--size", "0"])
    assert main() == 2
    assert capsys.readouterr().err.startswith("error: ")
    assert gc.isenabled()


#: Run in a fresh interpreter as the console script runs (``main()`` reads ``sys.argv``), then
#: report whether ``scipy.linalg`` was imported, and check that numba's BLAS and scipy.linalg
#: still work after the command.
_OWN_PROCESS_EPISODE = """
import json, sys
import numpy as np
from numba import njit
from bamax.cli import main
sys.argv = ["bamax", "episode", "--size", "8", "--agents", "3", "--method", "bamax", "--out", sys.argv[1]]
assert main() == 0
linalg_during_command = "scipy.linalg" in sys.modules
import scipy.linalg
product = njit(lambda a, b: np.dot(a, b))(np.ones((2, 3)), np.ones((3, 2)))
norm = njit(lambda a: np.linalg.norm(a))(np.full(4, 2.0))
print(json.dumps({"linalg": linalg_during_command, "dot": product.tolist(), "norm": norm,
                  "det": float(scipy.linalg.det(np.eye(3)))}))
"""


def test_a_commands_own_process_loads_numba_without_scipy_linalg(tmp_path):
    """The console script builds numba's context with its BLAS probe hidden (core/startup.py):
    scipy.linalg is not imported, the episode file is the one ``main([...])`` writes, and
    numba's BLAS calls and scipy.linalg work as usual afterwards."""
    script = tmp_path / "own.py"
    script.write_text(_OWN_PROCESS_EPISODE)
    report = json.loads(_python(str(script), str(tmp_path / "own.json")).splitlines()[-1])
    assert report == {"linalg": False, "dot": [[3.0, 3.0], [3.0, 3.0]], "norm": 4.0, "det": 1.0}
    argv = ["episode", "--size", "8", "--agents", "3", "--method", "bamax", "--out", str(tmp_path / "call.json")]
    assert main(argv) == 0
    assert (tmp_path / "own.json").read_bytes() == (tmp_path / "call.json").read_bytes()

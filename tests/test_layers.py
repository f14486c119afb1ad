"""The package's layers (scripts/import_graph.py): no import cycle, no import from a higher layer."""

import importlib.util
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parent.parent / "scripts" / "import_graph.py"
_SPEC = importlib.util.spec_from_file_location("import_graph", _PATH)
import_graph = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(import_graph)


@pytest.fixture(scope="module")
def graph():
    return import_graph.import_graph()


def test_every_module_is_in_a_layer(graph):
    assert len(graph) > 50  # the walk found the package
    for module in graph:
        import_graph.layer_of(module)  # raises for a module outside every layer


def test_no_import_cycle(graph):
    assert import_graph.cycles(graph) == []


def test_no_import_from_a_higher_layer(graph):
    assert import_graph.back_imports(graph) == []


def test_lazy_relative_and_by_name_imports_count(graph):
    assert "bamax.envs.pettingzoo_env" in graph["bamax"]  # imported inside parallel_env()
    assert "bamax.experiments.benchmark" in graph["bamax.cli"]  # the command table names it
    assert "bamax.explorers.classical" in graph["bamax.explorers"]  # the registry names it
    relative = "def f():\n    from ..cli import main\n"
    extra = import_graph.import_graph(extra={"bamax.search.bfs": relative})
    assert extra["bamax.search.bfs"] == {"bamax.cli"}


@pytest.mark.parametrize(
    "module, source, expected",
    [
        ("bamax.core.errors", "from bamax.cli import main\n", ("bamax.core.errors", "bamax.cli")),
        (
            "bamax.explorers.pocket",
            "def f():\n    from bamax.learner import rollouts\n",
            ("bamax.explorers.pocket", "bamax.learner.rollouts"),
        ),
        ("bamax.envs.sb3", "from bamax import parallel_env\n", ("bamax.envs.sb3", "bamax")),
    ],
)
def test_a_back_import_is_caught(module, source, expected):
    text = (import_graph.PACKAGE / (module.removeprefix("bamax.").replace(".", "/") + ".py")).read_text()
    graph = import_graph.import_graph(extra={module: text + source})
    assert expected in import_graph.back_imports(graph)


def test_a_cycle_is_caught():
    graph = import_graph.import_graph(extra={"bamax.maze.hexgrid": "from bamax.maze.types import Maze\n"})
    assert any(set(c) >= {"bamax.maze.hexgrid", "bamax.maze.types"} for c in import_graph.cycles(graph))

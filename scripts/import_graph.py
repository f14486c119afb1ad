"""The import graph of the ``bamax`` package, checked against its layers, and drawn.

Every import of a ``bamax`` module counts, at module level or inside a function (a lazy
import is still a dependency), and so does a ``"bamax.module:name"`` string that names an
object to load later (the explorer registry, the CLI's command table, the Gymnasium entry
point). ``tests/test_layers.py`` asserts that the graph has no cycle and that no module
imports from a layer above its own; ``docs/architecture.md`` shows the pictures this script
draws:

    python scripts/import_graph.py [--out docs]   # writes layers.png and modules.png
"""

from __future__ import annotations

import argparse
import ast
import re
from collections import Counter
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "bamax"

#: The layers, lowest first. A module may import from its own layer and the layers before it.
LAYERS: list[tuple[str, tuple[str, ...], str]] = [
    ("core", ("bamax.core",), "errors, atomic files, seeded tie-break keys, seed ranges"),
    ("maze", ("bamax.maze",), "hex geometry, shapes, families, the generator, the maze file"),
    ("world", ("bamax.world",), "the lockstep step rule, maps, metrics, the episode file"),
    ("viz", ("bamax.viz",), "pictures, GIFs, the window, the HTML viewer"),
    ("search", ("bamax.search",), "A*/BFS on the known graph, frontier searches, assignment"),
    ("features", ("bamax.features",), "the paper's observation, the move features"),
    ("models", ("bamax.models",), "the networks, checkpoints, shipped weights"),
    ("explorers", ("bamax.explorers",), "every method behind one interface"),
    ("runner", ("bamax.runner",), "plays one method on many mazes"),
    ("envs", ("bamax.envs",), "PettingZoo, Gymnasium, vector env, SB3, evaluation"),
    ("learner", ("bamax.learner",), "the two training recipes"),
    ("experiments", ("bamax.experiments",), "episode, benchmark, generalise, report, plots, Ray"),
    ("cli", ("bamax.cli", "bamax"), "the bamax command and the package's front door"),
]


#: A string naming an object to import later: the explorer registry, the CLI's commands, entry points.
_ENTRY_POINT = re.compile(r"^bamax(\.\w+)*:\w+$")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imported(node: ast.AST, module: str, is_package: bool, known: set[str]) -> set[str]:
    if isinstance(node, ast.Constant) and isinstance(node.value, str) and _ENTRY_POINT.match(node.value):
        return {node.value.partition(":")[0]}  # "bamax.module:name", loaded by name (registries, CLI)
    if isinstance(node, ast.Import):
        return {alias.name for alias in node.names}
    if not isinstance(node, ast.ImportFrom):
        return set()
    source = node.module or ""
    if node.level:  # relative: resolve against this module's package
        base = module.split(".") if is_package else module.split(".")[:-1]
        base = base[: len(base) - node.level + 1]
        source = ".".join(base + ([node.module] if node.module else []))
    found = set()
    for alias in node.names:  # ``from bamax.search import bfs`` imports the module bamax.search.bfs
        sub = f"{source}.{alias.name}"
        found.add(sub if sub in known else source)
    return found


def import_graph(package: Path = PACKAGE, extra: dict[str, str] | None = None) -> dict[str, set[str]]:
    """``{module: bamax modules it imports}`` for every module of ``package``.

    ``extra`` maps module names to source text that replaces (or adds) a module: the tests
    use it to show that a back-import is caught.
    """
    sources = {module_name(p): (p.read_text(encoding="utf-8"), p.name == "__init__.py") for p in package.rglob("*.py")}
    for name, text in (extra or {}).items():
        sources[name] = (text, sources.get(name, ("", False))[1])
    known = set(sources)
    graph = {}
    for module, (text, is_package) in sources.items():
        edges = set()
        for node in ast.walk(ast.parse(text)):
            edges |= {m for m in _imported(node, module, is_package, known) if m == "bamax" or m.startswith("bamax.")}
        graph[module] = edges - {module}
    return graph


def layer_of(module: str) -> int:
    """Index in :data:`LAYERS` of the layer that holds ``module`` (the longest matching prefix)."""
    best, best_len = -1, -1
    for index, (_, prefixes, _) in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best_len:
                best, best_len = index, len(prefix)
    if best < 0:
        raise ValueError(f"module {module} is in no layer; add it to LAYERS in scripts/import_graph.py")
    return best


def back_imports(graph: dict[str, set[str]]) -> list[tuple[str, str]]:
    """``(importer, imported)`` pairs where a module imports from a layer above its own."""
    return sorted((a, b) for a, targets in graph.items() for b in targets if layer_of(b) > layer_of(a))


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import cycles of ``graph`` (each as a list of modules), shortest first."""
    import networkx as nx

    g = nx.DiGraph([(a, b) for a, targets in graph.items() for b in targets])
    return sorted(nx.simple_cycles(g), key=len)


def layer_edges(graph: dict[str, set[str]]) -> Counter:
    """How many module imports run from each layer to each other layer."""
    return Counter(
        (LAYERS[layer_of(a)][0], LAYERS[layer_of(b)][0])
        for a, targets in graph.items()
        for b in targets
        if layer_of(a) != layer_of(b)
    )


def _pyplot():
    """matplotlib's pyplot on the Agg canvas (files only, no display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def draw_layers(graph: dict[str, set[str]], path: Path) -> None:
    """A layer-by-layer matrix: how many imports each layer (row) makes into each (column).

    Rows run from the top layer down, columns from the lowest layer up, so with no back-import
    every count lies left of the diagonal of same-layer cells (grey).
    """
    plt = _pyplot()
    import numpy as np

    names = [name for name, _, _ in LAYERS]
    n = len(names)
    counts = np.zeros((n, n), dtype=int)
    for (a, b), k in layer_edges(graph).items():
        counts[names.index(a), names.index(b)] = k
    modules = Counter(LAYERS[layer_of(m)][0] for m in graph)
    fig, ax = plt.subplots(figsize=(11, 7.5))
    shown = np.where(counts > 0, np.log1p(counts), np.nan)[::-1]
    ax.imshow(shown, cmap="Blues", vmin=0, vmax=np.log1p(counts.max()) * 1.3)
    for i in range(n):
        for j in range(n):
            k = counts[n - 1 - i, j]
            if k:
                ax.text(j, i, str(k), ha="center", va="center", fontsize=9)
            if j == n - 1 - i:
                ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, fc="0.85", ec="none"))
    ax.set_xticks(range(n), names, rotation=45, ha="right")
    ax.set_yticks(range(n), [f"{name} ({modules[name]}): {job}" for name, _, job in LAYERS][::-1])
    ax.set_xlabel("imported layer (lowest first)")
    ax.set_title(
        "imports between bamax's layers (modules per layer in brackets);\n"
        "a row imports from the columns it has counts in - always a lower layer, left of the grey diagonal",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def draw_modules(graph: dict[str, set[str]], path: Path) -> None:
    """Every module, one row per layer (lowest at the bottom), an arrow per import."""
    plt = _pyplot()

    rows: dict[int, list[str]] = {}
    for module in sorted(graph):
        rows.setdefault(layer_of(module), []).append(module)
    pos = {}
    for layer, modules in rows.items():
        for j, module in enumerate(modules):
            pos[module] = ((j + 0.5) / len(modules), layer)
    fig, ax = plt.subplots(figsize=(16, 12))
    for a, targets in graph.items():
        for b in targets:
            (x0, y0), (x1, y1) = pos[a], pos[b]
            ax.annotate(
                "",
                xy=(x1, y1),
                xytext=(x0, y0),
                arrowprops=dict(arrowstyle="-|>", color="0.7", lw=0.5, shrinkA=6, shrinkB=6, alpha=0.7),
            )
    for module, (x, y) in pos.items():
        label = module.removeprefix("bamax.") or "bamax"
        ax.text(
            x,
            y,
            label,
            ha="center",
            va="center",
            fontsize=7,
            bbox=dict(boxstyle="round,pad=0.25", fc="#e9f0f7", ec="0.5", lw=0.5),
        )
    for i, (name, _, _) in enumerate(LAYERS):
        ax.text(-0.02, i, name, ha="right", va="center", fontsize=10, weight="bold")
    ax.set_xlim(-0.12, 1.02)
    ax.set_ylim(-0.6, len(LAYERS) - 0.4)
    ax.axis("off")
    ax.set_title("bamax modules by layer (lowest at the bottom); every arrow is an import", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs", help="folder for layers.png and modules.png (default docs)")
    args = parser.parse_args()
    graph = import_graph()
    problems = [f"cycle: {' -> '.join(c)}" for c in cycles(graph)]
    problems += [f"back-import: {a} -> {b}" for a, b in back_imports(graph)]
    out = Path(args.out)
    draw_layers(graph, out / "layers.png")
    draw_modules(graph, out / "modules.png")
    edges = sum(len(t) for t in graph.values())
    pictures = f"{out / 'layers.png'}, {out / 'modules.png'}"
    print(f"{len(graph)} modules, {edges} imports, {len(problems)} problems; wrote {pictures}")
    for line in problems:
        print(line)


if __name__ == "__main__":
    main()

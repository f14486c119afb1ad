"""``bamax generalise``: how each method generalises beyond the paper's mazes.

Runs every method on the same mazes of every family x shape x team size (one
``bamax benchmark`` sweep, :func:`bamax.experiments.benchmark.run_sweep`, so its
``results.jsonl`` can be resumed, merged and replayed like any benchmark's) and writes,
from the records alone:

``generalisation.md``
    per cell (family, shape, team size): mean steps and steps / lower bound of every
    method; the best **baseline** of the cell (lowest mean steps among the methods
    that are not learned: not ``bamax``, ``bamax-paper`` or ``bamax-no-backtrack``); and each other method's paired
    difference to it, ``steps(method) - steps(best baseline)`` over the same mazes,
    with a 95% bootstrap CI (:func:`bamax.experiments.report.mean_ci`) and how often it
    was faster / slower. Then the rank table of the heat map.
``generalisation.json``
    the same numbers, machine-readable.
``rank_heatmap.png``
    one panel per method: its rank (1 = best) in each family x team size, ranked by the
    mean of steps / lower bound over all shapes' episodes of that family and team size
    (the ratio puts shapes of different sizes on one scale).

Defaults (a study that runs in about 10 minutes on 2 cores): G20, 20 mazes per cell,
every family and built-in shape, teams of 1, 4 and 16, every default benchmark method.
"""

from __future__ import annotations

import json
from argparse import Namespace
from collections import defaultdict
from pathlib import Path

import numpy as np

from bamax.core.conditions import UNLIMITED_RANGE
from bamax.core.files import atomic_write_bytes, atomic_write_text, check_output_folder, ensure_dir
from bamax.experiments import report
from bamax.experiments.benchmark import OUTPUT_NAMES, run_sweep
from bamax.explorers.learned import LEARNED

FORMAT = "bamax-generalisation/1"
DEFAULT_AGENTS = (1, 4, 16)
DEFAULT_SIZE = 20
DEFAULT_MAZES = 20


def is_baseline(method: str) -> bool:
    return method not in LEARNED


def _cells(records) -> dict:
    cells: defaultdict[tuple, defaultdict[str, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for r in report.sort_records(records):
        cells[report.maze_kind(r) + (r["agents"],)][r["method"]].append(r)
    return cells


def cell_summary(key: tuple, by_method: dict) -> dict:
    """Means, the best baseline and paired differences of one (family, shape, agents) cell."""
    family, shape, agents = key
    methods = sorted(by_method, key=report.method_rank)
    means = {m: float(np.mean([r["steps"] for r in by_method[m]])) for m in methods}
    rows = [
        {
            "method": m,
            "episodes": len(by_method[m]),
            "completion_rate": report._round(np.mean([r["completed"] for r in by_method[m]])),
            "steps": report._round(means[m]),
            "ratio_to_lower_bound": report._round(np.mean([report.ratio_to_bound(r) for r in by_method[m]])),
        }
        for m in methods
    ]
    baselines = [m for m in methods if is_baseline(m)]
    best = min(baselines, key=lambda m: (means[m], report.method_rank(m))) if baselines else None
    paired = []
    if best is not None:
        for m in methods:
            if m == best:
                continue
            p = report.paired_comparison(m, best, by_method[m], by_method[best])
            if p is not None:
                paired.append(p)
    return {
        "family": family,
        "shape": shape,
        "agents": agents,
        "best_baseline": best,
        "methods": rows,
        "paired": paired,
    }


def rank_table(records) -> dict:
    """``{method: {(family, agents): rank}}`` by mean steps / lower bound over all shapes."""
    ratios: defaultdict[tuple, defaultdict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for r in records:
        ratios[(report.maze_kind(r)[0], r["agents"])][r["method"]].append(report.ratio_to_bound(r))
    ranks: defaultdict[str, dict[tuple, int]] = defaultdict(dict)
    for cell, by_method in ratios.items():
        order = sorted(by_method, key=lambda m: (np.mean(by_method[m]), report.method_rank(m)))
        for rank, method in enumerate(order, start=1):
            ranks[method][cell] = rank
    return ranks


def summarise(records) -> dict:
    report.check_one_condition(records)  # (run_sweep's resume check holds it for its own runs)
    cells = _cells(records)
    ranks = rank_table(records)
    return {
        "format": FORMAT,
        "episodes": len(records),
        "cells": [cell_summary(key, by_method) for key, by_method in cells.items()],
        "ranks": {
            m: [{"family": f, "agents": k, "rank": rank} for (f, k), rank in sorted(cell.items())]
            for m, cell in ranks.items()
        },
    }


# -- the report -------------------------------------------------------------------------------
def _diff(p: dict) -> str:
    stat = {"mean": p["mean_difference"], "ci_low": p["ci_low"], "ci_high": p["ci_high"]}
    return f"{report._cell(stat)} ({p['faster']}/{p['slower']})"


def to_markdown(summary: dict, families, agents, methods) -> str:
    lines = [
        "# Generalisation study",
        "",
        f"{summary['episodes']} episodes. Steps: mean simulation steps; "
        "ratio: mean steps / layered lower bound; Δ best: paired mean of steps(method) − steps(best "
        "baseline of the cell) over the same mazes [95% bootstrap CI] (faster/slower); "
        "`*` marks the cell's best baseline, `!` a method that missed the cap in some episode.",
        "",
    ]
    lines += [
        "## Method rank per family × team size",
        "",
        "Rank by mean steps / lower bound over every shape's episodes (1 = best).",
        "",
    ]
    rank_of = {m: {(r["family"], r["agents"]): r["rank"] for r in rows} for m, rows in summary["ranks"].items()}
    header = ["Method"] + [f"{f} k={k}" for f in families for k in agents]
    body = [
        [report._label(m)] + [str(rank_of.get(m, {}).get((f, k), "—")) for f in families for k in agents]
        for m in methods
    ]
    lines += report._table(header, body) + [""]
    for cell in summary["cells"]:
        lines += [f"## {cell['family']} · {cell['shape']} · {cell['agents']} agents", ""]
        paired = {p["method"]: p for p in cell["paired"]}
        body = []
        for row in cell["methods"]:
            name = report._label(row["method"]) + (" *" if row["method"] == cell["best_baseline"] else "")
            name += " !" if row["completion_rate"] < 1 else ""
            p = paired.get(row["method"])
            body.append(
                [
                    name,
                    report._fmt(row["steps"]),
                    report._fmt(row["ratio_to_lower_bound"]),
                    "—" if p is None else _diff(p),
                ]
            )
        lines += report._table(["Method", "Steps", "Ratio", "Δ best baseline"], body) + [""]
    return "\n".join(lines).rstrip() + "\n"


def save_heatmap(summary: dict, families, agents, methods, path: Path) -> None:
    """One panel per method, family (rows) x team size (columns), coloured by rank."""
    from io import BytesIO

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    rank_of = {m: {(r["family"], r["agents"]): r["rank"] for r in rows} for m, rows in summary["ranks"].items()}
    cols = min(4, len(methods))
    rows = -(-len(methods) // cols)
    fig = Figure(figsize=(2.6 * cols + 1, 2.3 * rows + 0.6), dpi=120)
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    worst = len(methods)
    image = None
    for ax, method in zip(axes, methods):
        grid = np.array([[rank_of.get(method, {}).get((f, k), np.nan) for k in agents] for f in families], float)
        image = ax.imshow(grid, cmap="RdYlGn_r", vmin=1, vmax=worst, aspect="auto")
        for (i, j), value in np.ndenumerate(grid):
            if np.isfinite(value):
                ax.text(j, i, f"{int(value)}", ha="center", va="center", fontsize=8)
        ax.set_title(method, fontsize=8)
        ax.set_xticks(range(len(agents)), [str(k) for k in agents], fontsize=7)
        ax.set_yticks(range(len(families)), families, fontsize=7)
        ax.set_xlabel("agents", fontsize=7)
    for ax in axes[len(methods) :]:
        ax.set_visible(False)
    fig.subplots_adjust(hspace=0.55, wspace=0.45)
    fig.suptitle("Method rank (1 = best, by mean steps / lower bound) per family × team size", fontsize=9)
    if image is not None:
        fig.colorbar(image, ax=list(axes[: len(methods)]), shrink=0.8, label="rank")
    buffer = BytesIO()
    fig.savefig(buffer, format="png")
    atomic_write_bytes(path, buffer.getvalue())


#: The files this study writes besides the sweep's.
STUDY_OUTPUTS = ("generalisation.md", "generalisation.json", "rank_heatmap.png")


def main(args) -> int:
    from bamax.maze.families import FAMILIES
    from bamax.maze.shapes import SHAPES

    # This study's own files too are checked before the sweep runs (and writes results.jsonl).
    check_output_folder(args.out, OUTPUT_NAMES + STUDY_OUTPUTS, [args.checkpoint])
    sweep = Namespace(
        methods=args.methods,
        sizes=[args.size],
        mazes=args.mazes,
        agents=args.agents,
        seed=args.seed,
        out=args.out,
        workers=args.workers,
        checkpoint=args.checkpoint,
        resume=args.resume,
        shard=None,
        family=args.family or ",".join(FAMILIES),
        shape=args.shape or ",".join(SHAPES),
        mask=None,
        max_steps=args.max_steps,
        stall=getattr(args, "stall", None),
        comm_range=getattr(args, "comm_range", UNLIMITED_RANGE),
    )
    records = run_sweep(sweep)
    out = ensure_dir(args.out)
    summary = summarise(records)
    families = [f for f in FAMILIES if any(c["family"] == f for c in summary["cells"])]
    agents = sorted({c["agents"] for c in summary["cells"]})
    methods = sorted({r["method"] for r in records}, key=report.method_rank)
    text = to_markdown(summary, families, agents, methods)
    atomic_write_text(out / "generalisation.md", text)
    atomic_write_text(out / "generalisation.json", json.dumps(summary, indent=1) + "\n")
    save_heatmap(summary, families, agents, methods, out / "rank_heatmap.png")
    rank_part = text.split("\n## ")[1]
    print("## " + rank_part.rstrip())
    print(f"wrote {out / 'generalisation.md'}, {out / 'generalisation.json'}, {out / 'rank_heatmap.png'}")
    return 0

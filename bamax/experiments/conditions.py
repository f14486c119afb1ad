"""``bamax conditions``: every method under every condition of SPEC section 10 (issue 21's study).

A condition is one communication range ``R`` and one stall probability ``P``. The study
runs one ``bamax benchmark`` sweep per condition (:func:`bamax.experiments.benchmark.plan_sweep`),
each into its own subfolder of ``--out`` (one folder, one condition, as the benchmark
requires: ``R2-P0.1/results.jsonl``, ``summary.json``, ``table.md``), so every condition
can be resumed, reported and replayed on its own. The units of all conditions run in one
worker pool, longest first, under one progress bar (a pool per condition would leave a
worker idle at the end of each). Then, from the records alone, it writes into ``--out``:

``conditions.md``
    per grid size: mean steps [95% bootstrap CI] per method x (R, P) (the numbers of each
    condition's own ``summary.json``: :func:`bamax.experiments.report.summarize`); the
    complete / unreachable / capped episodes; and per (size, R, P) the best method and
    ``bamax``'s paired difference to the best *other* method (:data:`report.FOCUS`
    against every method, from the same summary), i.e. where ``bamax`` is not first and
    by how much.
``conditions.json``
    the same numbers, machine-readable (``bamax-conditions/1``).
``conditions.png``
    mean steps against R, one line per method, one panel per size x P; ``inf`` drawn at
    the right end of the axis, labelled.

Defaults (the study of docs/conditions.md, about 15 minutes on 2 cores): G20 and G40,
``R`` in 0, 1, 2, 4, 8, inf, ``P`` in 0, 0.1, 0.3, 4 agents, the first
:data:`DEFAULT_MAZES` evaluation mazes, every default benchmark method plus
``pocket-assigned`` (the network's ablation).
"""

from __future__ import annotations

import json
import math
import os
import sys
from argparse import Namespace
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from bamax.core.conditions import UNLIMITED_RANGE, check_comm_range, check_stall
from bamax.core.errors import BamaxError
from bamax.core.files import atomic_write_text, check_output_folder, ensure_dir
from bamax.experiments import benchmark, report

FORMAT = "bamax-conditions/1"
DEFAULT_SIZES = (20, 40)
DEFAULT_RANGES = "0,1,2,4,8,inf"
DEFAULT_STALLS = "0,0.1,0.3"
#: Mazes per size of the default study: what fits 15 minutes on the 2-core machine (docs/conditions.md).
DEFAULT_MAZES = 20
#: Run besides the default benchmark methods: the network's ablation (docs/learner.md).
EXTRA_METHODS = ("pocket-assigned",)
#: The files this study writes in ``--out`` itself (each condition's are the benchmark's).
STUDY_OUTPUTS = ("conditions.md", "conditions.json", "conditions.png")

Condition = tuple  # (comm_range, stall): int or "inf", float


# -- the conditions ---------------------------------------------------------------------
def _items(text: str, flag: str) -> list[str]:
    items = [t.strip() for t in text.split(",")]
    if not text.strip() or any(not t for t in items):
        raise BamaxError(f"{flag} must be a comma-separated list of values, got {text[:60]!r}")
    return items


def range_rank(comm_range: int | str) -> float:
    """Order of ranges: the integers, then ``inf``."""
    return math.inf if comm_range == UNLIMITED_RANGE else float(comm_range)


def parse_ranges(text: str) -> list[int | str]:
    """``--ranges``: integers ``>= 0`` and ``inf`` (SPEC section 10), sorted, each once."""
    values = set()
    for item in _items(text, "--ranges"):
        try:
            values.add(check_comm_range(item))
        except BamaxError as exc:
            raise BamaxError(f"--ranges: {exc}") from None
    return sorted(values, key=range_rank)


def parse_stalls(text: str) -> list[float]:
    """``--stalls``: probabilities ``0 <= P < 1`` (SPEC section 10), sorted, each once."""
    values = set()
    for item in _items(text, "--stalls"):
        try:
            number = float(item)
        except ValueError:
            raise BamaxError(f"--stalls: {item[:40]!r} is not a number 0 <= P < 1") from None
        try:
            values.add(check_stall(number))
        except BamaxError as exc:
            raise BamaxError(f"--stalls: {exc}") from None
    return sorted(values)


def stall_text(stall: float) -> str:
    """``P`` as written in folder names and tables: the shortest text that reads back as the
    same float (``0``, ``0.1``, ``0.10000001``: two probabilities never share a folder)."""
    text = repr(float(stall))
    return text[:-2] if text.endswith(".0") else text


def condition_folder(comm_range: int | str, stall: float) -> str:
    """The subfolder of one condition: ``R2-P0.1``, ``Rinf-P0``."""
    return f"R{comm_range}-P{stall_text(stall)}"


def study_methods(args) -> list[str]:
    """``--methods``, else every default benchmark method and :data:`EXTRA_METHODS`."""
    if args.methods:
        return benchmark.choose_methods(Namespace(methods=args.methods, checkpoint=args.checkpoint))
    defaults = benchmark.choose_methods(Namespace(methods=None, checkpoint=args.checkpoint))
    return defaults + [m for m in EXTRA_METHODS if m not in defaults]


def sweep_args(args, methods: list[str], condition: Condition) -> Namespace:
    """The ``bamax benchmark`` arguments of one condition (its own subfolder of ``--out``).

    ``workers=1`` plans each (method, size) as one lockstep batch of all its mazes (fewer,
    larger units: the per-step cost is shared by more mazes); the study's pool spreads
    the many units of all conditions over the workers.
    """
    comm_range, stall = condition
    return Namespace(
        methods=",".join(methods),
        sizes=args.sizes,
        mazes=args.mazes,
        agents=args.agents,
        seed=args.seed,
        out=str(Path(args.out) / condition_folder(comm_range, stall)),
        workers=1,
        checkpoint=args.checkpoint,
        resume=args.resume,
        shard=None,
        family=None,
        shape=None,
        mask=None,
        max_steps=None,
        stall=stall,
        comm_range=comm_range,
        ray=None,
    )


# -- running ----------------------------------------------------------------------------
def unit_order(unit: benchmark.Unit) -> tuple:
    """Longest first: larger grids, and at one grid a finite range (played step by step)
    before ``inf`` (compiled), so the pool ends on short units."""
    return (-unit.cost, unit.comm_range == UNLIMITED_RANGE)


def run_conditions(args, conditions: list[Condition], methods: list[str]) -> dict:
    """Plan every condition's sweep, run all their units in one pool, and return
    ``{condition: records}`` (each condition's ``results.jsonl`` written)."""
    from tqdm import tqdm

    plans = {c: benchmark.plan_sweep(sweep_args(args, methods, c)) for c in conditions}
    units = sorted((u for plan in plans.values() for u in plan.units), key=unit_order)
    kept = sum(len(plan.kept) for plan in plans.values())
    episodes = sum(plan.episodes for plan in plans.values())
    if kept:
        benchmark.note(f"resuming: {kept} episodes already recorded, {episodes} to run")
    workers = args.workers or os.cpu_count() or 1
    pool = benchmark.start_pool(min(workers, len(units)))
    with ExitStack() as stack:
        bar = stack.enter_context(tqdm(total=episodes, unit="episode", file=sys.stderr, desc="conditions"))
        sinks = {
            c: benchmark.RecordSink(plan, stack.enter_context(open(plan.partial_path, "a")), bar)
            for c, plan in plans.items()
        }
        try:
            benchmark.execute(units, pool, lambda records: sinks[report.condition(records[0])](records))
        except KeyboardInterrupt:
            benchmark.note(f"interrupted: finished episodes are in {args.out}/*/{benchmark.PARTIAL}; use --resume")
            raise
    return {c: benchmark.finish_sweep(plan, sinks[c]) for c, plan in plans.items()}


def report_condition(records: list[dict], out: Path) -> dict:
    """One condition's ``summary.json`` and ``table.md`` (``bamax benchmark``'s, without its
    coverage plots); returns the summary."""
    summary, table = benchmark.build_report(records)
    atomic_write_text(out / "summary.json", report.summary_json(summary))
    atomic_write_text(out / "table.md", table)
    return summary


# -- the study's numbers ----------------------------------------------------------------
def end_counts(records: list[dict]) -> dict:
    """``{(method, rows, cols): {complete, unreachable, capped}}`` episodes."""
    counts: dict[tuple, dict[str, int]] = {}
    for r in records:
        row = counts.setdefault((r["method"], r["rows"], r["cols"]), {"complete": 0, "unreachable": 0, "capped": 0})
        reason = r.get("end_reason", "complete" if r["completed"] else "cap")
        row["capped" if reason == "cap" else reason] += 1
    return counts


def condition_cells(condition: Condition, summary: dict, records: list[dict]) -> list[dict]:
    """One row per (method, grid) of a condition: its steps (mean and CI, as in the
    condition's ``summary.json``) and how its episodes ended."""
    counts = end_counts(records)
    comm_range, stall = condition
    return [
        {
            "rows": g["rows"],
            "cols": g["cols"],
            "comm_range": comm_range,
            "stall": stall,
            "method": g["method"],
            "episodes": g["episodes"],
            "steps": g["steps"],
            "completion_rate": g["completion_rate"],
            **counts[(g["method"], g["rows"], g["cols"])],
        }
        for g in summary["groups"]
    ]


def leader(cells: list[dict], paired: list[dict]) -> dict:
    """The best method of one (grid, R, P) and where :data:`report.FOCUS` stands: its rank and
    its paired difference to the best other method (from the condition's summary)."""
    ranked = sorted(cells, key=lambda c: (c["steps"]["mean"], report.method_rank(c["method"])))
    first = ranked[0]
    out = {k: first[k] for k in ("rows", "cols", "comm_range", "stall")}
    out.update(best=first["method"], best_steps=first["steps"]["mean"])
    order = [c["method"] for c in ranked]
    if report.FOCUS not in order or len(order) < 2:
        return out | {"focus": None}
    rival = next(c for c in ranked if c["method"] != report.FOCUS)
    pair = next(
        (p for p in paired if p["method"] == report.FOCUS and p["reference"] == rival["method"]),
        None,
    )
    focus = {
        "method": report.FOCUS,
        "rank": order.index(report.FOCUS) + 1,
        "steps": next(c for c in ranked if c["method"] == report.FOCUS)["steps"]["mean"],
        "best_other": rival["method"],
        "best_other_steps": rival["steps"]["mean"],
        "paired": None if pair is None else {k: pair[k] for k in _PAIR_FIELDS},
    }
    return out | {"focus": focus}


_PAIR_FIELDS = ("pairs", "mean_difference", "ci_low", "ci_high", "faster", "slower")


def summarise(results: dict, summaries: dict, meta: dict) -> dict:
    """The study's numbers (``conditions.json``) from each condition's records and summary."""
    cells, leaders = [], []
    for condition, records in results.items():
        summary = summaries[condition]
        these = condition_cells(condition, summary, records)
        cells += these
        for grid in sorted({(c["rows"], c["cols"]) for c in these}):
            at = [c for c in these if (c["rows"], c["cols"]) == grid]
            paired = [p for p in summary["paired"] if (p["rows"], p["cols"]) == grid]
            leaders.append(leader(at, paired))
    known = {
        condition_folder(*c): s["known_by_all"] for c, s in summaries.items() if "known_by_all" in s
    }  # (finite ranges only)
    episodes = sum(len(r) for r in results.values())
    return {"format": FORMAT, **meta, "episodes": episodes, "cells": cells, "leaders": leaders, "known_by_all": known}


# -- conditions.md ----------------------------------------------------------------------
def _steps_cell(cell: dict | None) -> str:
    if cell is None:
        return "—"
    return report._cell(cell["steps"], capped=cell["capped"] > 0)


def _size_section(rows: int, cols: int, study: dict) -> list[str]:
    cells = {
        (c["method"], c["comm_range"], c["stall"]): c for c in study["cells"] if (c["rows"], c["cols"]) == (rows, cols)
    }
    ranges, stalls = study["ranges"], study["stalls"]
    methods = [m for m in study["methods"] if any(k[0] == m for k in cells)]
    grid = report.grid_label(rows, cols)
    out = [f"## {grid}", ""]
    for stall in stalls:
        out += [f"### {grid}: mean steps, P = {stall_text(stall)}", ""]
        body = [[report._label(m)] + [_steps_cell(cells.get((m, r, stall))) for r in ranges] for m in methods]
        out += report._table(["Method"] + [f"R = {r}" for r in ranges], body) + [""]
    out += [
        f"### {grid}: episodes complete / unreachable / capped",
        "",
        "Capped: stopped at the step cap with cells unexplored (`>` before a mean above).",
        "",
    ]
    body = []
    for m in methods:
        for stall in stalls:
            row = [cells.get((m, r, stall)) for r in ranges]
            body.append(
                [f"{report._label(m)}, P = {stall_text(stall)}"]
                + ["—" if c is None else f"{c['complete']}/{c['unreachable']}/{c['capped']}" for c in row]
            )
    out += report._table(["Method"] + [f"R = {r}" for r in ranges], body) + [""]
    return out + _leader_section(grid, rows, cols, study)


def _leader_section(grid: str, rows: int, cols: int, study: dict) -> list[str]:
    leaders = [x for x in study["leaders"] if (x["rows"], x["cols"]) == (rows, cols)]
    out = [
        f"### {grid}: the best method, and {report.FOCUS} against the best other method",
        "",
        f"Δ: paired mean of steps({report.FOCUS}) − steps(best other method) over the same mazes "
        f"[95% bootstrap CI] (mazes where {report.FOCUS} was faster / slower); negative: {report.FOCUS} first.",
        "",
    ]
    body = []
    for x in leaders:
        f = x["focus"]
        if f is None:
            body.append(
                [str(x["comm_range"]), stall_text(x["stall"]), x["best"], report._fmt(x["best_steps"])] + ["—"] * 4
            )
            continue
        p = f["paired"]
        diff = "—"
        if p is not None:
            stat = {"mean": p["mean_difference"], "ci_low": p["ci_low"], "ci_high": p["ci_high"]}
            diff = f"{report._cell(stat)} ({p['faster']}/{p['slower']})"
        body.append(
            [str(x["comm_range"]), stall_text(x["stall"]), x["best"], report._fmt(x["best_steps"]), str(f["rank"])]
            + [report._fmt(f["steps"]), f"{f['best_other']} ({report._fmt(f['best_other_steps'])})", diff]
        )
    header = ["R", "P", "best", "its steps", f"{report.FOCUS} rank", f"{report.FOCUS} steps", "best other", "Δ"]
    return out + report._table(header, body) + [""]


def to_markdown(study: dict) -> str:
    seeds = "the evaluation set" if study["seed"] is None else f"seeds derived from --seed {study['seed']}"
    lines = [
        "# bamax conditions study",
        "",
        f"{study['episodes']} episodes: {len(study['methods'])} methods, {study['agents']} agents, "
        f"{study['mazes']} mazes per size ({seeds}), communication range R in "
        f"{', '.join(map(str, study['ranges']))} and stall probability P in "
        f"{', '.join(stall_text(p) for p in study['stalls'])} (SPEC section 10; docs/conditions.md). "
        "Mean steps [95% bootstrap CI]; `>` marks a mean with capped episodes (a lower estimate). "
        "Each condition's own benchmark report is in its subfolder (`R2-P0.1/table.md`).",
        "",
    ]
    for rows, cols in study["grids"]:
        lines += _size_section(rows, cols, study)
    return "\n".join(lines).rstrip() + "\n"


# -- conditions.png ---------------------------------------------------------------------
def range_positions(ranges: list) -> dict:
    """x position of each range: the integers at their value, ``inf`` a gap to the right."""
    finite = [r for r in ranges if r != UNLIMITED_RANGE]
    top = max(finite, default=0)
    gap = max(1.0, 0.25 * top)
    return {r: (top + gap if r == UNLIMITED_RANGE else float(r)) for r in ranges}


def _plot_method(ax, method: str, points: list[tuple]) -> None:
    """One method's line: solid over the finite ranges, dotted on to ``inf`` (no range lies
    between the largest finite one and ``inf``: the segment is no interpolation)."""
    if not points:
        return
    style = {"lw": 2.4, "color": "black", "zorder": 3} if method == report.FOCUS else {"lw": 1.2}
    finite = [(px, y) for px, y, r in points if r != UNLIMITED_RANGE]
    xs, ys = zip(*(finite or [points[0][:2]]))
    (line,) = ax.plot(xs, ys, marker="o", ms=3, label=report._label(method), **style)
    if points[-1][2] == UNLIMITED_RANGE:
        tail = points[-2:] if finite else points[-1:]
        style |= {"color": line.get_color()}
        ax.plot([p[0] for p in tail], [p[1] for p in tail], ls=":", marker="o", ms=3, **style)


def _minor_label(value: float, _position) -> str:
    """Label the log axis's 2s and 5s too (the study's steps span less than two decades)."""
    mantissa = round(value / 10 ** math.floor(math.log10(value))) if value > 0 else 0
    return f"{value:g}" if mantissa in (2, 5) else ""


def save_plot(study: dict, path: Path) -> None:
    """Mean steps against R (log scale), one line per method, one panel per size x P."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import FuncFormatter

    from bamax.experiments.plots import _save_figure

    grids, stalls, ranges = study["grids"], study["stalls"], study["ranges"]
    x = range_positions(ranges)
    fig = Figure(figsize=(3.6 * len(stalls) + 0.4, 3.2 * len(grids) + 1.4), dpi=120)
    FigureCanvasAgg(fig)
    axes = np.atleast_2d(fig.subplots(len(grids), len(stalls), squeeze=False))
    cells = {(c["rows"], c["cols"], c["method"], c["comm_range"], c["stall"]): c for c in study["cells"]}
    for i, (rows, cols) in enumerate(grids):
        for j, stall in enumerate(stalls):
            ax = axes[i, j]
            for method in study["methods"]:
                points = [(r, cells.get((rows, cols, method, r, stall))) for r in ranges]
                _plot_method(ax, method, [(x[r], c["steps"]["mean"], r) for r, c in points if c is not None])
            ax.set_yscale("log")
            ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            ax.yaxis.set_minor_formatter(FuncFormatter(_minor_label))
            ax.set_xticks([x[r] for r in ranges], [str(r) for r in ranges], fontsize=8)
            ax.set_title(f"{report.grid_label(rows, cols)}, P = {stall_text(stall)}", fontsize=9)
            ax.set_xlabel("communication range R", fontsize=8)
            ax.set_ylabel("mean steps", fontsize=8)
            ax.grid(alpha=0.3, which="both")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=7)
    fig.suptitle(f"Mean steps against communication range ({study['agents']} agents, {study['mazes']} mazes)")
    fig.tight_layout(rect=(0, 0.13 if len(grids) > 1 else 0.2, 1, 1))
    _save_figure(fig, path)


# -- the command ------------------------------------------------------------------------
def main(args) -> int:
    from bamax.maze.types import check_agents

    ranges = parse_ranges(DEFAULT_RANGES if args.ranges is None else args.ranges)
    stalls = parse_stalls(DEFAULT_STALLS if args.stalls is None else args.stalls)
    args.mazes = DEFAULT_MAZES if args.mazes is None else args.mazes
    args.sizes = sizes = benchmark.choose_sizes(DEFAULT_SIZES if args.sizes is None else args.sizes)
    for d in sizes:
        check_agents(args.agents, d * d)
    check_output_folder(args.out, STUDY_OUTPUTS, [args.checkpoint])
    methods = study_methods(args)
    conditions = [(r, p) for r in ranges for p in stalls]
    results = run_conditions(args, conditions, methods)
    out = ensure_dir(args.out)
    summaries = {c: report_condition(results[c], out / condition_folder(*c)) for c in conditions}
    grids = sorted({(r["rows"], r["cols"]) for records in results.values() for r in records})
    meta = {
        "agents": args.agents,
        "mazes": args.mazes,
        "seed": args.seed,
        "methods": sorted({r["method"] for rs in results.values() for r in rs}, key=report.method_rank),
        "ranges": ranges,
        "stalls": stalls,
        "grids": [list(g) for g in grids],
        "folders": {condition_folder(*c): {"comm_range": c[0], "stall": c[1]} for c in conditions},
    }
    study = summarise(results, summaries, meta)
    text = to_markdown(study)
    atomic_write_text(out / "conditions.md", text)
    atomic_write_text(out / "conditions.json", json.dumps(study, indent=1) + "\n")
    written = [out / "conditions.md", out / "conditions.json"]
    if not args.no_plots:
        save_plot(study, out / "conditions.png")
        written.append(out / "conditions.png")
    for rows, cols in grids:  # where bamax stands: the study's question
        print("\n".join(_leader_section(report.grid_label(rows, cols), rows, cols, study)))
    print(f"wrote {', '.join(map(str, written))} and {len(conditions)} condition folders")
    return 0

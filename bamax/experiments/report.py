"""Every number of ``summary.json`` and ``table.md``, recomputed from ``results.jsonl`` alone.

A pure pipeline: ``records -> summarize(records) -> summary dict -> to_markdown(summary)``.
Nothing here reads the clock, the environment or any state besides the records, and
every bootstrap draws from a generator seeded by the name of what it measures, so the
same records always give byte-identical outputs (``bamax benchmark --report-only``
rebuilds them from a ``results.jsonl``, e.g. one merged from several machines).

Statistics (documented choices):

* per (method, grid, agents) group: mean of ``steps``, ``backtracks`` and
  ``steps / lower_bound`` with a 95% bootstrap confidence interval
  (``scipy.stats.bootstrap``, BCa, 9999 resamples; a constant sample gets the
  degenerate interval ``[v, v]``, a single episode none); completion rate. A group
  with incomplete (capped) episodes shows its mean as ``>mean``, as the paper does:
  the capped ``steps`` make it a lower estimate.
* paired comparison: for each method against ``collab-dfs`` and ``nearest-frontier``,
  the mean of ``steps(method) - steps(reference)`` over the mazes both ran (paired on
  maze seed and run seed), with a 95% bootstrap CI, and how often each was faster.
"""

from __future__ import annotations

import json
import zlib
from collections import defaultdict
from functools import lru_cache
from typing import cast

import numpy as np

SUMMARY_FORMAT = "bamax-summary/1"
#: Fields that identify an episode; a benchmark never holds two records with one key.
KEY_FIELDS = ("method", "rows", "cols", "maze_seed", "agents", "run_seed", "family", "shape", "comm_range", "stall")
#: Values of key fields that records written before shapes (or section 10's conditions) existed lack.
KEY_DEFAULTS = {"family": "paper", "shape": "rect", "comm_range": "inf", "stall": 0.0}
#: Fields that differ between two runs of the same command (excluded from determinism).
TIMING_FIELDS = ("wall_s",)
REQUIRED_FIELDS = tuple(f for f in KEY_FIELDS if f not in KEY_DEFAULTS) + (
    "steps",
    "completed",
    "backtracks",
    "coverage",
    "lower_bound",
)
REFERENCES = ("collab-dfs", "nearest-frontier")
#: The method compared, paired, with every other method of the run (its own table).
FOCUS = "bamax"
CONFIDENCE = 0.95
RESAMPLES = 9999
DIGITS = 4

#: Display order and names: the paper's methods first, then this project's baselines.
METHOD_LABELS = {
    "dfs": "DFS",
    "bfs": "BFS",
    "collab-dfs": "Collaborative DFS",
    "collab-bfs": "Collaborative BFS",
    "bamax-paper": "BAMAX (the paper's system)",
    "nearest-frontier": "Nearest frontier (BAMAX without network)",
    "pocket": "Pocket rule",
    "minpos": "MinPos",
    "hungarian": "Hungarian",
    "bamax": "BAMAX (this project's)",
    "pocket-assigned": "BAMAX with the pocket rule for its network",
    "random-assigned": "BAMAX with a random choice for its network",
    "bamax-no-backtrack": "BAMAX without backtracking",
    "random": "Random",
}

#: The paper's Table 1 (4 agents, 100 mazes), for reference beside our numbers.
PAPER_TABLE1 = {
    "dfs": {"steps": ["149", "620", "2496", ">5900"], "backtracks": ["27", "117", "490", "803"]},
    "bfs": {"steps": ["290", ">1600", ">5900", ">6100"], "backtracks": ["55", "228", "844", "1022"]},
    "collab-dfs": {"steps": ["64", "276", "1061", "2383"], "backtracks": ["8", "36", "150", "345"]},
    "collab-bfs": {"steps": ["182", "710", "2902", ">5900"], "backtracks": ["17", "78", "320", "712"]},
    "bamax-paper": {"steps": ["51", "187", "644", "1458"], "backtracks": ["17", "35", "152", "327"]},
}
PAPER_SIZES = (10, 20, 40, 60)
PAPER_AGENTS = 4


# -- records ----------------------------------------------------------------------------
def episode_key(record: dict) -> tuple:
    return tuple(record.get(f, KEY_DEFAULTS.get(f)) for f in KEY_FIELDS)


def make_key(
    method, rows, cols, maze_seed, agents, run_seed, family="paper", shape="rect", comm_range="inf", stall=0.0
) -> tuple:
    """The :func:`episode_key` of the episode these fields name."""
    return (method, rows, cols, maze_seed, agents, run_seed, family, shape, comm_range, stall)


def maze_kind(record: dict) -> tuple[str, str]:
    """``(family, shape)`` of a record (``paper``, ``rect`` for records older than shapes)."""
    return record.get("family", "paper"), record.get("shape", "rect")


def kind_rank(record: dict) -> tuple:
    """Families and shapes in their documented order (paper and rect first)."""
    from bamax.maze.families import FAMILIES
    from bamax.maze.shapes import SHAPES

    family, shape = maze_kind(record)
    return (
        FAMILIES.index(family) if family in FAMILIES else len(FAMILIES),
        family,
        SHAPES.index(shape) if shape in SHAPES else len(SHAPES),
        shape,
    )


def record_cells(record: dict) -> int:
    """N of the record's maze: the cells of its shape."""
    if "cells" in record:
        return int(record["cells"])
    family, shape = maze_kind(record)
    if shape == "rect":
        return record["rows"] * record["cols"]
    from bamax.maze.shapes import cell_count

    return cell_count(shape, record["rows"], record["cols"])


def without_timing(record: dict) -> dict:
    return {k: v for k, v in record.items() if k not in TIMING_FIELDS}


def method_rank(method: str) -> tuple:
    order = list(METHOD_LABELS)
    return (order.index(method), "") if method in order else (len(order), method)


def sort_records(records) -> list[dict]:
    """The canonical order of ``results.jsonl``: family, shape, grid, agents, method, maze, run seed."""
    return sorted(
        records,
        key=lambda r: (
            kind_rank(r),
            r["rows"] * r["cols"],
            r["rows"],
            r["agents"],
            method_rank(r["method"]),
            r["maze_seed"],
            r["run_seed"],
            r.get("stall", 0.0),
        ),
    )


def condition(record: dict) -> tuple:
    """``(comm_range, stall)`` of a record (SPEC section 10; the defaults for older records)."""
    return record.get("comm_range", KEY_DEFAULTS["comm_range"]), record.get("stall", KEY_DEFAULTS["stall"])


def check_one_condition(records) -> tuple:
    """The one condition all ``records`` share; records of several are refused (a mean over
    two stall probabilities is no result: report each folder on its own)."""
    from bamax.core.errors import BamaxError

    found = sorted({condition(r) for r in records}, key=repr)
    if len(found) > 1:
        shown = ", ".join(f"comm_range {c} stall {p}" for c, p in found[:4])
        raise BamaxError(f"the records hold episodes of {len(found)} conditions ({shown}); report each on its own")
    return found[0] if found else (KEY_DEFAULTS["comm_range"], KEY_DEFAULTS["stall"])


def record_line(record: dict) -> str:
    return json.dumps(record, separators=(",", ":")) + "\n"


# -- statistics -------------------------------------------------------------------------
def _seed(label: str) -> int:
    return zlib.crc32(label.encode())


def _round(x: float | np.floating) -> float:
    return round(float(x), DIGITS)


def mean_ci(values, label: str) -> dict:
    """Mean with a seeded 95% bootstrap CI (``ci_low``/``ci_high`` None for one value).

    A pure function of ``values`` (in their order) and ``label``, remembered for the last few
    thousand calls: a sweep summarises each cell whose episodes have all finished while the
    others run (``benchmark.RecordSink``), and the final :func:`summarize` finds those done.
    """
    x = np.asarray(values, dtype=np.float64)
    return dict(_mean_ci(x.tobytes(), label))


def forget_intervals() -> None:
    """Clear :func:`mean_ci`'s memory (for a check that recomputes a summary from scratch)."""
    _mean_ci.cache_clear()


@lru_cache(maxsize=4096)
def _mean_ci(data: bytes, label: str) -> dict:
    x = np.frombuffer(data, dtype=np.float64)
    mean = float(x.mean())
    if x.size < 2:
        low = high = None
    elif np.all(x == x[0]):
        low = high = mean
    else:
        low, high = _bootstrap(x, label)
    return {
        "mean": _round(mean),
        "ci_low": None if low is None else _round(low),
        "ci_high": None if high is None else _round(high),
    }


def _bootstrap(x: np.ndarray, label: str) -> tuple[float, float]:
    from scipy.stats import bootstrap  # a second's import: benchmark.run_sweep starts it while episodes run

    for method in ("BCa", "percentile"):  # BCa can be undefined on near-constant samples
        with np.errstate(all="ignore"):
            ci = bootstrap(
                (x,),
                np.mean,
                confidence_level=CONFIDENCE,
                n_resamples=RESAMPLES,
                method=method,
                vectorized=True,
                rng=np.random.default_rng(_seed(label)),
            ).confidence_interval
        if np.isfinite(ci.low) and np.isfinite(ci.high):
            return float(ci.low), float(ci.high)
    return float(x.mean()), float(x.mean())


def ratio_to_bound(record: dict) -> float:
    """``steps / lower_bound``; 1 when both are 0 (the starts cover the maze)."""
    bound = record["lower_bound"]
    return record["steps"] / bound if bound > 0 else 1.0


# -- summary ----------------------------------------------------------------------------
def group_key(record: dict) -> tuple:
    """``(family, shape, agents, rows, cols, method)``: the summary group of a record (its
    cell, the groups compared with each other, is the key without the method)."""
    return maze_kind(record) + (record["agents"], record["rows"], record["cols"], record["method"])


def cell_key(record: dict) -> tuple:
    """``(family, shape, agents, rows, cols)``: the cell of a record (its group without the method)."""
    return group_key(record)[:-1]


def _groups(records) -> dict:
    groups = defaultdict(list)
    for r in sort_records(records):
        groups[group_key(r)].append(r)
    return groups


def _tag(method: str, rows: int, cols: int, agents: int, family: str = "paper", shape: str = "rect") -> str:
    tag = f"{method}|{rows}x{cols}|k{agents}"
    return tag if (family, shape) == ("paper", "rect") else f"{tag}|{family}|{shape}"


def _paper_value(method: str, rows: int, cols: int, agents: int, metric: str):
    if rows != cols or rows not in PAPER_SIZES or agents != PAPER_AGENTS or method not in PAPER_TABLE1:
        return None
    return PAPER_TABLE1[method][metric][PAPER_SIZES.index(rows)]


def summarize_group(method: str, rows: int, cols: int, agents: int, recs: list[dict]) -> dict:
    family, shape = maze_kind(recs[0])
    tag = _tag(method, rows, cols, agents, family, shape)
    paper = (family, shape) == ("paper", "rect")
    return {
        "method": method,
        "family": family,
        "shape": shape,
        "rows": rows,
        "cols": cols,
        "agents": agents,
        "episodes": len(recs),
        "completion_rate": _round(np.mean([r["completed"] for r in recs])),
        "steps": mean_ci([r["steps"] for r in recs], "steps|" + tag),
        "backtracks": mean_ci([r["backtracks"] for r in recs], "backtracks|" + tag),
        "ratio_to_lower_bound": mean_ci([ratio_to_bound(r) for r in recs], "ratio|" + tag),
        "lower_bound": _round(np.mean([r["lower_bound"] for r in recs])),
        "backtrack_moves": _round(np.mean([r.get("backtrack_moves", 0) for r in recs])),
        "collisions": _round(np.mean([r.get("collisions", 0) for r in recs])),
        **({"stalls": _round(np.mean([r.get("stalls", 0) for r in recs]))} if _stalled(recs) else {}),
        "paper": {m: _paper_value(method, rows, cols, agents, m) if paper else None for m in ("steps", "backtracks")},
    }


def paired_comparison(method: str, reference: str, mine: list[dict], theirs: list[dict]) -> dict | None:
    """Mean of ``steps(method) - steps(reference)`` over the mazes both ran, with a bootstrap CI."""
    ref_steps = {(r["maze_seed"], r["run_seed"]): r["steps"] for r in theirs}
    pairs = [
        (r["steps"], ref_steps[(r["maze_seed"], r["run_seed"])])
        for r in mine
        if (r["maze_seed"], r["run_seed"]) in ref_steps
    ]
    if not pairs:
        return None
    a, b = np.array(pairs, dtype=np.float64).T
    first = mine[0]
    tag = _tag(method, first["rows"], first["cols"], first["agents"], *maze_kind(first))
    diff = mean_ci(a - b, f"paired|{reference}|{tag}")
    return {
        "method": method,
        "reference": reference,
        "family": maze_kind(first)[0],
        "shape": maze_kind(first)[1],
        "rows": first["rows"],
        "cols": first["cols"],
        "agents": first["agents"],
        "pairs": len(pairs),
        "mean_difference": diff["mean"],
        "ci_low": diff["ci_low"],
        "ci_high": diff["ci_high"],
        "faster": int((a < b).sum()),
        "slower": int((a > b).sum()),
    }


def summarize(records) -> dict:
    """The whole summary of a benchmark's records (a pure function of them)."""
    records = list(records)
    groups = _groups(records)
    summary_groups = [summarize_group(m, rows, cols, k, recs) for (_, _, k, rows, cols, m), recs in groups.items()]
    paired = []
    for (family, shape, k, rows, cols, method), recs in groups.items():
        cell = (family, shape, k, rows, cols)
        references = [m for (*key, m) in groups if tuple(key) == cell] if method == FOCUS else REFERENCES
        for reference in references:
            theirs = groups.get(cell + (reference,))
            if theirs is None or reference == method:
                continue
            result = paired_comparison(method, reference, recs, theirs)
            if result is not None:
                paired.append(result)
    summary = {
        "format": SUMMARY_FORMAT,
        "episodes": len(records),
        "confidence_level": CONFIDENCE,
        "bootstrap": {"method": "BCa", "n_resamples": RESAMPLES},
        "groups": summary_groups,
        "paired": paired,
    }
    if _stalled(records):  # (absent at P = 0: the summary of the paper's world is what it was)
        summary["stall"] = condition(records[0])[1]
    comm_range = condition(records[0])[0] if records else KEY_DEFAULTS["comm_range"]
    if comm_range != KEY_DEFAULTS["comm_range"]:  # (absent with inf, as stall at 0)
        summary["comm_range"] = comm_range
        reached = [r["known_by_all_steps"] for r in records if r.get("known_by_all_steps") is not None]
        summary["known_by_all"] = {
            "episodes": len(reached),
            "mean_steps": _round(np.mean(reached)) if reached else None,
        }
    return summary


def _stalled(records) -> bool:
    """Whether the records ran with unreliable moves (``stall`` > 0, SPEC section 10)."""
    return any(r.get("stall", 0) for r in records)


def summary_json(summary: dict) -> str:
    return json.dumps(summary, indent=1) + "\n"


# -- markdown ---------------------------------------------------------------------------
def grid_label(rows: int, cols: int) -> str:
    return f"G{rows}" if rows == cols else f"{rows}x{cols}"


def _fmt(x: float) -> str:
    return f"{x:.1f}" if abs(x) >= 10 else f"{x:.2f}"


def _cell(stat: dict, capped: bool = False) -> str:
    text = (">" if capped else "") + _fmt(stat["mean"])
    if stat["ci_low"] is not None:
        text += f" [{_fmt(stat['ci_low'])}, {_fmt(stat['ci_high'])}]"
    return text


def _row(cells) -> str:
    return "| " + " | ".join(cells) + " |"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    return [_row(header), _row(["---"] * len(header))] + [_row(r) for r in rows]


def _label(method: str) -> str:
    return METHOD_LABELS.get(method, method)


def _agent_section(agents: int, groups: list[dict], paired: list[dict], kind: tuple = ("paper", "rect")) -> list[str]:
    shapes = sorted({(g["rows"], g["cols"]) for g in groups}, key=lambda s: (s[0] * s[1], s[0]))
    methods = sorted({g["method"] for g in groups}, key=method_rank)
    by = {(g["method"], g["rows"], g["cols"]): g for g in groups}
    labels = [grid_label(*s) for s in shapes]
    n_mazes = sorted({g["episodes"] for g in groups})
    what = "" if kind == ("paper", "rect") else f", {kind[0]} mazes, {kind[1]} shape"
    out = [f"## {agents} agents{what} ({'/'.join(map(str, n_mazes))} mazes per method and grid)", ""]

    out += [
        "### Table 1: Simulation Steps and Backtrack Count",
        "",
        "Mean [95% bootstrap CI]; `>` marks a mean that includes capped (incomplete) episodes. "
        "*paper* rows: the paper's Table 1, for reference (its mazes, not ours).",
        "",
    ]
    header = ["Method"] + [f"Steps {s}" for s in labels] + [f"Backtracks {s}" for s in labels]
    rows = []
    for m in methods:
        cells = [_label(m)]
        for metric in ("steps", "backtracks"):
            for s in shapes:
                g = by.get((m,) + s)
                cells.append("—" if g is None else _cell(g[metric], metric == "steps" and g["completion_rate"] < 1))
        rows.append(cells)
        paper = [by.get((m,) + s, {}).get("paper", {}) for s in shapes]
        if any(p.get("steps") for p in paper):
            rows.append(
                [f"*{_label(m)} (paper)*"]
                + [p.get("steps") or "—" for p in paper]
                + [p.get("backtracks") or "—" for p in paper]
            )
    bounds = {s: next(g["lower_bound"] for g in groups if (g["rows"], g["cols"]) == s) for s in shapes}
    rows.append(["Lower bound (mean)"] + [_fmt(bounds[s]) for s in shapes] + ["—"] * len(shapes))
    out += _table(header, rows) + [""]

    out += [
        "### Completion rate and ratio to the lower bound",
        "",
        "Ratio: mean over episodes of steps / layered lower bound "
        "(`bamax.experiments.lower_bound`), with its 95% bootstrap CI.",
        "",
    ]
    header = ["Method"] + [f"Completed {s}" for s in labels] + [f"Steps/LB {s}" for s in labels]
    rows = []
    for m in methods:
        cells = [_label(m)]
        for s in shapes:
            g = by.get((m,) + s)
            cells.append("—" if g is None else f"{100 * g['completion_rate']:.0f}%")
        for s in shapes:
            g = by.get((m,) + s)
            cells.append("—" if g is None else _cell(g["ratio_to_lower_bound"]))
        rows.append(cells)
    out += _table(header, rows) + [""]

    for reference in REFERENCES:
        mine = {(p["method"], p["rows"], p["cols"]): p for p in paired if p["reference"] == reference}
        if not mine:
            continue
        out += [
            f"### Paired comparison with {_label(reference)}",
            "",
            f"Mean of steps(method) − steps({reference}) over the same mazes [95% bootstrap CI]; "
            "negative = faster; in parentheses how often faster / slower.",
            "",
        ]
        rows = []
        for m in methods:
            if m == reference or not any((m,) + s in mine for s in shapes):
                continue
            cells = [_label(m)]
            for s in shapes:
                p = mine.get((m,) + s)
                if p is None:
                    cells.append("—")
                    continue
                stat = {"mean": p["mean_difference"], "ci_low": p["ci_low"], "ci_high": p["ci_high"]}
                cells.append(f"{_cell(stat)} ({p['faster']}/{p['slower']})")
            rows.append(cells)
        out += _table(["Method"] + labels, rows) + [""]
    out += _focus_table(paired, methods, shapes, labels)
    return out


def _focus_table(paired: list[dict], methods: list[str], shapes: list, labels: list[str]) -> list[str]:
    """``FOCUS`` against every other method: steps(FOCUS) - steps(method), paired."""
    mine = {(p["reference"], p["rows"], p["cols"]): p for p in paired if p["method"] == FOCUS}
    if not mine:
        return []
    out = [
        f"### {_label(FOCUS)} against every method",
        "",
        f"Mean of steps({FOCUS}) − steps(method) over the same mazes [95% bootstrap CI]; "
        f"negative = {FOCUS} faster; in parentheses how often {FOCUS} is faster / slower.",
        "",
    ]
    rows = []
    for m in methods:
        if not any((m,) + s in mine for s in shapes):
            continue
        cells = [_label(m)]
        for s in shapes:
            p = mine.get((m,) + s)
            stat = None if p is None else {"mean": p["mean_difference"], "ci_low": p["ci_low"], "ci_high": p["ci_high"]}
            cells.append("—" if p is None else f"{_cell(cast(dict, stat))} ({p['faster']}/{p['slower']})")
        rows.append(cells)
    return out + _table(["Method"] + labels, rows) + [""]


def to_markdown(summary: dict) -> str:
    """``table.md``: the paper's Table 1 layout per team size (and family and shape, when
    the records hold several), then the extra tables."""
    lines = ["# bamax benchmark", "", f"{summary['episodes']} episodes.", ""]
    if summary.get("stall"):
        lines[2:3] = [f"{summary['episodes']} episodes with unreliable moves: each chosen move is not executed with "
                      f"probability stall = {summary['stall']} (SPEC section 10; docs/conditions.md)."]  # fmt: skip
    if "comm_range" in summary:
        known = summary["known_by_all"]
        lines[2:3] = [lines[2] + f" Communication range R = {summary['comm_range']}: agents merge maps only "
                      f"within hex distance R (relayed; SPEC section 10, docs/conditions.md); every agent's "
                      f"map complete in {known['episodes']} episodes (mean step {known['mean_steps']})."]  # fmt: skip
    sections = defaultdict(list)
    for g in summary["groups"]:
        sections[(g["agents"],) + maze_kind(g)].append(g)
    for agents, family, shape in sorted(sections, key=lambda s: (s[0], kind_rank({"family": s[1], "shape": s[2]}))):
        paired = [p for p in summary["paired"] if (p["agents"],) + maze_kind(p) == (agents, family, shape)]
        lines += _agent_section(agents, sections[(agents, family, shape)], paired, (family, shape))
    return "\n".join(lines).rstrip() + "\n"

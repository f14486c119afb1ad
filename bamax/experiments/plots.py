"""Coverage figures (the paper's Figure 3): mean explored fraction vs step, one line per method.

Drawn from ``results.jsonl`` records alone. Each episode's coverage curve is held at
its final value after the episode ends (a finished maze stays explored), so curves of
different lengths average step by step. The band is a 95% percentile bootstrap over
mazes (seeded; resampled as one weight matrix times the curves), evaluated at no more
than 1500 evenly spaced steps so that G60's long capped curves stay cheap. Uses matplotlib's
Agg canvas directly: no display, no global backend switch.
"""

from __future__ import annotations

import zlib
from collections import defaultdict
from pathlib import Path

import numpy as np

from bamax.experiments.report import METHOD_LABELS, grid_label, kind_rank, maze_kind, method_rank, record_cells

BAND_RESAMPLES = 500
MAX_POINTS = 1500
_CHUNK = 2048  # steps per slice of the bootstrap (bounds memory at G60)


def coverage_matrix(records: list[dict], steps: np.ndarray) -> np.ndarray:
    """``(episodes, len(steps))`` explored fraction at ``steps``; a curve holds its last value."""
    cells = record_cells(records[0])
    out = np.empty((len(records), steps.size), dtype=np.float64)
    for i, r in enumerate(records):
        curve = np.asarray(r["coverage"], dtype=np.float64)
        out[i] = curve[np.minimum(steps, curve.size - 1)]
    return out / cells


def plot_steps(length: int) -> np.ndarray:
    """At most :data:`MAX_POINTS` steps of ``0..length-1`` (a curve's plot needs no more)."""
    return np.unique(np.linspace(0, length - 1, min(length, MAX_POINTS)).round().astype(np.int64))


def coverage_band(curves: np.ndarray, label: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean curve and its 95% percentile bootstrap band over episodes (rows of ``curves``)."""
    n = curves.shape[0]
    mean = curves.mean(0)
    if n < 2:
        return mean, mean, mean
    rng = np.random.default_rng(zlib.crc32(label.encode()))
    weights = np.stack([np.bincount(rng.integers(0, n, n), minlength=n) for _ in range(BAND_RESAMPLES)]) / n
    low, high = np.empty_like(mean), np.empty_like(mean)
    for start in range(0, curves.shape[1], _CHUNK):
        means = weights @ curves[:, start : start + _CHUNK]
        low[start : start + _CHUNK], high[start : start + _CHUNK] = np.percentile(means, [2.5, 97.5], axis=0)
    return mean, low, high


def plot_name(rows: int, cols: int, agents: int, several_agent_counts: bool, kind: tuple = ("paper", "rect")) -> str:
    suffix = f"_k{agents}" if several_agent_counts else ""
    prefix = "" if kind == ("paper", "rect") else f"{kind[0]}_{kind[1]}_"
    return f"coverage_{prefix}{grid_label(rows, cols).lower()}{suffix}.png"


def _kind_title(kind: tuple) -> str:
    return "" if kind == ("paper", "rect") else f", {kind[0]} {kind[1]}"


def _save_figure(fig, path: Path) -> None:
    from io import BytesIO

    from bamax.core.files import atomic_write_bytes

    buffer = BytesIO()
    fig.savefig(buffer, format="png")
    atomic_write_bytes(path, buffer.getvalue())


def save_coverage_plots(records: list[dict], out_dir: str | Path) -> list[Path]:
    """One ``coverage_g{d}.png`` per grid (and agent count, if several; family and shape,
    if not ``paper``/``rect``) in ``out_dir``; with several team sizes also
    ``team_size_*.png`` (:func:`save_team_size_plots`)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    groups: defaultdict[tuple[str, str, int, int, int], defaultdict[str, list[dict]]] = defaultdict(
        lambda: defaultdict(list)
    )
    for r in records:
        groups[maze_kind(r) + (r["rows"], r["cols"], r["agents"])][r["method"]].append(r)
    several = len({key[-1] for key in groups}) > 1
    written = []
    for (family, shape, rows, cols, agents), by_method in sorted(
        groups.items(), key=lambda item: (kind_rank({"family": item[0][0], "shape": item[0][1]}), item[0][2:])
    ):
        kind = (family, shape)
        length = 1 + max(r["steps"] for recs in by_method.values() for r in recs)
        fig = Figure(figsize=(7, 4.5), dpi=120)
        FigureCanvasAgg(fig)
        ax = fig.add_subplot()
        steps = plot_steps(length)
        for method in sorted(by_method, key=method_rank):
            recs = sorted(by_method[method], key=lambda r: (r["maze_seed"], r["run_seed"]))
            mean, low, high = coverage_band(coverage_matrix(recs, steps), f"{method}|{rows}x{cols}|k{agents}")
            (line,) = ax.plot(steps, mean, lw=1.5, label=f"{METHOD_LABELS.get(method, method)} (n={len(recs)})")
            ax.fill_between(steps, low, high, color=line.get_color(), alpha=0.2, lw=0)
        ax.set_xlabel("simulation step")
        ax.set_ylabel("explored fraction")
        ax.set_ylim(0, 1.02)
        ax.set_xlim(0, length - 1)
        ax.set_title(
            f"Average coverage, {grid_label(rows, cols)}{_kind_title(kind)}, {agents} agents (95% bootstrap band)",
            fontsize=10,
        )
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
        fig.tight_layout()
        path = Path(out_dir) / plot_name(rows, cols, agents, several, kind)
        _save_figure(fig, path)
        written.append(path)
    if several:
        written += save_team_size_plots(records, out_dir)
    return written


def save_team_size_plots(records: list[dict], out_dir: str | Path) -> list[Path]:
    """``team_size_[family_shape_]g{d}.png``: mean steps (and steps / lower bound) against
    team size, one line per method, log-log axes (ideal scaling is a slope of -1)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    groups: defaultdict[tuple[str, str, int, int], defaultdict[str, defaultdict[int, list[dict]]]] = defaultdict(
        lambda: defaultdict(lambda: defaultdict(list))
    )
    for r in records:
        groups[maze_kind(r) + (r["rows"], r["cols"])][r["method"]][r["agents"]].append(r)
    written = []
    for (family, shape, rows, cols), by_method in groups.items():
        fig = Figure(figsize=(10, 4.2), dpi=120)
        FigureCanvasAgg(fig)
        steps_ax, ratio_ax = fig.subplots(1, 2)
        for method in sorted(by_method, key=method_rank):
            ks = sorted(by_method[method])
            steps = [np.mean([r["steps"] for r in by_method[method][k]]) for k in ks]
            ratio = [np.mean([r["steps"] / max(r["lower_bound"], 1) for r in by_method[method][k]]) for k in ks]
            label = METHOD_LABELS.get(method, method)
            steps_ax.plot(ks, steps, marker="o", lw=1.5, label=label)
            ratio_ax.plot(ks, ratio, marker="o", lw=1.5, label=label)
        for ax, name in ((steps_ax, "mean simulation steps"), (ratio_ax, "mean steps / lower bound")):
            ax.set_xscale("log", base=2)
            ax.set_xlabel("agents")
            ax.set_ylabel(name)
            ax.grid(alpha=0.3, which="both")
        steps_ax.set_yscale("log")
        ratio_ax.legend(fontsize=7)
        fig.suptitle(f"Team size, {grid_label(rows, cols)}{_kind_title((family, shape))}", fontsize=10)
        fig.tight_layout()
        prefix = "" if (family, shape) == ("paper", "rect") else f"{family}_{shape}_"
        path = Path(out_dir) / f"team_size_{prefix}{grid_label(rows, cols).lower()}.png"
        _save_figure(fig, path)
        written.append(path)
    return written

"""Coverage figures (the paper's Figure 3): mean explored fraction vs step, one line per method.

Drawn from ``results.jsonl`` records alone. Each episode's coverage curve is held at
its final value after the episode ends (a finished maze stays explored), so curves of
different lengths average step by step. The band is a 95% percentile bootstrap over
mazes (seeded; resampled as one weight matrix times the curves), evaluated at no more
than 1500 evenly spaced steps so that G60's long capped curves stay cheap. Uses matplotlib's Agg canvas directly: no display, no
global backend switch.
"""

from __future__ import annotations

import zlib
from collections import defaultdict
from pathlib import Path

import numpy as np

from .report import grid_label, method_rank, METHOD_LABELS

BAND_RESAMPLES = 500
MAX_POINTS = 1500
_CHUNK = 2048  # steps per slice of the bootstrap (bounds memory at G60)


def coverage_matrix(records: list[dict], steps: np.ndarray) -> np.ndarray:
    """``(episodes, len(steps))`` explored fraction at ``steps``; a curve holds its last value."""
    cells = records[0]["rows"] * records[0]["cols"]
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
        means = weights @ curves[:, start:start + _CHUNK]
        low[start:start + _CHUNK], high[start:start + _CHUNK] = np.percentile(means, [2.5, 97.5], axis=0)
    return mean, low, high


def plot_name(rows: int, cols: int, agents: int, several_agent_counts: bool) -> str:
    suffix = f"_k{agents}" if several_agent_counts else ""
    return f"coverage_{grid_label(rows, cols).lower()}{suffix}.png"


def save_coverage_plots(records: list[dict], out_dir: str | Path) -> list[Path]:
    """One ``coverage_g{d}.png`` per grid (and agent count, if several) in ``out_dir``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ..io import atomic_write_bytes

    groups = defaultdict(lambda: defaultdict(list))
    for r in records:
        groups[(r["rows"], r["cols"], r["agents"])][r["method"]].append(r)
    several = len({k for _, _, k in groups}) > 1
    written = []
    for (rows, cols, agents), by_method in sorted(groups.items()):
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
        ax.set_title(f"Average coverage, {grid_label(rows, cols)}, {agents} agents (95% bootstrap band)")
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
        fig.tight_layout()
        path = Path(out_dir) / plot_name(rows, cols, agents, several)
        from io import BytesIO

        buffer = BytesIO()
        fig.savefig(buffer, format="png")
        atomic_write_bytes(path, buffer.getvalue())
        written.append(path)
    return written

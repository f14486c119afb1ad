"""scripts/excess.py: lost moves by coverage band add up to the gap to the counting bound."""

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

_PATH = Path(__file__).resolve().parent.parent / "scripts" / "excess.py"
_SPEC = importlib.util.spec_from_file_location("excess", _PATH)
excess = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(excess)


def test_lost_moves_by_band_of_a_small_episode():
    # 2 agents, 6 cells: shares before each step 2/6, 4/6, 5/6, 5/6; new cells 2, 1, 0, 1
    lost, tail = excess.lost_by_band([2, 4, 5, 5, 6], agents=2)
    assert lost.tolist() == [0, 1, 3, 0, 0, 0] and tail == 0


def test_the_bands_of_real_episodes_sum_to_k_steps_minus_new_cells(tmp_path, capsys):
    from bamax.cli import main

    assert main(["benchmark", "--methods", "bamax,hungarian", "--sizes", "10", "--mazes", "3",
                 "--no-plots", "--out", str(tmp_path)]) == 0  # fmt: skip
    for line in (tmp_path / "results.jsonl").read_text().splitlines():
        r = json.loads(line)
        lost, _ = excess.lost_by_band(r["coverage"], r["agents"])
        assert lost.sum() == pytest.approx(r["agents"] * r["steps"] - (r["coverage"][-1] - r["agents"]))
    capsys.readouterr()
    assert excess.main([str(tmp_path), "--agents", "4"]) == 0
    rows = [row for row in capsys.readouterr().out.splitlines() if row.startswith(("| bamax", "| hungarian"))]
    assert len(rows) == 2 and all("| 10x10 | 4 | 3 |" in row for row in rows)
    assert np.isfinite([float(x) for x in rows[0].strip("| ").split(" | ")[4:]]).all()

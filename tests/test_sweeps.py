"""`bamax benchmark` over families, shapes and team sizes; `bamax generalise`."""

from __future__ import annotations

import json

import pytest

from bamax.cli import main
from bamax.world.episode_file import load_episode


def load(path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    argv = [
        "benchmark",
        "--methods",
        "nearest-frontier,collab-dfs",
        "--sizes",
        "7",
        "--mazes",
        "3",
        "--agents",
        "1",
        "2",
        "4",
        "--family",
        "paper,perfect",
        "--shape",
        "rect,ring",
        "--out",
        str(out),
        "--workers",
        "1",
    ]
    assert main(argv) == 0
    return out


def test_records_carry_family_and_shape_for_every_combination(sweep):
    records = load(sweep / "results.jsonl")
    keys = {(r["method"], r["family"], r["shape"], r["agents"]) for r in records}
    assert len(records) == 2 * 2 * 2 * 3 * 3 and len(keys) == 2 * 2 * 2 * 3
    ring = [r for r in records if r["shape"] == "ring"]
    assert all(r["completed"] and r["coverage"][-1] == 30 for r in ring)  # a 7x7 ring: 37 - 7 cells


def test_table_and_plots_are_grouped_by_team_size(sweep):
    table = (sweep / "table.md").read_text()
    heads = [line for line in table.splitlines() if line.startswith("## ")]
    assert heads[0].startswith("## 1 agents (") and heads[-1].startswith("## 4 agents, perfect mazes, ring shape")
    assert [int(h.split()[1]) for h in heads] == sorted(int(h.split()[1]) for h in heads)
    assert (sweep / "team_size_g7.png").exists() and (sweep / "team_size_perfect_ring_g7.png").exists()
    assert (sweep / "coverage_perfect_ring_g7_k2.png").exists()
    summary = json.loads((sweep / "summary.json").read_text())
    assert {(g["family"], g["shape"]) for g in summary["groups"]} == {
        (f, s) for f in ("paper", "perfect") for s in ("rect", "ring")
    }


def test_bamax_episode_replays_any_record(sweep, tmp_path):
    records = [r for r in load(sweep / "results.jsonl") if r["family"] == "perfect" and r["shape"] == "ring"]
    record = records[-1]
    out = tmp_path / "e.json"
    assert (
        main(
            [
                "episode",
                "--rows",
                str(record["rows"]),
                "--cols",
                str(record["cols"]),
                "--seed",
                str(record["maze_seed"]),
                "--agents",
                str(record["agents"]),
                "--method",
                record["method"],
                "--family",
                record["family"],
                "--shape",
                record["shape"],
                "--out",
                str(out),
            ]
        )
        == 0
    )
    metrics = load_episode(out)["metrics"]
    for key in ("steps", "completed", "backtracks", "collisions", "coverage"):
        assert metrics[key] == record[key]


def test_a_custom_mask_benchmark_records_and_replays(tmp_path):
    (tmp_path / "plan.txt").write_text("######\n#....#\n######\n")
    out = tmp_path / "b"
    assert (
        main(
            [
                "benchmark",
                "--methods",
                "nearest-frontier",
                "--mask",
                str(tmp_path / "plan.txt"),
                "--mazes",
                "2",
                "--agents",
                "2",
                "--out",
                str(out),
                "--workers",
                "1",
                "--no-plots",
            ]
        )
        == 0
    )
    record = load(out / "results.jsonl")[0]
    assert (record["shape"], record["cells"], record["mask_file"]) == ("custom", 14, str(tmp_path / "plan.txt"))
    episode = tmp_path / "e.json"
    assert (
        main(
            [
                "episode",
                "--mask",
                record["mask_file"],
                "--seed",
                str(record["maze_seed"]),
                "--agents",
                "2",
                "--method",
                "nearest-frontier",
                "--out",
                str(episode),
            ]
        )
        == 0
    )
    assert load_episode(episode)["metrics"]["coverage"] == record["coverage"]
    assert main(["benchmark", "--mask", str(tmp_path / "plan.txt"), "--sizes", "6", "--out", str(out)]) == 2


@pytest.mark.parametrize(
    "argv",
    [
        ["--family", "spiral"],
        ["--shape", "donut"],
        ["--shape", "ring", "--sizes", "2"],
        ["--agents", "1", "99", "--shape", "ring", "--sizes", "7"],
    ],
)
def test_bad_sweeps_exit_2(tmp_path, argv, capsys):
    assert main(["benchmark", "--methods", "nearest-frontier", "--mazes", "1", "--out", str(tmp_path)] + argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and err.count("\n") == 1


def test_generalise_writes_its_report(tmp_path, capsys):
    out = tmp_path / "g"
    assert (
        main(
            [
                "generalise",
                "--methods",
                "nearest-frontier,collab-dfs,bamax",
                "--family",
                "paper,perfect",
                "--shape",
                "rect,hexagon",
                "--agents",
                "1",
                "3",
                "--size",
                "6",
                "--mazes",
                "3",
                "--out",
                str(out),
                "--workers",
                "1",
            ]
        )
        == 0
    )
    summary = json.loads((out / "generalisation.json").read_text())
    assert len(summary["cells"]) == 2 * 2 * 2 and summary["episodes"] == 3 * 2 * 2 * 2 * 3
    for cell in summary["cells"]:
        assert cell["best_baseline"] in ("nearest-frontier", "collab-dfs")
        steps = {row["method"]: row["steps"] for row in cell["methods"]}
        assert steps[cell["best_baseline"]] == min(steps["nearest-frontier"], steps["collab-dfs"])
        assert {p["method"] for p in cell["paired"]} == set(steps) - {cell["best_baseline"]}
        assert all(p["pairs"] == 3 for p in cell["paired"])
    ranks = {m: sorted(r["rank"] for r in rows) for m, rows in summary["ranks"].items()}
    assert set(ranks) == {"nearest-frontier", "collab-dfs", "bamax"}
    per_cell = sorted(
        r["rank"] for rows in summary["ranks"].values() for r in rows if (r["family"], r["agents"]) == ("perfect", 3)
    )
    assert per_cell == [1, 2, 3]
    text = (out / "generalisation.md").read_text()
    assert "## perfect · hexagon · 3 agents" in text and "Δ best baseline" in text
    assert (out / "rank_heatmap.png").stat().st_size > 5000
    assert "Method rank per family" in capsys.readouterr().out

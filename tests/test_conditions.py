"""`bamax conditions`: the study of every method under every (comm range, stall) condition."""

from __future__ import annotations

import json

import pytest

from bamax.cli import main
from bamax.experiments import benchmark, conditions

METHODS = "dfs,nearest-frontier,bamax"
TINY = ["--sizes", "5", "--mazes", "2", "--agents", "2", "--workers", "1"]


def load(path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def untimed(records: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in records]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study") / "conditions"
    argv = ["conditions", *TINY, "--ranges", "inf,1", "--stalls", "0,0.3", "--methods", METHODS, "--out", str(out)]
    assert main(argv) == 0
    return out


def test_study_writes_every_output(study):
    assert (study / "conditions.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    folders = sorted(p.name for p in study.iterdir() if p.is_dir())
    assert folders == ["R1-P0", "R1-P0.3", "Rinf-P0", "Rinf-P0.3"]
    data = json.loads((study / "conditions.json").read_text())
    assert data["format"] == conditions.FORMAT and data["ranges"] == [1, "inf"] and data["stalls"] == [0.0, 0.3]
    assert len(data["cells"]) == 4 * 3 and data["episodes"] == 4 * 3 * 2
    assert all(c["complete"] + c["unreachable"] + c["capped"] == c["episodes"] == 2 for c in data["cells"])
    text = (study / "conditions.md").read_text()
    for heading in ("### G5: mean steps, P = 0", "### G5: mean steps, P = 0.3", "bamax against the best other"):
        assert heading in text


@pytest.mark.parametrize(("comm_range", "stall"), [("1", "0.3"), ("inf", "0")])
def test_study_equals_the_benchmark_of_each_condition(study, tmp_path, comm_range, stall):
    out = tmp_path / "bench"
    argv = ["benchmark", *TINY, "--methods", METHODS, "--comm-range", comm_range, "--stall", stall]
    assert main([*argv, "--no-plots", "--out", str(out)]) == 0
    folder = study / conditions.condition_folder(conditions.parse_ranges(comm_range)[0], float(stall))
    assert untimed(load(folder / "results.jsonl")) == untimed(load(out / "results.jsonl"))
    assert (folder / "summary.json").read_text() == (out / "summary.json").read_text()
    assert (folder / "table.md").read_text() == (out / "table.md").read_text()
    summary = json.loads((out / "summary.json").read_text())
    data = json.loads((study / "conditions.json").read_text())
    key = (conditions.parse_ranges(comm_range)[0], float(stall))
    cells = {c["method"]: c for c in data["cells"] if (c["comm_range"], c["stall"]) == key}
    assert {g["method"]: g["steps"] for g in summary["groups"]} == {m: c["steps"] for m, c in cells.items()}
    lead = next(x for x in data["leaders"] if (x["comm_range"], x["stall"]) == key)
    means = {m: c["steps"]["mean"] for m, c in cells.items()}
    assert means[lead["best"]] == min(means.values())
    rival = min((m for m in means if m != "bamax"), key=means.get)
    pair = next(p for p in summary["paired"] if p["method"] == "bamax" and p["reference"] == rival)
    assert (
        lead["focus"]["best_other"] == rival and lead["focus"]["paired"]["mean_difference"] == pair["mean_difference"]
    )


def test_resume_skips_finished_work(tmp_path, monkeypatch):
    out = tmp_path / "c"
    argv = ["conditions", *TINY, "--ranges", "0,2", "--stalls", "0.1", "--methods", "dfs,collab-dfs"]
    argv += ["--no-plots", "--out", str(out)]
    assert main(argv) == 0
    first = (out / "conditions.json").read_text()
    ran = []
    run_unit = benchmark.run_unit
    monkeypatch.setattr(benchmark, "run_unit", lambda unit: ran.append(unit) or run_unit(unit))
    assert main([*argv, "--resume"]) == 0
    assert ran == []  # every condition and episode was already there
    for name in ("results.jsonl", "summary.json", "table.md"):
        (out / "R2-P0.1" / name).unlink()
    assert main([*argv, "--resume"]) == 0
    assert {(u.method, u.comm_range, u.stall) for u in ran} == {("dfs", 2, 0.1), ("collab-dfs", 2, 0.1)}
    assert (out / "conditions.json").read_text() == first


def _fails_cleanly(capsys, argv, words):
    code = main(argv)
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), (argv, lines)
    assert words in lines[0]


@pytest.mark.parametrize("value", ["-1", "2.5", "1,x", "", "1,,2", "infinite"])
def test_bad_ranges_exit_2(tmp_path, capsys, value):
    out = tmp_path / "c"
    _fails_cleanly(capsys, ["conditions", *TINY, "--ranges", value, "--out", str(out)], "--ranges")
    assert not out.exists()


@pytest.mark.parametrize("value", ["1", "-0.1", "abc", "nan", "0,1.5", ""])
def test_bad_stalls_exit_2(tmp_path, capsys, value):
    out = tmp_path / "c"
    _fails_cleanly(capsys, ["conditions", *TINY, "--stalls", value, "--out", str(out)], "--stalls")
    assert not out.exists()


def test_lists_are_sorted_and_deduplicated():
    assert conditions.parse_ranges("inf, 4,0,4") == [0, 4, "inf"]
    assert conditions.parse_stalls("0.3,0,0.30") == [0.0, 0.3]
    assert conditions.range_positions([0, 8, "inf"])["inf"] > 8


def test_two_close_stalls_get_two_folders():
    names = {conditions.condition_folder(2, p) for p in conditions.parse_stalls("0.1,0.10000001,0")}
    assert names == {"R2-P0.1", "R2-P0.10000001", "R2-P0"}


def test_help_states_the_module_defaults(capsys):
    with pytest.raises(SystemExit):
        main(["conditions", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"(default {conditions.DEFAULT_MAZES}:" in text
    assert f"(default {' '.join(map(str, conditions.DEFAULT_SIZES))})" in text
    assert f"(default {conditions.DEFAULT_RANGES})" in text and f"(default {conditions.DEFAULT_STALLS})" in text


def test_the_spec_flags_name_one_condition():
    """SPEC section 10: ``--comm-range R`` and ``--stall P`` wherever ``--agents`` is accepted;
    here they are the one-item spellings of ``--ranges`` / ``--stalls``."""
    from bamax.cli import build_parser

    args = build_parser().parse_args(["conditions", "--comm-range", "2", "--stall", "0.1"])
    assert conditions.parse_ranges(args.ranges) == [2] and conditions.parse_stalls(args.stalls) == [0.1]


def test_train_seeds_passes_the_conditions_to_each_run():
    from bamax.cli import build_parser
    from bamax.experiments.train_seeds import train_arguments

    args = build_parser().parse_args(["train-seeds", "--seeds", "3", "--out", "o", "--comm-range", "1,inf"])
    args.stall = 0.2
    argv = train_arguments(args, 3)
    assert argv[argv.index("--comm-range") + 1] == "1,inf" and argv[argv.index("--stall") + 1] == "0.2"
    assert build_parser().parse_args(argv).comm_range == "1,inf"

"""`bamax benchmark`: outputs recomputable from results.jsonl, deterministic, resumable, safe."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time

import pytest

from bamax.cli import main
from bamax.core.errors import BamaxError
from bamax.experiments import benchmark, report
from bamax.explorers import make_explorer

CLASSICAL = ["dfs", "collab-dfs", "nearest-frontier"]


def methods() -> str:
    found = ["random"]
    for name in CLASSICAL:
        try:
            make_explorer(name)
        except BamaxError:
            continue
        found.append(name)
    return ",".join(found)


def bench(out, *extra, mazes=3, sizes=("6", "8"), workers="1"):
    argv = [
        "benchmark",
        "--methods",
        methods(),
        "--sizes",
        *sizes,
        "--mazes",
        str(mazes),
        "--agents",
        "3",
        "--out",
        str(out),
        "--workers",
        workers,
        *extra,
    ]
    return main(argv)


def load(path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def untimed(path) -> list[dict]:
    return [report.without_timing(r) for r in load(path)]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """One uninterrupted run, with plots: the result the other runs must reproduce."""
    out = tmp_path_factory.mktemp("reference")
    assert bench(out) == 0
    return out


def test_writes_every_episode_and_recomputable_report(reference, capsys):
    records = load(reference / "results.jsonl")
    names = methods().split(",")
    assert len(records) == len(names) * 2 * 3
    assert {(r["method"], r["rows"]) for r in records} == {(m, d) for m in names for d in (6, 8)}
    for r in records:
        assert r["agents"] == 3 and r["run_seed"] == 0
        assert r["lower_bound"] <= r["steps"] == len(r["coverage"]) - 1
        assert r["coverage"][0] == 3 and r["wall_s"] >= 0
    # The lines of results.jsonl (the partial file's, reused) are the records' own encoding.
    assert (reference / "results.jsonl").read_text() == "".join(report.record_line(r) for r in records)
    # Every number of summary.json and table.md follows from the records alone (computed
    # afresh: the sweep summarised each finished cell early and remembered the intervals).
    report.forget_intervals()
    summary = report.summarize(records)
    assert summary == json.loads((reference / "summary.json").read_text())
    assert report.to_markdown(summary) == (reference / "table.md").read_text()
    assert (reference / "coverage_g6.png").stat().st_size > 0
    assert (reference / "coverage_g8.png").stat().st_size > 0
    assert not (reference / benchmark.PARTIAL).exists()


def test_summary_numbers_match_a_direct_computation(reference):
    records = load(reference / "results.jsonl")
    summary = json.loads((reference / "summary.json").read_text())
    group = next(g for g in summary["groups"] if g["method"] == "random" and g["rows"] == 8)
    mine = [r for r in records if r["method"] == "random" and r["rows"] == 8]
    assert group["episodes"] == 3
    assert group["steps"]["mean"] == round(sum(r["steps"] for r in mine) / 3, 4)
    assert group["completion_rate"] == round(sum(r["completed"] for r in mine) / 3, 4)
    low, high = group["steps"]["ci_low"], group["steps"]["ci_high"]
    assert low <= group["steps"]["mean"] <= high


def test_report_only_rebuilds_the_same_files(reference, tmp_path):
    shutil.copy(reference / "results.jsonl", tmp_path / "results.jsonl")
    assert main(["benchmark", "--report-only", "--out", str(tmp_path), "--no-plots"]) == 0
    assert (tmp_path / "summary.json").read_text() == (reference / "summary.json").read_text()
    assert (tmp_path / "table.md").read_text() == (reference / "table.md").read_text()


def test_same_result_for_any_workers_and_twice_in_one_folder(reference, tmp_path):
    assert bench(tmp_path, "--no-plots", workers="2") == 0
    assert untimed(tmp_path / "results.jsonl") == untimed(reference / "results.jsonl")
    assert bench(tmp_path, "--no-plots", workers="2") == 0  # again, replacing the first run
    assert untimed(tmp_path / "results.jsonl") == untimed(reference / "results.jsonl")


def test_resume_after_a_half_written_last_line(reference, tmp_path):
    # An interrupted run: some episodes done, the last line cut mid-record.
    lines = (reference / "results.jsonl").read_text().splitlines(keepends=True)
    kept = [json.loads(line) for line in lines[:4]]
    for r in kept:
        r["wall_s"] = -1.0  # marks episodes that a resume must not run again
    text = "".join(report.record_line(r) for r in kept) + lines[4][: len(lines[4]) // 2]
    (tmp_path / "results.jsonl").write_text(text)
    assert bench(tmp_path, "--no-plots", "--resume") == 0
    resumed = load(tmp_path / "results.jsonl")
    assert [report.without_timing(r) for r in resumed] == untimed(reference / "results.jsonl")
    assert sum(r["wall_s"] == -1.0 for r in resumed) == 4


def test_resume_of_a_killed_run_from_its_partial_file(reference, tmp_path):
    # A killed run leaves only results.jsonl.partial (one smaller sweep's worth, cut mid-line).
    assert bench(tmp_path, "--no-plots", mazes=2) == 0
    text = (tmp_path / "results.jsonl").read_text()
    (tmp_path / "results.jsonl").unlink()
    (tmp_path / benchmark.PARTIAL).write_text(text + text.splitlines()[0][:30])
    assert bench(tmp_path, "--no-plots", "--resume") == 0
    assert untimed(tmp_path / "results.jsonl") == untimed(reference / "results.jsonl")
    assert not (tmp_path / benchmark.PARTIAL).exists()


def test_a_failed_run_loses_nothing_already_written(reference, tmp_path, monkeypatch):
    shutil.copy(reference / "results.jsonl", tmp_path / "results.jsonl")
    before = (tmp_path / "results.jsonl").read_bytes()
    calls = []
    real_run_unit = benchmark.run_unit

    def crash_on_second_unit(unit):
        calls.append(unit)
        if len(calls) == 2:
            raise RuntimeError("simulated crash")
        return real_run_unit(unit)

    monkeypatch.setattr(benchmark, "run_unit", crash_on_second_unit)
    with pytest.raises(RuntimeError):
        bench(tmp_path, "--no-plots", sizes=("10",))
    assert (tmp_path / "results.jsonl").read_bytes() == before
    partial = load(tmp_path / benchmark.PARTIAL)
    assert len(partial) == 3 and {r["rows"] for r in partial} == {10}  # the first unit, flushed

    # Resuming runs only what is missing and ends as an uninterrupted run would.
    monkeypatch.setattr(benchmark, "run_unit", real_run_unit)
    assert bench(tmp_path, "--no-plots", "--resume", sizes=("10",)) == 0
    assert bench(tmp_path / "g10", "--no-plots", sizes=("10",)) == 0
    expected = report.sort_records(load(reference / "results.jsonl") + load(tmp_path / "g10" / "results.jsonl"))
    assert untimed(tmp_path / "results.jsonl") == [report.without_timing(r) for r in expected]


def test_sigkilled_run_resumes_to_the_uninterrupted_result(tmp_path):
    argv = [
        "benchmark",
        "--methods",
        methods(),
        "--sizes",
        *map(str, range(5, 13)),
        "--mazes",
        "2",
        "--agents",
        "2",
        "--workers",
        "1",
        "--no-plots",
    ]
    process = subprocess.Popen(
        [sys.executable, "-m", "bamax.cli", *argv, "--out", str(tmp_path / "killed")],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    partial = tmp_path / "killed" / benchmark.PARTIAL
    deadline = time.monotonic() + 60
    while process.poll() is None and time.monotonic() < deadline:
        if partial.exists() and partial.stat().st_size > 0:
            process.send_signal(signal.SIGKILL)
            break
        time.sleep(0.002)
    process.wait()
    if process.returncode == 0:
        pytest.skip("the run finished before it could be killed")
    assert not (tmp_path / "killed" / "results.jsonl").exists()
    assert main(argv + ["--out", str(tmp_path / "killed"), "--resume"]) == 0
    assert main(argv + ["--out", str(tmp_path / "whole")]) == 0
    assert untimed(tmp_path / "killed" / "results.jsonl") == untimed(tmp_path / "whole" / "results.jsonl")


def test_shards_merge_into_the_full_run(reference, tmp_path):
    for i in range(2):
        assert bench(tmp_path / f"s{i}", "--no-plots", "--shard", f"{i}/2") == 0
    sizes = [len(load(tmp_path / f"s{i}" / "results.jsonl")) for i in range(2)]
    assert sizes[0] > sizes[1] > 0  # mazes 0, 2 and maze 1
    assert (
        main(
            [
                "benchmark",
                "--merge",
                str(tmp_path / "s0"),
                str(tmp_path / "s1" / "results.jsonl"),
                "--out",
                str(tmp_path / "all"),
                "--no-plots",
            ]
        )
        == 0
    )
    assert untimed(tmp_path / "all" / "results.jsonl") == untimed(reference / "results.jsonl")
    assert (tmp_path / "all" / "table.md").read_text() == (reference / "table.md").read_text()


def test_merge_refuses_conflicting_records(reference, tmp_path):
    records = load(reference / "results.jsonl")
    records[0]["steps"] += 1
    (tmp_path / "other.jsonl").write_text("".join(report.record_line(r) for r in records))
    with pytest.raises(BamaxError, match="conflicting"):
        benchmark.merge_records(load(reference / "results.jsonl"), records)
    code = main(
        [
            "benchmark",
            "--merge",
            str(reference),
            str(tmp_path / "other.jsonl"),
            "--out",
            str(tmp_path / "m"),
            "--no-plots",
        ]
    )
    assert code == 2


def test_corrupt_line_inside_results_is_an_error(reference, tmp_path):
    lines = (reference / "results.jsonl").read_text().splitlines(keepends=True)
    (tmp_path / "results.jsonl").write_text(lines[0] + "{oops\n" + "".join(lines[1:]))
    assert bench(tmp_path, "--no-plots", "--resume") == 2


@pytest.mark.parametrize(
    "argv",
    [
        ["--methods", "no-such-method"],
        ["--methods", " , "],
        ["--sizes", "0"],
        ["--sizes", "1"],  # a 1x1 grid has one cell
        ["--sizes", "201"],
        ["--sizes", "2", "--agents", "5"],
        ["--mazes", "0"],
        ["--shard", "2/2"],
        ["--shard", "x"],
        ["--shard", "2/3"],  # two mazes: shard 2 of 3 holds none
        ["--workers", "0"],
    ],
)
def test_bad_input_is_refused_before_any_work(tmp_path, capsys, argv):
    out = tmp_path / "out"
    base = ["benchmark", "--methods", "random", "--sizes", "4", "--mazes", "2", "--out", str(out)]
    assert main(base + argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")
    assert not out.exists()


def test_report_only_without_results_is_an_error(tmp_path, capsys):
    assert main(["benchmark", "--report-only", "--out", str(tmp_path)]) == 2
    assert "no results file" in capsys.readouterr().err


def test_default_methods_are_every_explorer_but_the_opt_in_ones():
    from argparse import Namespace

    from bamax.experiments.benchmark import OPT_IN_METHODS, choose_methods

    names = choose_methods(Namespace(methods=None, checkpoint=None))
    assert not set(names) & set(OPT_IN_METHODS)
    for paper_method in ("dfs", "bfs", "collab-dfs", "collab-bfs", "bamax-paper"):
        assert paper_method in names
    assert {"nearest-frontier", "minpos", "hungarian", "pocket", "bamax"} <= set(names)


def test_resume_refuses_episodes_of_another_checkpoint(tmp_path, capsys):
    from bamax.cli import main
    from bamax.explorers.learned import SHIPPED_MODEL

    out = tmp_path / "r"
    base = [
        "benchmark",
        "--methods",
        "bamax",
        "--sizes",
        "4",
        "--mazes",
        "2",
        "--workers",
        "1",
        "--no-plots",
        "--out",
        str(out),
    ]
    assert main(base) == 0
    records = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert all(len(r["policy"]) == 16 for r in records)
    other = tmp_path / "other.safetensors"
    other.write_bytes(SHIPPED_MODEL.read_bytes())  # same weights and config: same fingerprint, resume is fine
    other.with_suffix(".json").write_bytes(SHIPPED_MODEL.with_suffix(".json").read_bytes())
    assert main(base + ["--resume", "--checkpoint", str(other)]) == 0
    other.with_suffix(".json").write_text('{"config": {"mask": "open"}}')  # same weights, another config
    capsys.readouterr()
    assert main(base + ["--resume", "--checkpoint", str(other)]) == 2
    assert "another checkpoint" in capsys.readouterr().err
    records[0]["policy"] = "0" * 16  # as if made by another checkpoint
    (out / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    capsys.readouterr()
    assert main(base + ["--resume"]) == 2
    assert "another checkpoint" in capsys.readouterr().err


def test_max_steps_caps_every_episode_and_resume_keeps_to_one_cap(tmp_path, capsys):
    """``--max-steps`` replaces SPEC's 4 * rows * cols cap (bfs needs more on trees); a folder
    holds one cap: resuming it under another is refused with exit 2."""
    from bamax.cli import main

    out = tmp_path / "r"
    base = [
        "benchmark",
        "--methods",
        "bfs",
        "--sizes",
        "12",
        "--mazes",
        "3",
        "--family",
        "perfect",
        "--workers",
        "1",
        "--no-plots",
        "--out",
        str(out),
    ]
    assert main(base + ["--max-steps", "20"]) == 0
    records = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert {r["max_steps"] for r in records} == {20} and all(r["steps"] <= 20 for r in records)
    assert not any(r["completed"] for r in records)
    capsys.readouterr()
    assert main(base + ["--resume"]) == 2  # the default cap, 4 * 12 * 12
    assert "capped at 20 steps" in capsys.readouterr().err
    assert main(base + ["--max-steps", "5000"]) == 0  # a new run (no --resume) replaces the folder's results
    records = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert all(r["completed"] and r["max_steps"] == 5000 for r in records)


def test_warm_up_runs_one_short_unit_per_method_before_the_pool_starts():
    units = [
        benchmark.Unit("dfs", 20, 20, 4, 0, (1, 2, 3)),
        benchmark.Unit("dfs", 10, 10, 4, 0, (4, 5)),
        benchmark.Unit("pocket", 40, 40, 4, 0, (6,)),
    ]
    warm = benchmark.warm_up_units(units)
    assert [(u.method, u.rows, u.maze_seeds) for u in warm] == [("dfs", 10, (4,)), ("pocket", 40, (6,))]


def test_remembered_intervals_are_those_computed_afresh():
    values = [float((7 * i * i) % 23) + i / 7 for i in range(30)]
    first = report.mean_ci(values, "steps|x")
    first["ci_low"] = -1.0  # a caller's change stays in its own copy
    report.forget_intervals()
    fresh = report.mean_ci(values, "steps|x")
    assert report.mean_ci(values, "steps|x") == fresh and fresh["ci_low"] != -1.0
    assert report.mean_ci(values[::-1], "steps|x")["mean"] == fresh["mean"]  # another key, same mean
    assert report.mean_ci(values, "steps|y") != fresh  # the label seeds the bootstrap


class _ShuffledPool:
    """A stand-in pool: a thread ends the units handed out in a seeded random order and logs
    ("start" / "end", unit) events; a unit's "records" are the unit itself."""

    def __init__(self, seed: int, fail: str | None = None):
        import random
        import threading

        self.random, self.fail, self.log = random.Random(seed), fail, []
        self.pending: list = []
        self.changed = threading.Condition()
        threading.Thread(target=self._work, daemon=True).start()

    def apply_async(self, fn, args, callback, error_callback):
        with self.changed:
            self.log.append(("start", args[0]))
            self.pending.append((args[0], callback, error_callback))
            self.changed.notify()

    def _work(self):
        while True:
            with self.changed:
                self.changed.wait_for(lambda: self.pending)
                unit, callback, error_callback = self.pending.pop(self.random.randrange(len(self.pending)))
                self.log.append(("end", unit))
            if unit.method == self.fail:
                error_callback(BamaxError("boom"))
            else:
                callback(unit)


def _sweep_units():
    from types import SimpleNamespace

    kinds = benchmark.choose_kinds(SimpleNamespace(sizes=[6, 8]))
    methods = ["dfs", "collab-dfs", "bfs", "pocket", "nearest-frontier", "random"]
    return benchmark.plan_units(methods, kinds, list(range(10)), [2], 0, 2, set(), {m: {} for m in methods})


@pytest.mark.parametrize("seed", range(8))
def test_schedule_compiles_shared_kernels_once_and_runs_every_unit(seed):
    from bamax.explorers import compiled_code

    units = _sweep_units()
    pool = _ShuffledPool(seed)
    yielded = list(benchmark.Schedule(units, workers=2).run(pool))
    assert sorted(map(repr, yielded)) == sorted(map(repr, units))  # each unit once, no warm-up
    running, warmed = [], set()
    warm_ups = {repr(u) for u in benchmark.warm_up_units(units)}
    for event, unit in pool.log:
        if event == "end":
            running.remove(unit)
            warmed |= {unit.method} if repr(unit) in warm_ups else set()
            continue
        assert len(running) <= 2  # one unit more than the workers handed out at a time
        if repr(unit) in warm_ups:  # never two workers compiling the same kernels
            assert compiled_code(unit.method) not in {compiled_code(u.method) for u in running}
        else:
            assert unit.method in warmed  # a method's units start once its kernels are compiled
        running.append(unit)


def test_schedule_raises_a_workers_error():
    with pytest.raises(BamaxError, match="boom"):
        list(benchmark.Schedule(_sweep_units(), workers=2).run(_ShuffledPool(0, fail="bfs")))


def test_the_sweeps_process_checks_bamax_paper_without_torch_and_forks(tmp_path):
    # Workers fork only from a process without torch (its thread pools do not survive a fork).
    script = (
        "import sys; import bamax.experiments.benchmark as b; start = b.start_pool\n"
        "def spy(n):\n"
        "    print('torch:', 'torch' in sys.modules, 'start:', b._process_context().get_start_method())\n"
        "    return start(n)\n"
        "b.start_pool = spy\n"
        "from bamax.cli import main\n"
        f"main(['benchmark', '--methods', 'bamax-paper,dfs', '--sizes', '4', '--mazes', '2', '--workers', '2',"
        f" '--no-plots', '--out', {str(tmp_path)!r}])\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "torch: False start: fork" in done.stdout
    assert {r["method"] for r in load(tmp_path / "results.jsonl")} == {"bamax-paper", "dfs"}

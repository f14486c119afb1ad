"""Outputs (issue 20, classes 2-4): every output checked before any is written, nothing that is
not a regular file replaced, no input overwritten, no saved record lost, resume keyed on content."""

from __future__ import annotations

import hashlib
import json
import os
import stat
from pathlib import Path

import pytest

from bamax.cli import main
from bamax.core.errors import BamaxError
from bamax.core.files import atomic_write_text, check_output_folder, check_outputs
from bamax.experiments import benchmark
from bamax.maze import load_mask_file


def digests(folder: Path) -> dict[str, str]:
    """Every regular file under ``folder`` (by content) and every other entry (by type)."""
    out = {}
    for path in sorted(folder.rglob("*")):
        info = path.lstat()
        if stat.S_ISREG(info.st_mode):
            out[str(path.relative_to(folder))] = hashlib.sha256(path.read_bytes()).hexdigest()
        elif not stat.S_ISDIR(info.st_mode):
            out[str(path.relative_to(folder))] = stat.filemode(info.st_mode)[0]
    return out


SMALL = ["benchmark", "--methods", "dfs", "--sizes", "4", "--mazes", "2", "--workers", "1", "--no-plots"]


def run(argv, capsys) -> tuple[int, str]:
    capsys.readouterr()
    code = main([str(a) for a in argv])
    return code, capsys.readouterr().err


def one_error(code: int, err: str) -> bool:
    return code == 2 and err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err


# -- the checks -------------------------------------------------------------------------
def test_non_regular_outputs_are_refused_and_never_replaced(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    (tmp_path / "folder").mkdir()
    for path, words in ((fifo, "FIFO"), (Path("/dev/null"), "device"), (tmp_path / "folder", "directory")):
        with pytest.raises(BamaxError, match=words):
            check_outputs([path])
        with pytest.raises(BamaxError, match=words):
            atomic_write_text(path, "x")  # the writer itself checks too (no command plans for it)
    assert stat.S_ISFIFO(fifo.lstat().st_mode) and stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_symlinks_are_written_through_to_a_regular_file_only(tmp_path):
    target = tmp_path / "real.json"
    target.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    atomic_write_text(link, "new")
    assert link.is_symlink() and target.read_text() == "new"  # the link stays, its file is replaced
    dangling = tmp_path / "dangling.json"
    dangling.symlink_to(tmp_path / "absent.json")
    to_device = tmp_path / "null.json"
    to_device.symlink_to("/dev/null")
    for path, words in ((dangling, "symlink to nothing"), (to_device, "symlink to a device")):
        with pytest.raises(BamaxError, match=words):
            atomic_write_text(path, "x")
    assert not (tmp_path / "absent.json").exists()


def test_an_output_may_not_be_an_input_or_another_output(tmp_path):
    source = tmp_path / "in.json"
    source.write_text("{}")
    hard = tmp_path / "hard.json"
    os.link(source, hard)
    soft = tmp_path / "soft.json"
    soft.symlink_to(source)
    for out in (source, hard, soft, tmp_path / "." / "in.json"):
        with pytest.raises(BamaxError, match="same file as the input"):
            check_outputs([out], [source])
    (tmp_path / "b").mkdir()
    with pytest.raises(BamaxError, match="same file as the output"):
        check_outputs([tmp_path / "a.json", tmp_path / "b" / ".." / "a.json"])
    with pytest.raises(BamaxError, match="output --png .*x.json is the same file as the output --out .*x.json"):
        check_outputs({"--out": tmp_path / "x.json", "--png": tmp_path / "x.json"})
    assert check_outputs([tmp_path / "a.json", None, tmp_path / "b.json"], [source]) == [
        tmp_path / "a.json",
        tmp_path / "b.json",
    ]


def test_output_folders(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(BamaxError, match="not a folder"):
        check_output_folder(tmp_path / "file")
    with pytest.raises(BamaxError, match="empty"):
        check_output_folder("")
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    os.mkfifo(run_dir / "results.jsonl")
    with pytest.raises(BamaxError, match="FIFO"):
        check_output_folder(run_dir, benchmark.OUTPUT_NAMES)
    assert check_output_folder(tmp_path / "new", benchmark.OUTPUT_NAMES) == tmp_path / "new"
    assert not (tmp_path / "new").exists()  # checking creates nothing


# -- the commands -----------------------------------------------------------------------
def test_commands_check_every_output_before_writing_any(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("kept.json").write_text("keep me")
    Path("plan.txt").write_text("####\n#..#\n####\n")
    assert main(["episode", "--size", "4", "--method", "dfs", "--agents", "2", "--out", "e.json"]) == 0
    os.mkfifo("pipe")
    before = digests(tmp_path)
    for argv in (
        ["maze", "--size", "5", "--out", "kept.json", "--png", "missing_dir/m.png"],
        ["maze", "--size", "5", "--out", "kept.json", "--png", "kept.json"],
        ["maze", "--mask", "plan.txt", "--out", "plan.txt"],
        ["maze", "--size", "5", "--out", "pipe"],
        ["view", "e.json", "--out", "e.json"],
        ["view", "e.json", "--out", "pipe"],
        ["episode", "--maze", "kept.json", "--method", "dfs", "--out", "kept.json"],
        ["episode", "--size", "4", "--method", "dfs", "--out", "kept.json", "--gif", "missing_dir/e.gif"],
        ["benchmark", "--methods", "dfs", "--sizes", "4", "--mazes", "1", "--out", "kept.json"],
    ):
        code, err = run(argv, capsys)
        assert one_error(code, err), (argv, code, err)
    assert digests(tmp_path) == before


def test_sweep_and_training_folders_are_checked_before_the_run(tmp_path, capsys):
    study = ["generalise", "--methods", "dfs", "--family", "paper", "--shape", "rect", "--mazes", "1"]
    for name, argv in (
        ("results.jsonl", study),
        ("rank_heatmap.png", study),
        ("config.json", ["train", "--recipe", "paper", "--size", "4", "--episodes", "2"]),
        ("best.safetensors", ["train", "--set", "rounds=1"]),
        ("table.md", [*SMALL, "--report-only"]),
    ):
        folder = tmp_path / name.replace(".", "-")
        folder.mkdir()
        os.mkfifo(folder / name)
        code, err = run([*argv, "--out", folder], capsys)
        assert one_error(code, err) and "FIFO" in err, (argv, err)
        assert os.listdir(folder) == [name]


# -- no record lost ---------------------------------------------------------------------
def test_a_saved_partial_is_never_overwritten(tmp_path):
    partial = tmp_path / benchmark.PARTIAL
    contents = []
    for number in range(3):
        contents.append(f'{{"unfinished": {number}}}\n')
        partial.write_text(contents[-1])
        benchmark.set_aside_partial(partial)
        assert not partial.exists()
    saved = sorted(tmp_path.glob(benchmark.PARTIAL + ".old*"))
    assert [p.name for p in saved] == [benchmark.PARTIAL + s for s in (".old", ".old.2", ".old.3")]
    assert sorted(p.read_text() for p in saved) == sorted(contents)
    partial.write_text("")  # an empty partial holds no record: removed, not saved
    benchmark.set_aside_partial(partial)
    assert not partial.exists() and len(list(tmp_path.glob("*.old*"))) == 3


def test_two_failing_runs_keep_the_first_runs_records(tmp_path, capsys, monkeypatch):
    """The issue's case: a failing run set the partial aside as .old, a second failing run moved
    its own empty partial over it. Now the empty one is dropped and .old keeps its records."""
    out = tmp_path / "r"
    out.mkdir()
    records = '{"method": "dfs", "from": "the run before"}\n'
    (out / benchmark.PARTIAL).write_text(records)

    def crash(unit):
        raise BamaxError("a unit failed")

    monkeypatch.setattr(benchmark, "run_unit", crash)
    for _ in range(2):
        code, err = run([*SMALL, "--out", out], capsys)
        assert code == 2 and "a unit failed" in err
    assert (out / (benchmark.PARTIAL + ".old")).read_text() == records
    assert sorted(p.name for p in out.iterdir()) == [benchmark.PARTIAL, benchmark.PARTIAL + ".old"]
    monkeypatch.undo()
    (out / benchmark.PARTIAL).write_text('{"a second": "unfinished run"}\n')
    assert main([*SMALL, "--out", str(out)]) == 0
    assert (out / (benchmark.PARTIAL + ".old")).read_text() == records
    assert (out / (benchmark.PARTIAL + ".old.2")).read_text() == '{"a second": "unfinished run"}\n'


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished small benchmark folder (its results are reused read-only)."""
    out = tmp_path_factory.mktemp("finished") / "r"
    assert main([*SMALL, "--out", str(out)]) == 0
    return out


def _with_bad_record(finished: Path, folder: Path, edit) -> Path:
    folder.mkdir()
    lines = (finished / "results.jsonl").read_text().splitlines()
    record = json.loads(lines[0])
    edit(record)
    lines.insert(1, json.dumps(record))
    (folder / "results.jsonl").write_text("\n".join(lines) + "\n")
    return folder


def test_a_failing_merge_or_report_changes_no_file(finished, tmp_path, capsys):
    dest = tmp_path / "dest"
    dest.mkdir()
    for name in ("results.jsonl", "summary.json", "table.md"):
        (dest / name).write_bytes((finished / name).read_bytes())
    bad = {
        "steps": _with_bad_record(finished, tmp_path / "steps", lambda r: r.update(steps="many")),
        "coverage": _with_bad_record(finished, tmp_path / "coverage", lambda r: r.update(coverage=[1, "x"])),
        "rows": _with_bad_record(finished, tmp_path / "rows", lambda r: r.update(rows=True)),
    }
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "results.jsonl").write_text("")
    before = digests(tmp_path)
    for field, folder in bad.items():
        code, err = run([*SMALL, "--merge", folder, "--out", dest], capsys)
        assert one_error(code, err) and "line 2" in err and repr(field) in err, err
        code, err = run([*SMALL, "--report-only", "--out", folder], capsys)
        assert one_error(code, err) and f"{folder / 'results.jsonl'} line 2" in err, err
    code, err = run([*SMALL, "--merge", tmp_path / "empty", "--out", tmp_path / "new"], capsys)
    assert one_error(code, err) and "no benchmark records" in err
    assert digests(tmp_path) == before and not (tmp_path / "new").exists()


def test_merging_an_empty_folder_into_a_new_one_leaves_nothing(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    before = digests(tmp_path)
    code, err = run([*SMALL, "--merge", tmp_path / "empty", "--out", tmp_path / "new"], capsys)
    assert one_error(code, err)
    assert digests(tmp_path) == before and not (tmp_path / "new").exists()


# -- resume keys on content -------------------------------------------------------------
MASKED = ["benchmark", "--methods", "dfs", "--mazes", "2", "--workers", "1", "--no-plots"]


def test_resume_keys_on_the_masks_cells_not_its_file_name(tmp_path, capsys):
    plan, out = tmp_path / "plan.txt", tmp_path / "r"
    plan.write_text("#####\n#####\n")
    assert main([*MASKED, "--mask", str(plan), "--out", str(out)]) == 0
    records = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert {r["mask_sha256"] for r in records} == {benchmark.mask_digest(load_mask_file(plan))}
    assert main([*MASKED, "--mask", str(plan), "--out", str(out), "--resume"]) == 0  # same cells: nothing to run
    plan.write_text("####.\n#####\n")  # same name, same grid, other cells
    before = digests(out)
    code, err = run([*MASKED, "--mask", plan, "--out", out, "--resume"], capsys)
    assert one_error(code, err) and "another mask" in err, err
    for record in records:  # records of bamax 0.2 (no hash) cannot be trusted either
        del record["mask_sha256"]
    (out / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    before = digests(out)
    code, err = run([*MASKED, "--mask", plan, "--out", out, "--resume"], capsys)
    assert one_error(code, err) and "without a hash" in err, err
    assert digests(out) == before


def test_a_failing_resume_keeps_every_saved_byte(finished, tmp_path, capsys, monkeypatch):
    """The partial keeps its bytes (a half-written tail is cut, records are only appended) and
    results.jsonl is not touched; every record read is still there for the next --resume."""
    out = tmp_path / "r"
    out.mkdir()
    lines = (finished / "results.jsonl").read_text().splitlines(keepends=True)
    (out / "results.jsonl").write_text(lines[0])
    (out / benchmark.PARTIAL).write_text(lines[1] + lines[1][:20])  # a killed writer's tail
    results_before = (out / "results.jsonl").read_bytes()

    def crash(unit):
        raise BamaxError("a unit failed")

    monkeypatch.setattr(benchmark, "run_unit", crash)
    code, err = run([*SMALL, "--out", out, "--resume", "--sizes", "5"], capsys)
    assert code == 2 and "a unit failed" in err
    assert (out / "results.jsonl").read_bytes() == results_before
    assert (out / benchmark.PARTIAL).read_text() == lines[1]
    monkeypatch.undo()
    assert main([*SMALL, "--out", str(out), "--resume"]) == 0
    assert (out / "results.jsonl").read_text() == "".join(lines)  # both records kept, none rerun

"""`bamax benchmark --ray`: on a real local Ray instance the results equal a local run's, also
when a worker is killed mid-task (Ray reruns it); without --ray, Ray is never imported."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from bamax.cli import main
from bamax.experiments import benchmark, report

if os.environ.get("CI"):
    import ray  # CI installs the [ray] extra: a missing Ray is a failure there, not a skip
else:
    ray = pytest.importorskip("ray")

SWEEP = ["benchmark", "--methods", "dfs,collab-bfs", "--sizes", "6", "8", "--mazes", "4", "--agents", "3", "--no-plots"]


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, logging_level="ERROR", log_to_driver=False)
    yield ray
    ray.shutdown()


def untimed(folder) -> list[dict]:
    lines = (folder / "results.jsonl").read_text().splitlines()
    return [report.without_timing(json.loads(line)) for line in lines]


def test_ray_results_equal_a_local_run_even_when_a_worker_dies(local_ray, tmp_path, monkeypatch):
    assert main([*SWEEP, "--out", str(tmp_path / "local"), "--workers", "1"]) == 0
    assert main([*SWEEP, "--out", str(tmp_path / "ray"), "--ray"]) == 0
    assert untimed(tmp_path / "ray") == untimed(tmp_path / "local")

    # The first attempt of one unit kills its worker process; Ray must run it again.
    marker = tmp_path / "killed-once"
    run_unit = benchmark.run_unit

    def dies_once(unit):
        if unit.method == "dfs" and unit.rows == 8 and not marker.exists():
            marker.write_text(str(os.getpid()))
            os._exit(1)
        return run_unit(unit)

    monkeypatch.setattr(benchmark, "run_unit", dies_once)
    assert main([*SWEEP, "--out", str(tmp_path / "killed"), "--ray"]) == 0
    assert marker.exists()  # a worker really died
    assert untimed(tmp_path / "killed") == untimed(tmp_path / "local")
    assert not (tmp_path / "killed" / benchmark.PARTIAL).exists()


def test_resume_on_ray_completes_a_partial_run(local_ray, tmp_path):
    out = tmp_path / "resumed"
    assert main([*SWEEP, "--out", str(out), "--workers", "1"]) == 0
    full = untimed(out)
    lines = (out / "results.jsonl").read_text().splitlines()
    (out / "results.jsonl").write_text("\n".join(lines[: len(lines) // 2]) + "\n")
    assert main([*SWEEP, "--out", str(out), "--ray", "--resume"]) == 0
    assert untimed(out) == full


def test_without_the_flag_ray_is_not_imported(tmp_path):
    code = (
        "import sys; from bamax.cli import main; "
        f"main({[*SWEEP, '--out', str(tmp_path / 'plain'), '--workers', '1']!r}); "
        "print('ray' in sys.modules)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip().splitlines()[-1] == "False"


def test_train_seeds_on_ray_trains_every_seed_and_reports_bad_flags(local_ray, tmp_path, capsys):
    out = tmp_path / "seeds"
    argv = [
        "train-seeds",
        "--recipe",
        "paper",
        "--seeds",
        "3",
        "4",
        "--size",
        "5",
        "--agents",
        "2",
        "--episodes",
        "2",
        "--out",
        str(out),
    ]
    assert main([*argv, "--ray"]) == 0
    for seed in (3, 4):
        config = json.loads((out / f"seed-{seed}" / "config.json").read_text())
        assert config["seed"] == seed and (out / f"seed-{seed}" / "best.safetensors").exists()
    assert "seed 4: trained 2 episodes" in capsys.readouterr().out
    # Bad flags fail before anything runs; a seed that fails later is reported with its error.
    assert main([*argv[:-2], "--out", str(tmp_path / "bad"), "--set", "no_such_field=1", "--ray"]) == 2
    assert not (tmp_path / "bad").exists()
    (tmp_path / "blocked").mkdir()
    (tmp_path / "blocked" / "seed-4").write_text("a file where the run folder should be")
    assert main([*argv[:-2], "--out", str(tmp_path / "blocked"), "--ray"]) == 2
    assert "error: training seed 4 failed (1 of 2 seeds)" in capsys.readouterr().err
    assert (tmp_path / "blocked" / "seed-3" / "best.safetensors").exists()

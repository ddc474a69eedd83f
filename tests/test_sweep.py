"""Sweeps end to end through the CLI, on the globe with the fixed strategy and few iterations:
the report written by the Hydra callback at the end of a multirun, a failing job that does not
stop its sweep, the joblib and submitit_local launchers, and random start/goal pairs."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from conftest import compose_config

#: end to end through real runs: `make test-fast` leaves them out
pytestmark = pytest.mark.slow

TINY = [
    "+experiment=sphere_local",
    "strategy=fixed",
    "recording.enabled=false",
    "stop.max_iterations=6",
    "workers=1",
]
NO_PLOTS = "hydra.callbacks.sweep_report.plots=false"


def rows(sweep: Path) -> list[dict]:
    with open(sweep / "summary.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def sweep_cli(cli, cache_dir, sweep: Path, *args: str, code: int = 0):
    proc = cli("run", "-m", *TINY, f"cache_dir={cache_dir}", f"hydra.sweep.dir={sweep}", *args)
    assert proc.returncode == code, proc.stderr[-3000:]
    return proc


def test_multirun_writes_the_report_and_a_failing_job_does_not_stop_the_sweep(
    cli, cache_dir, tmp_path
):
    sweep = tmp_path / "sweep"
    # the sweep goes on past the failed job, reports, then exits 1: a script sees it
    proc = sweep_cli(cli, cache_dir, sweep, "task.goal=atlantis,lat+30_lon+015", code=1)
    assert "Traceback" not in proc.stderr
    assert proc.stderr.rstrip().splitlines()[-1] == (
        f"error: 1 of 2 jobs did not run to an end; see {sweep / 'summary.md'}"
    )
    assert "error: job 0: task.goal: 'atlantis' is neither" in proc.stderr
    got = rows(sweep)
    assert [r["job"] for r in got] == ["0", "1"]
    assert got[0]["status"] == "error" and "atlantis" in got[0]["reason"]
    assert got[1]["status"] in ("converged", "timeout") and got[1]["iterations"] == "6"
    assert "task.goal=lat+30_lon+015" in got[1]["overrides"]
    md = (sweep / "summary.md").read_text()
    assert "2 jobs: " in md and "| 1 | `task.goal=lat+30_lon+015` |" in md
    for name in ("routes.png", "error.png", "matches.png"):
        assert (sweep / name).stat().st_size > 5_000
    trace = json.loads((sweep / "1" / "trace.json").read_text())
    assert trace["iteration"] == list(range(1, 7)) and len(trace["position"]) == 6
    assert "sweep: 2 jobs (1 error" in proc.stdout


def test_a_bug_in_one_job_is_logged_and_the_sweep_goes_on(cli, cache_dir, tmp_path):
    sweep = tmp_path / "bug"
    proc = cli(
        "run",
        "-m",
        *TINY,
        "plugins=[plugin_buggy]",
        "strategy.name=buggy,fixed",
        f"cache_dir={cache_dir}",
        f"hydra.sweep.dir={sweep}",
        NO_PLOTS,
        env={"PYTHONPATH": str(Path(__file__).parent)},
    )
    assert proc.returncode == 1, proc.stderr[-3000:]
    assert "error: job 0 failed (ZeroDivisionError: a bug in a strategy); see" in proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr
    got = rows(sweep)
    assert got[0]["status"] == "error" and "ZeroDivisionError" in got[0]["reason"]
    assert got[0]["strategy"] == "buggy" and got[1]["status"] != "error"
    assert "Traceback" in (sweep / "0" / "run.log").read_text()  # for whoever fixes the bug


def test_a_bug_in_a_single_run_is_one_line_and_its_traceback_in_the_log(cli, cache_dir, tmp_path):
    """The review's case 126: a plugin's bug is no user mistake (exit 1, not 2), but the
    console has one line; the traceback is in run.log, the result.json says error."""
    run = tmp_path / "run"
    proc = cli(
        "run",
        *TINY,
        "plugins=[plugin_buggy]",
        "strategy.name=buggy",
        f"cache_dir={cache_dir}",
        f"hydra.run.dir={run}",
        env={"PYTHONPATH": str(Path(__file__).parent)},
    )
    assert proc.returncode == 1
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert lines == [
        "error: the run failed with a bug (ZeroDivisionError: a bug in a strategy); traceback "
        f"in {run / 'run.log'}"
    ]
    assert "Traceback" not in proc.stdout
    assert "Traceback" in (run / "run.log").read_text()
    assert json.loads((run / "result.json").read_text())["status"] == "error"


def test_joblib_launcher_reports(cli, cache_dir, tmp_path):
    sweep = tmp_path / "joblib"
    sweep_cli(
        cli,
        cache_dir,
        sweep,
        "seed=0,1",
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
        NO_PLOTS,
    )
    got = rows(sweep)
    assert [r["status"] != "error" for r in got] == [True, True]
    assert {r["start"] for r in got} == {
        "lat+30_lon+015 perturbed (seed 0)",
        "lat+30_lon+015 perturbed (seed 1)",
    }


def test_submitit_local_launcher_reports(cli, cache_dir, tmp_path):
    sweep = tmp_path / "submitit"
    sweep_cli(cli, cache_dir, sweep, "seed=0,1", "hydra/launcher=submitit_local", NO_PLOTS)
    assert [r["status"] != "error" for r in rows(sweep)] == [True, True]


def test_random_pairs_sweep_gives_statistics(cli, cache_dir, tmp_path):
    sweep = tmp_path / "pairs"
    sweep_cli(
        cli,
        cache_dir,
        sweep,
        "task=random_pairs",
        "task.pairs=2",
        "task.pair=range(2)",
        "simulator.lat_step_deg=45",
        "simulator.lon_step_deg=90",
        "stop.max_iterations=3",
        NO_PLOTS,
    )
    got = rows(sweep)
    assert len(got) == 2
    results = [json.loads((sweep / r["job"] / "result.json").read_text()) for r in got]
    assert [r["pair"] for r in results] == [0, 1]
    assert all(r["start"] != r["goal"] for r in results)
    stats = list(csv.DictReader(open(sweep / "statistics.csv", newline="")))
    assert [(s["method"], s["tasks"]) for s in stats] == [("fixed", "2")]
    assert "## Per strategy" in (sweep / "summary.md").read_text()


def test_slurm_launcher_config_composes():
    cfg = compose_config_with_hydra(["hydra/launcher=slurm"])
    launcher = cfg.hydra.launcher
    assert launcher._target_.endswith("SlurmLauncher")
    assert launcher.cpus_per_task == 2 and launcher.timeout_min == 120
    assert cfg.hydra.callbacks.sweep_report._target_ == "framework.callbacks.SweepReport"


def compose_config_with_hydra(overrides: list[str]):
    from hydra import compose, initialize_config_dir

    from framework.app import CONF_DIR

    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=overrides, return_hydra_config=True)


def test_single_run_user_error_still_exits_2(cli, cache_dir, tmp_path):
    proc = cli(
        "run", *TINY, "task.goal=atlantis", f"cache_dir={cache_dir}",
        f"hydra.run.dir={tmp_path / 'r'}",
    )  # fmt: skip
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert not (tmp_path / "r" / "summary.md").exists()  # a single run writes no sweep report
    assert compose_config(["task=random_pairs"]).task.pairs == 20

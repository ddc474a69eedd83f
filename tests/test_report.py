"""Sweep reports from a fixture sweep (result.json, trace.json, views.json written here, no
simulation): the rows, the statistics per strategy, the figures, and bad input."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from framework.cache import atomic_write_json
from framework.errors import ConfigError, UserError
from framework.geometry import look_at
from framework.plots import angles, scene_centre
from framework.report import build_report
from framework.tasks import random_pair

PNG = b"\x89PNG\r\n\x1a\n"
COMMON = ["+experiment=sphere", "task=random_pairs"]
# (strategy, pair) -> (status, iterations)
OUTCOMES = {
    ("static", 0): ("converged", 200),
    ("static", 1): ("converged", 100),
    ("static", 2): ("lost", 40),
    ("cost_optimal", 0): ("converged", 100),
    ("cost_optimal", 1): ("converged", 80),
    ("cost_optimal", 2): ("converged", 60),
    ("distance", 0): ("diverged", 12),
    ("distance", 1): ("converged", 150),
    ("distance", 2): ("error", 0),
}


def globe_views(step: float = 45.0) -> list[dict]:
    views = []
    for lat in np.arange(90.0, -90.1, -step):
        lons = [0.0] if abs(lat) == 90 else np.arange(-180.0, 180.0, step)
        for lon in lons:
            la, lo = np.radians(lat), np.radians(lon)
            eye = 2.75 * np.array([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)])
            up = np.array([1.0, 0, 0]) if abs(lat) == 90 else np.array([0, 0, 1.0])
            views.append(
                {"id": f"lat{lat:+03.0f}_lon{lon:+04.0f}", "pose": look_at(eye, np.zeros(3), up)}
            )
    return views


def write_job(job_dir: Path, strategy: str, pair: int, views: list[dict]) -> None:
    status, iterations = OUTCOMES[(strategy, pair)]
    ids = [v["id"] for v in views]
    start, goal = ids[3 + pair], ids[10 + pair]
    overrides = [*COMMON, f"strategy={strategy}", f"task.pair={pair}"]
    result = {"overrides": overrides, "seed": 0, "experiment": "sphere", "strategy": strategy}
    if status == "error":
        result.update(status="error", reason="task.goal: cannot be reached", iterations=0)
        result.update(goal_connected=False)  # no chain of shared features joins the pair
        result.update(view_sequence=[], final_error=None, matches={"min": 0, "median": 0.0})
        atomic_write_json(job_dir / "result.json", {**result, "wall_time_s": 0.5})
        return
    route = [start, ids[8], goal]
    switches = [
        {"iteration": iterations // 3, "from": start, "to": ids[8]},
        {"iteration": 2 * iterations // 3, "from": ids[8], "to": goal},
    ]
    n = iterations
    pose = {v["id"]: v["pose"] for v in views}
    a, b = pose[start][:3, 3], pose[goal][:3, 3]
    positions = [(a + (b - a) * t).round(5).tolist() for t in np.linspace(0, 1, n)]
    trace = {
        "iteration": list(range(1, n + 1)),
        "view": [route[min(2, 3 * i // n)] for i in range(n)],
        "translation_m": np.geomspace(2.0, 0.005, n).tolist(),
        "rotation_deg": np.geomspace(90.0, 0.2, n).tolist(),
        "matches": (40 + 20 * np.sin(np.arange(n) / 5)).astype(int).tolist(),
        "position": positions,
    }
    result.update(
        status=status,
        reason="",
        iterations=iterations,
        view_sequence=route,
        final_error={"translation_m": 0.004, "rotation_deg": 0.1, "translation_rel": 0.0023},
        timing_ms={"render": 7.0},
        matches={"min": 12, "median": 50.0, "final": 60},
        start=start,
        goal=goal,
        pair=pair,
        switches=switches,
        path_length_m=3.2,
        wall_time_s=10.0 + pair,
    )
    atomic_write_json(job_dir / "result.json", result)
    (job_dir / "trace.json").write_text(json.dumps(trace))
    atomic_write_json(
        job_dir / "views.json",
        {"views": [{"id": v["id"], "pose": v["pose"].tolist(), "features": 100} for v in views]},
    )


def make_sweep(root: Path) -> Path:
    views = globe_views()
    num = 0
    for strategy in ("cost_optimal", "distance", "static"):
        for pair in range(3):
            write_job(root / str(num), strategy, pair, views)
            num += 1
    # what Hydra saves of a sweep's config: the report's baseline is the sweep's own
    (root / "multirun.yaml").write_text(
        "hydra:\n  callbacks:\n    sweep_report:\n      plots: true\n      baseline: static\n"
    )
    return root


@pytest.fixture
def sweep(tmp_path) -> Path:
    return make_sweep(tmp_path / "sweep")


@pytest.fixture(scope="module")
def reported(tmp_path_factory):
    """A fixture sweep and its report, with figures (built once: drawing takes seconds)."""
    root = make_sweep(tmp_path_factory.mktemp("reported") / "sweep")
    return root, build_report(root)


def read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_report_writes_one_row_per_job_in_job_order(reported):
    sweep, report = reported
    assert report.jobs == 9 and not report.warnings
    rows = read_csv(sweep / "summary.csv")
    assert [r["job"] for r in rows] == [str(i) for i in range(9)]
    first = rows[0]
    assert first["strategy"] == "cost_optimal" and first["status"] == "converged"
    assert first["iterations"] == "100" and first["route_views"] == "3"
    assert (
        first["overrides"]
        == "+experiment=sphere task=random_pairs strategy=cost_optimal task.pair=0"
    )
    assert float(first["translation_m"]) == 0.004 and first["matches_min"] == "12"
    assert float(first["wall_time_s"]) == 10.0
    assert rows[5]["status"] == "error" and rows[5]["translation_m"] == ""
    md = (sweep / "summary.md").read_text()
    assert "9 jobs: 6 converged, 1 diverged, 1 error, 1 lost." in md
    assert "Common overrides: `+experiment=sphere task=random_pairs`" in md
    assert "| 0 | `strategy=cost_optimal task.pair=0` | converged | 100 |" in md


def test_statistics_per_strategy_with_intervals_and_paired_ratios(reported):
    sweep, _ = reported
    stats_rows = {r["method"]: r for r in read_csv(sweep / "statistics.csv")}
    assert list(stats_rows) == ["cost_optimal", "distance", "static"]
    co, dist, static = stats_rows["cost_optimal"], stats_rows["distance"], stats_rows["static"]
    assert (co["tasks"], co["converged"], float(co["success_rate"])) == ("3", "3", 1.0)
    # a pair no chain of shared features joins is counted apart: 1 of the 2 other tasks
    assert (dist["converged"], dist["errors"], float(dist["success_rate"])) == ("1", "1", 0.5)
    assert dist["unconnected"] == "1"
    # mean iterations over the converged tasks, Student-t 95%
    its = np.array([100, 80, 60])
    low, high = stats.t.interval(0.95, 2, loc=its.mean(), scale=stats.sem(its))
    assert float(co["iterations_mean"]) == pytest.approx(80.0)
    assert float(co["iterations_ci_low"]) == pytest.approx(low)
    assert float(co["iterations_ci_high"]) == pytest.approx(high)
    # one converged task: a mean but no interval
    assert float(dist["iterations_mean"]) == 150.0 and dist["iterations_ci_low"] == ""
    # paired against static on the tasks both converged on (pairs 0 and 1): 100/200, 80/100
    ratios = np.log([0.5, 0.8])
    assert co["ratio_pairs"] == "2"
    assert float(co["ratio_vs_baseline"]) == pytest.approx(math.exp(ratios.mean()))
    lo, hi = stats.t.interval(0.95, 1, loc=ratios.mean(), scale=stats.sem(ratios))
    assert float(co["ratio_ci_low"]) == pytest.approx(math.exp(lo))
    assert float(co["ratio_ci_high"]) == pytest.approx(math.exp(hi))
    assert dist["ratio_pairs"] == "1" and float(dist["ratio_vs_baseline"]) == 1.5
    assert static["ratio_vs_baseline"] == ""  # the baseline itself
    # Wilson interval of 2 of 3
    ci = stats.binomtest(2, 3).proportion_ci(0.95, method="wilson")
    assert float(static["success_ci_low"]) == pytest.approx(ci.low)
    md = (sweep / "summary.md").read_text()
    assert "## Per strategy" in md
    assert "| `cost_optimal` | 3 | 3 | 100% (44–100) | 80.0 (30.3–129.7) |" in md


def test_report_draws_the_figures(reported):
    sweep, report = reported
    for name in ("routes.png", "error.png", "matches.png", "statistics.png"):
        data = (sweep / name).read_bytes()
        assert data.startswith(PNG) and len(data) > 10_000, name
        assert sweep / name in report.written
        assert f"![{name[:-4]}]({name})" in (sweep / "summary.md").read_text()
    assert not list(sweep.glob(".*"))  # atomic writes leave no temporary files


def test_report_without_plots_and_a_single_run_directory(sweep):
    report = build_report(sweep / "0", plots=False)
    assert report.jobs == 1
    assert not (sweep / "0" / "routes.png").exists()
    assert "## Per strategy" not in (sweep / "0" / "summary.md").read_text()


def test_a_job_that_failed_validation_still_counts_for_its_strategy(sweep):
    result = json.loads((sweep / "5" / "result.json").read_text())
    del result["strategy"]  # validation failed before the plugin names were read
    atomic_write_json(sweep / "5" / "result.json", result)
    build_report(sweep, plots=False)
    assert read_csv(sweep / "summary.csv")[5]["strategy"] == "distance"


def test_speed_and_recording_overrides_do_not_make_a_method(sweep):
    for job, extra in (("0", "workers=2"), ("1", "recording.enabled=false")):
        result = json.loads((sweep / job / "result.json").read_text())
        result["overrides"].append(extra)
        atomic_write_json(sweep / job / "result.json", result)
    build_report(sweep, plots=False)
    methods = [r["method"] for r in read_csv(sweep / "statistics.csv")]
    assert methods == ["cost_optimal", "distance", "static"]


def test_unreadable_result_is_listed_with_a_warning(sweep):
    (sweep / "4" / "result.json").write_text("{not json")
    report = build_report(sweep, plots=False)
    assert len(report.warnings) == 1 and "4/result.json" in report.warnings[0]
    rows = read_csv(sweep / "summary.csv")
    assert rows[4]["status"] == "unreadable"


def test_a_summary_whose_jobs_became_unreadable_is_kept_beside_the_new_one(sweep):
    """Its rows of those jobs may be the only copy left of what they did."""
    build_report(sweep, plots=False)
    earlier = (sweep / "summary.csv").read_text()
    assert read_csv(sweep / "summary.csv")[4]["status"] != "unreadable"
    (sweep / "4" / "result.json").write_text('{"status": "conv')  # truncated
    report = build_report(sweep, plots=False)
    assert (sweep / "summary.previous.csv").read_text() == earlier
    assert any("summary.previous.csv" in w for w in report.warnings)
    assert read_csv(sweep / "summary.csv")[4]["status"] == "unreadable"


def test_an_earlier_summary_in_another_encoding_is_kept_byte_for_byte(sweep):
    earlier = b"\xff\xfe\x00\x01 written by another tool"
    (sweep / "summary.csv").write_bytes(earlier)
    (sweep / "4" / "result.json").write_text('{"status": "conv')  # truncated
    build_report(sweep, plots=False)
    assert (sweep / "summary.previous.csv").read_bytes() == earlier


def test_a_report_file_that_is_a_directory_is_one_line_and_nothing_written(sweep):
    build_report(sweep, plots=False)
    before = (sweep / "summary.md").read_bytes()
    (sweep / "statistics.csv").unlink()
    (sweep / "statistics.csv").mkdir()
    with pytest.raises(UserError, match="statistics.csv' is a directory where the report"):
        build_report(sweep, plots=False)
    assert (sweep / "summary.md").read_bytes() == before


def test_a_job_directory_the_report_may_not_read_is_unreadable_not_never_started(
    sweep, monkeypatch
):
    """A directory the user may not list (another user's, chmod 000) hides whether its job
    ran: it is listed as unreadable, and the earlier summary, whose row may be the only copy
    left, is kept."""
    import errno
    import os

    build_report(sweep, plots=False)
    earlier = (sweep / "summary.csv").read_text()
    closed, scandir = str(sweep / "4"), os.scandir

    def guarded(path="."):
        if str(path) == closed:
            raise PermissionError(errno.EACCES, "Permission denied", str(path))
        return scandir(path)

    monkeypatch.setattr(os, "scandir", guarded)
    report = build_report(sweep, plots=False)
    assert any("4: cannot be read (Permission denied)" in w for w in report.warnings)
    rows = {r["job"]: r for r in read_csv(sweep / "summary.csv")}
    assert rows["4"]["status"] == "unreadable"
    assert (sweep / "summary.previous.csv").read_text() == earlier


@pytest.mark.parametrize(
    ("content", "why"),
    [('{"status": "converged"}', "converged without its iterations"), ('{"x": 1}', "no status")],
)
def test_a_result_without_what_a_result_has_is_unreadable_not_a_success(sweep, content, why):
    (sweep / "4" / "result.json").write_text(content)
    report = build_report(sweep, plots=False)
    assert len(report.warnings) == 1 and why in report.warnings[0]
    assert read_csv(sweep / "summary.csv")[4]["status"] == "unreadable"


@pytest.mark.parametrize(
    ("field", "value", "why"),
    [
        ("final_error", "x", "'final_error' is str; allowed: an object"),
        ("matches", [1], "'matches' is list; allowed: an object"),
        ("overrides", 5, "'overrides' is int; allowed: a list"),
        ("setup_s", {"graph": "x"}, "'setup_s' holds other than a number"),
        ("recoveries", 5, "'recoveries' is int; allowed: a list"),
        ("view_sequence", 5, "'view_sequence' is int; allowed: a list"),
        ("status", "banana", "status 'banana'; allowed: converged, lost, timeout,"),
        ("iterations", -5, "iterations -5; allowed: 0 or more"),
    ],
)
def test_a_result_field_of_the_wrong_type_is_unreadable_not_a_crash(sweep, field, value, why):
    """A result.json edited by hand or written by another tool: the job is listed as
    unreadable with the field named, the others are reported (no traceback)."""
    path = sweep / "4" / "result.json"
    path.write_text(json.dumps({**json.loads(path.read_text()), field: value}))
    report = build_report(sweep, plots=False)
    assert len(report.warnings) == 1 and why in report.warnings[0], report.warnings
    assert read_csv(sweep / "summary.csv")[4]["status"] == "unreadable"


@pytest.mark.parametrize(
    ("trace", "why"),
    [
        (
            {"iteration": [1, 2, 3]},
            "no list 'view' (a trace has iteration, view, translation_m, "
            "rotation_deg, matches, position)",
        ),
        ([1, 2], "not a JSON object"),
        ("{garbage", "unreadable"),
    ],
)
def test_a_trace_the_figures_cannot_draw_leaves_its_job_out_with_a_warning(sweep, trace, why):
    path = sweep / "4" / "trace.json"
    path.write_text(trace if isinstance(trace, str) else json.dumps(trace))
    (sweep / "4" / "views.json").write_text(json.dumps({"views": 5}))  # no views: ignored
    report = build_report(sweep, plots=True)
    assert [w for w in report.warnings if "trace.json" in w] == [
        f"{path}: {why}; the job is left out of the figures"
    ]
    assert (sweep / "routes.png").read_bytes().startswith(PNG)


def test_report_of_a_directory_without_results_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="no result.json under"):
        build_report(tmp_path)
    with pytest.raises(UserError, match="no such directory"):
        build_report(tmp_path / "missing")


def test_cli_report_of_an_empty_directory_is_one_line_and_exit_2(cli, tmp_path):
    proc = cli("report", str(tmp_path))
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [
        f"error: report: no result.json under '{tmp_path}' (is it a run or sweep directory?)"
    ]
    assert "Traceback" not in proc.stderr + proc.stdout


def test_a_folder_of_separate_sweeps_and_runs_is_one_line_and_nothing_written(cli, tmp_path):
    """``runs/multirun/<date>``, or ``runs/`` itself: one summary of unrelated sweeps and runs
    would mix their jobs. Refused, naming them; a folder holding one sweep is its report."""
    day = tmp_path / "day"
    make_sweep(day / "10-00-00")
    make_sweep(day / "11-00-00")
    run = day / "single" / "12-00-00"
    write_job(run, "static", 0, globe_views())
    (run / ".hydra").mkdir()
    (run / ".hydra" / "hydra.yaml").write_text("hydra:\n  mode: RUN\n")
    before = sorted(p.relative_to(day) for p in day.rglob("*"))
    proc = cli("report", "--no-plots", str(day))
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [
        f"error: report: '{day}' holds 3 separate sweeps and runs (10-00-00, 11-00-00, "
        f"single/12-00-00); allowed: one of them, e.g. python -m framework report "
        f"{day / '10-00-00'}"
    ]
    assert sorted(p.relative_to(day) for p in day.rglob("*")) == before
    (run / ".hydra" / "hydra.yaml").write_text("hydra:\n  mode: MULTIRUN\n")  # a job of DIR
    with pytest.raises(UserError, match="holds 2 separate sweeps and runs"):
        build_report(day, plots=False)
    assert build_report(day / "10-00-00", plots=False).jobs == 9
    assert build_report(day / "single", plots=False).jobs == 1


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["EMPTY/missing"], "error: report: no such directory"),
        ([], "error: the following arguments are required: SWEEP_DIR; usage:"),
        (["--colour", "EMPTY"], "error: unrecognized arguments: --colour; usage:"),
        (["EMPTY", "EMPTY"], "error: unrecognized arguments: "),
        (["--baseline=", "EMPTY"], "error: argument --baseline: empty; allowed: a strategy's"),
        (["--baseline"], "error: argument --baseline: expected one argument; usage:"),
    ],
)
def test_report_bad_arguments_are_one_line_and_exit_2(capsys, tmp_path, args, expected):
    from framework.cli import main

    args = [a.replace("EMPTY", str(tmp_path)) for a in args]
    try:
        code = main(["report", *args])
    except SystemExit as exit_:  # argparse's errors exit
        code = exit_.code
    assert code == 2
    err = capsys.readouterr().err
    assert err.splitlines() == [err.strip()] and err.startswith(expected)


def test_cli_report_rebuilds_the_summary(cli, sweep):
    proc = cli("report", "--no-plots", str(sweep))
    assert proc.returncode == 0, proc.stderr
    assert "9 jobs" in proc.stdout and (sweep / "summary.md").is_file()


def test_cli_report_of_a_sweep_with_interrupted_jobs_exits_1(cli, sweep):
    """Interrupted jobs have results (how far each got), so the report is written; but the
    sweep is not complete, and a script must see that: one error line, code 1."""
    result = sweep / "0" / "result.json"
    data = json.loads(result.read_text())
    data.update(status="interrupted", reason="not started: the sweep was interrupted")
    result.write_text(json.dumps(data))
    proc = cli("report", "--no-plots", str(sweep))
    assert proc.returncode == 1, proc.stderr
    assert [line for line in proc.stderr.splitlines() if line.startswith("error:")] == [
        "error: 1 of 9 jobs were interrupted (their results say how far each got); run the "
        "sweep again to complete it"
    ]
    assert "1 interrupted" in proc.stdout and (sweep / "summary.csv").is_file()


def test_projection_is_scene_agnostic():
    globe = [v["pose"] for v in globe_views(30.0)]
    assert np.allclose(scene_centre(globe), 0.0, atol=1e-9)
    ids = [v["id"] for v in globe_views(30.0)]
    lat_lon = angles(np.array([p[:3, 3] for p in globe]), np.zeros(3))
    k = ids.index("lat+30_lon+060")
    assert np.allclose(lat_lon[k], [60.0, 30.0])
    # a cylinder scene: rings of cameras at two heights looking at the axis (ids like r0_c00)
    ring = [
        look_at(
            np.array([2 * np.cos(a), 2 * np.sin(a), h]), np.array([0, 0, h]), np.array([0, 0, 1.0])
        )
        for h in (0.5, 1.5)
        for a in np.radians(np.arange(0, 360, 45))
    ]
    assert np.allclose(scene_centre(ring), [0, 0, 1.0], atol=1e-9)


def test_random_pairs_are_seeded_distinct_and_prefix_stable():
    ids = [f"v{i}" for i in range(10)]
    pairs = [random_pair(ids, 20, i, seed=0) for i in range(20)]
    assert all(s != g for s, g in pairs)
    assert len(set(pairs)) > 10
    assert pairs[:5] == [random_pair(ids, 5, i, seed=0) for i in range(5)]
    assert pairs != [random_pair(ids, 20, i, seed=1) for i in range(20)]
    with pytest.raises(ConfigError, match=r"task.pair: 20 is not in 0..19"):
        random_pair(ids, 20, 20, seed=0)


def test_the_ratios_are_against_the_sweeps_baseline_or_the_one_asked_for(sweep):
    """No strategy's name in the core: the baseline comes from the sweep's config
    (``hydra.callbacks.sweep_report.baseline``) or ``report --baseline``; none, no ratios."""
    build_report(sweep, plots=False)
    by = {r["strategy"]: r for r in read_csv(sweep / "statistics.csv")}
    assert by["cost_optimal"]["baseline"] == "static" and by["cost_optimal"]["ratio_pairs"] == "2"
    assert "ratio vs static" in (sweep / "summary.md").read_text()
    build_report(sweep, plots=False, baseline="distance")
    by = {r["strategy"]: r for r in read_csv(sweep / "statistics.csv")}
    assert by["static"]["baseline"] == "distance" and by["distance"]["ratio_vs_baseline"] == ""
    (sweep / "multirun.yaml").unlink()
    build_report(sweep, plots=False)
    assert {r["ratio_vs_baseline"] for r in read_csv(sweep / "statistics.csv")} == {""}


def test_a_baseline_no_job_ran_is_one_line_or_a_warning(sweep, capsys):
    """``report --baseline nosuch``: one line, exit 2, nothing written; the sweep's own
    baseline setting naming no strategy of its jobs: a warning in the report."""
    from framework.report import report

    before = (sweep / "summary.csv").read_text() if (sweep / "summary.csv").exists() else None
    assert report(str(sweep), plots=False, baseline="nosuch") == 2
    err = capsys.readouterr().err
    assert err.strip().splitlines() == [
        "error: report: baseline 'nosuch' is no strategy of these jobs, so no ratios; allowed: "
        "cost_optimal, distance, static"
    ]
    after = (sweep / "summary.csv").read_text() if (sweep / "summary.csv").exists() else None
    assert after == before
    built = build_report(sweep, plots=False, baseline="nosuch")  # the sweep callback's way
    assert any("baseline 'nosuch' is no strategy" in w for w in built.warnings)


def test_an_unreachable_goal_that_a_chain_joins_counts_as_a_failure(sweep):
    from framework.summary import find_jobs, method_statistics

    path = sweep / "5" / "result.json"
    result = json.loads(path.read_text())
    assert result["status"] == "error"
    result["goal_connected"] = True  # the estimator, not the scene, cut the pair off
    path.write_text(json.dumps(result))
    jobs, _ = find_jobs(sweep)
    dist = {m.strategy: m for m in method_statistics(jobs)}["distance"]
    assert (dist.converged, dist.success.n, dist.unconnected) == (1, 3, 0)


def test_a_report_its_directory_does_not_take_is_one_line(sweep, monkeypatch, capsys):
    """A full disk under the sweep (the review's note on case 87): one line, exit 2, and the
    previous report's files as they were."""
    import errno

    import framework.report as report_module
    from framework.report import report

    assert report(str(sweep), plots=False) == 0
    before = (sweep / "summary.csv").read_bytes()

    def full(path, write):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(report_module, "atomic_write", full)
    capsys.readouterr()
    assert report(str(sweep), plots=False) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"error: report: cannot write in {sweep} (No space left on device); allowed: a "
        "writable directory with room for the report"
    ]
    assert (sweep / "summary.csv").read_bytes() == before


def test_cli_report_of_a_damaged_sweep_names_what_is_missing_and_exits_1(cli, sweep):
    """A job whose result.json cannot be read keeps its strategy (from its saved overrides),
    and jobs the sweep planned that never started are counted: the report is written, and
    ends with one error line and code 1, so a script sees that jobs are missing."""
    job = sweep / "4"
    (job / ".hydra").mkdir()
    (job / ".hydra" / "overrides.yaml").write_text("- strategy=distance\n- task.pair=1\n")
    (job / "result.json").write_text('{"status": "conv')  # truncated
    (sweep / "multirun.yaml").write_text(
        "hydra:\n  callbacks:\n    sweep_report:\n      plots: true\n      baseline: static\n"
        "  sweeper:\n    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper\n"
        "    max_batch_size: null\n    params: null\n"
        "  overrides:\n    task:\n    - strategy=cost_optimal,distance,static\n"
        "    - task.pair=range(4)\n"
    )
    proc = cli("report", "--no-plots", str(sweep))
    assert proc.returncode == 1, proc.stderr
    rows = {r["job"]: r for r in read_csv(sweep / "summary.csv")}
    assert rows["4"]["status"] == "unreadable" and rows["4"]["strategy"] == "distance"
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert errors == [
        "error: 4 of 12 jobs have no result to report (missing, running, unreadable or never "
        f"started); see {sweep / 'summary.md'}"
    ]
    assert "3 of the sweep's 12 jobs never started" in proc.stderr
    assert "'?'" not in proc.stderr and "?," not in proc.stderr


def test_planned_jobs_expand_the_sweep_as_hydra_does(tmp_path):
    from framework.report import planned_jobs

    assert planned_jobs(tmp_path) is None  # no multirun.yaml
    (tmp_path / "multirun.yaml").write_text(
        "hydra:\n  sweeper:\n    _target_: hydra._internal.core_plugins.basic_sweeper."
        "BasicSweeper\n    params:\n      seed: 0,1\n  overrides:\n    task:\n    - "
        "strategy=a,b,c\n    - +experiment=sphere\n"
    )
    assert planned_jobs(tmp_path) == 6

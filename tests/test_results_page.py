"""The results page's analyses of finished runs (benchmarks/results.py): a run's cycles closing
in on the views short of its last one, which switching early can save."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def results():
    spec = importlib.util.spec_from_file_location("results", ROOT / "benchmarks/results.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def write_run(job: Path, pair: int, strategy: str, views: list[str], phases: list[str]) -> dict:
    job.mkdir(parents=True)
    status = "converged" if views[-1] == "goal" else "lost"
    result = {"pair": pair, "strategy": strategy, "status": status, "iterations": len(views)}
    (job / "result.json").write_text(json.dumps(result))
    (job / "trace.json").write_text(json.dumps({"view": views, "phase": phases}))
    return {**result, "job": job}


def test_closing_in_counts_the_views_short_of_the_last_only(results, tmp_path):
    # three views: the far cycles towards a and b are travel, their others closing in; every
    # cycle at the goal is the arrival every strategy pays
    views = ["a"] * 5 + ["b"] * 4 + ["goal"] * 6
    phases = ["far", "far", "far", "near", "near", "far", "far", "points", "near"]
    phases += ["far", "far", "near", "near", "near", "near"]
    run = write_run(tmp_path / "0", 0, "static", views, phases)
    assert results.closing_in(run) == 2 + 2
    assert results.without_closing_in(run) == 15 - 4
    # a recovery's cycle has no row in the trace: it stays in the iterations
    assert results.without_closing_in({**run, "iterations": 16}) == 12


def test_a_single_transition_has_nothing_to_close_in_on(results, tmp_path):
    run = write_run(tmp_path / "0", 0, "static", ["goal"] * 7, ["far"] * 3 + ["near"] * 4)
    assert results.closing_in(run) == 0 and results.without_closing_in(run) == 7


def test_pairs_both_strategies_converged_on(results, tmp_path):
    write_run(tmp_path / "0", 0, "static", ["goal"] * 4, ["far"] * 4)
    write_run(tmp_path / "1", 0, "cost_optimal", ["goal"] * 3, ["far"] * 3)
    write_run(tmp_path / "2", 1, "static", ["goal"] * 4, ["far"] * 4)
    write_run(tmp_path / "3", 1, "cost_optimal", ["a"] * 3, ["far"] * 3)  # lost
    by, both = results.pair_runs(tmp_path)
    assert len(by) == 2
    assert [x["cost_optimal"]["iterations"] for x in both] == [3]
    assert results.geometric([0.5, 2.0]).startswith("1.00 (")

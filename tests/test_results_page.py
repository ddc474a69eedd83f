"""The results page's analyses of finished runs (benchmarks/results.py): switching's floor, the
cycles a run would need without closing in on any view short of its last one."""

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


def write_run(job: Path, pair: int, strategy: str, views: list[str], phases: list[str]) -> None:
    job.mkdir(parents=True)
    status = "converged" if views[-1] == "goal" else "lost"
    result = {"pair": pair, "strategy": strategy, "status": status, "iterations": len(views)}
    (job / "result.json").write_text(json.dumps(result))
    (job / "trace.json").write_text(json.dumps({"view": views, "phase": phases}))


def test_floor_keeps_travel_and_the_last_view_only(results, tmp_path):
    # three views: the far cycles towards a and b count, their closing in does not; every
    # cycle at the goal counts (the arrival every strategy pays)
    views = ["a"] * 5 + ["b"] * 4 + ["goal"] * 6
    phases = ["far", "far", "far", "near", "near", "far", "far", "points", "near"]
    phases += ["far", "far", "near", "near", "near", "near"]
    write_run(tmp_path / "0", 0, "static", views, phases)
    assert results.switching_floor(tmp_path / "0") == 3 + 2 + 6


def test_floor_of_a_single_transition_is_the_run(results, tmp_path):
    write_run(tmp_path / "0", 0, "static", ["goal"] * 7, ["far"] * 3 + ["near"] * 4)
    assert results.switching_floor(tmp_path / "0") == 7


def test_pairs_both_strategies_converged_on(results, tmp_path):
    write_run(tmp_path / "0", 0, "static", ["goal"] * 4, ["far"] * 4)
    write_run(tmp_path / "1", 0, "cost_optimal", ["goal"] * 3, ["far"] * 3)
    write_run(tmp_path / "2", 1, "static", ["goal"] * 4, ["far"] * 4)
    write_run(tmp_path / "3", 1, "cost_optimal", ["a"] * 3, ["far"] * 3)  # lost
    by, both = results.pair_runs(tmp_path)
    assert len(by) == 2
    assert [x["cost_optimal"]["iterations"] for x in both] == [3]
    assert results.geometric([0.5, 2.0]).startswith("1.00 (")

"""The edge study (job=edge_study): transitions along sampled view-graph edges, the report's
contract, its interval, and its errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from framework.edge_study import sample_edges, summarise, wilson
from framework.errors import ConfigError

#: end to end through real runs: `make test-fast` leaves them out
pytestmark = pytest.mark.slow

STUDY = [
    "+experiment=sphere",
    "job=edge_study",
    "edge_study.edges=6",
    "edge_study.budget=60",
    "workers=2",
    "recording.enabled=false",
]


def test_wilson_interval_of_known_rates():
    low, high = wilson(57, 60)
    assert low == pytest.approx(0.8628, abs=1e-3) and high == pytest.approx(0.9829, abs=1e-3)
    low, high = wilson(60, 60)
    assert high == 1.0 and low == pytest.approx(0.9398, abs=1e-3)


def test_edges_are_drawn_without_replacement_and_reproducibly():
    edges = np.array([(i, i + 1) for i in range(10)])
    a, b = sample_edges(edges, 4, seed=3), sample_edges(edges, 4, seed=3)
    np.testing.assert_array_equal(a, b)
    assert len({tuple(e) for e in a}) == 4
    assert len(sample_edges(edges, 50, seed=0)) == 10  # all of them when there are fewer


def test_repeated_texture_is_passed_over_and_the_rest_of_the_draw_kept():
    edges = np.array([(i, i + 1) for i in range(10)])
    every = sample_edges(edges, 10, seed=3)
    keep = np.ones(10, bool)
    keep[every[1, 0]] = False  # the second edge drawn is repeated texture
    drawn = sample_edges(edges, 4, seed=3, keep=keep)
    np.testing.assert_array_equal(drawn, every[[0, 2, 3, 4]])
    assert len(sample_edges(edges, 50, seed=0, keep=keep)) == 9


def test_summary_counts_arrivals_only():
    rows = [
        {"status": "converged", "iterations": 20},
        {"status": "converged", "iterations": 40},
        {"status": "lost", "iterations": 7},
        {"status": "timeout", "iterations": 80},
    ]
    report = summarise(rows, 80, "moments")
    assert report["converged"] == 2 and report["rate"] == 0.5
    assert report["median_iterations"] == 30.0
    assert report["statuses"] == {"converged": 2, "lost": 1, "timeout": 1}
    assert report["rate_ci"][0] < 0.5 < report["rate_ci"][1]


@pytest.mark.parametrize("controller", ["epipolar", "moments"])
def test_edge_study_writes_its_report(run_task, controller):
    result, out = run_task([*STUDY, f"controller={controller}"], name=f"edges_{controller}")
    assert result["status"] == "completed"
    report = json.loads((out / "edge_report.json").read_text())
    keys = {"edges", "converged", "rate", "rate_ci", "median_iterations", "budget", "controller"}
    assert keys <= set(report)
    assert report["edges"] == 6 and report["budget"] == 60 and len(report["rows"]) == 6
    assert report["controller"] == controller
    for row in report["rows"]:
        assert row["shared"] >= 15  # the experiment's edge threshold
        assert {"from", "to", "status", "iterations", "min_matches", "final_error"} <= set(row)
        if row["status"] == "converged":
            assert row["final_error"]["translation_rel"] < 0.02
    assert report["converged"] == sum(r["status"] == "converged" for r in report["rows"])
    if controller == "epipolar":
        assert report["converged"] >= 5


def test_edge_study_refuses_an_empty_budget(run_task):
    with pytest.raises(ConfigError, match="edge_study.budget: 0"):
        run_task([*STUDY, "edge_study.budget=0"])

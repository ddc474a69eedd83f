"""Navigation end to end on a coarse globe grid: teach-in, training, the view graph, switching,
and the outputs a user reads."""

from __future__ import annotations

import json

import pytest

from framework.errors import ConfigError

COARSE = [
    "+experiment=sphere",
    "training.runs=40",
    "workers=2",
    "stop.max_iterations=400",
]
# over Africa, three grid steps
ROUTE = ["task.start=lat+30_lon+000", "task.goal=lat-30_lon+030"]


def test_short_navigation_switches_views_and_converges(run_task):
    result, out = run_task([*COARSE, *ROUTE, "strategy=cost_optimal"])
    assert result["status"] == "converged", result["reason"]
    assert result["view_sequence"][-1] == "lat-30_lon+030"
    assert len(result["view_sequence"]) >= 2
    assert result["final_error"]["translation_rel"] < 0.02
    assert result["final_error"]["rotation_deg"] < 1.0
    views = {v["id"]: v for v in json.loads((out / "views.json").read_text())["views"]}
    assert len(views) == 62
    assert views["lat+30_lon+000"]["neighbours"]
    assert views["lat-30_lon+030"]["cost_to_go"] == 0.0
    assert (out / "run.rrd").stat().st_size > 10_000


def test_unreachable_goal_fails_before_the_run(run_task):
    with pytest.raises(
        ConfigError, match="cannot be reached from the start in the view graph"
    ) as err:
        run_task(
            [
                *COARSE,
                "task.start=lat+30_lon+000",
                "task.goal=south_pole",
                "graph.min_shared=100000",
            ]
        )
    assert "edges of >= 100000 shared features, graph.min_shared" in str(err.value)

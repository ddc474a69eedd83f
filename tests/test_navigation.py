"""Navigation end to end on a coarse globe grid: teach-in, training, the view graph, switching,
and the outputs a user reads."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from framework.errors import ConfigError

#: end to end through real runs: `make test-fast` leaves them out
pytestmark = pytest.mark.slow

COARSE = [
    "+experiment=sphere",
    "training.runs=40",
    "workers=2",
    "stop.max_iterations=400",
]
# over West Africa and the Gulf of Guinea, two grid steps with no edge between start and goal
ROUTE = ["task.start=lat+30_lon+000", "task.goal=lat-30_lon+000"]


def test_short_navigation_switches_views_and_converges(run_task):
    result, out = run_task([*COARSE, *ROUTE, "strategy=cost_optimal"])
    assert result["status"] == "converged", result["reason"]
    assert result["view_sequence"][-1] == "lat-30_lon+000"
    assert len(result["view_sequence"]) >= 2
    assert result["final_error"]["translation_rel"] < 0.02
    assert result["final_error"]["rotation_deg"] < 1.0
    views = {v["id"]: v for v in json.loads((out / "views.json").read_text())["views"]}
    assert len(views) == 62
    assert views["lat+30_lon+000"]["neighbours"]
    assert views["lat-30_lon+000"]["cost_to_go"] == 0.0
    assert (out / "run.rrd").stat().st_size > 10_000
    # the trace's pose and twist per cycle: the twist commanded in a cycle is the camera's
    # next step (the velocity plots of a servoing paper come from it)
    trace = json.loads((out / "trace.json").read_text())
    position, twist = np.array(trace["position"]), np.array(trace["twist"])
    rotation = Rotation.from_quat(trace["orientation"]).as_matrix()
    assert len(twist) == len(position) == len(trace["phase"]) == result["iterations"]
    assert {"far", "near"} <= set(trace["phase"])
    moved = np.einsum("kij,kj->ki", rotation[:-1], twist[:-1, :3])
    assert np.allclose(np.diff(position, axis=0), moved, atol=1e-4)


def test_unreachable_goal_fails_before_the_run_and_says_where_the_chain_breaks(run_task, tmp_path):
    with pytest.raises(ConfigError, match="cannot be reached from the start") as err:
        run_task(
            [
                *COARSE,
                "task.start=lat+30_lon+000",
                "task.goal=south_pole",
                "graph.min_shared=100000",
            ]
        )
    # which views are on either side of the break, and how many features the best pair shares
    assert "no chain of views sharing >= 100000 features" in str(err.value)
    assert "the best pair across the break" in str(err.value)
    # the diagnostics are written before the check: they show why
    assert (tmp_path / "run" / "views.png").stat().st_size > 10_000


def test_scene_job_writes_the_diagnostics_without_servoing(run_task):
    result, out = run_task([*COARSE, "job=scene"])
    assert result["status"] == "completed"
    data = json.loads((out / "views.json").read_text())
    assert data["min_shared"] == 5 and len(data["views"]) == 62
    edges = data["edges"]
    # every edge has its shared count (>= the floor) and an estimated success in [0, 1]
    assert edges and all(e["shared"] >= 5 and 0.0 <= e["success"] <= 1.0 for e in edges)
    # neighbours over land share more than views over the South Pacific
    by_pair = {(e["from"], e["to"]): e["shared"] for e in edges}
    assert by_pair[("lat+00_lon+000", "lat+00_lon+030")] > by_pair.get(
        ("lat-30_lon-150", "lat-30_lon-120"), 0
    )
    # the taught depths and the views' poses put a true overlap's matches within pixels
    px = [e["reprojection_px"] for e in edges]
    assert all(p is None or p >= 0 for p in px) and np.median([p for p in px if p]) < 3.0
    # repeated texture (graph.alias_px, 50 px) is no edge; true overlaps are not taken for it
    alias = [e for e in edges if e["alias"]]
    assert all(e["reprojection_px"] > 50 for e in alias) and len(alias) < 0.02 * len(edges)
    assert (out / "views.png").stat().st_size > 10_000
    assert not (out / "trace.json").exists()

"""The Rerun recorder: a fake run driven through every lifecycle hook into a valid ``run.rrd``.

No viewer, no network, no rendering simulator: the frames are random images. The file is
checked with ``rerun rrd verify`` and read back with :class:`rerun.chunk.RrdReader`.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pluggy
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from framework import hookspecs
from framework.moments import NAMES
from framework.recording import RerunRecorder
from framework.runner import STAGES, RunInfo, StepRecord
from framework.schema import RecordingConfig
from framework.simulator import Simulator
from framework.types import Features, Frame, GridView, Intrinsics, MatchedSet, ReferenceView

RERUN_CLI = Path(sys.executable).parent / "rerun"
W, H = 64, 48
GOAL = "lat+30_lon+015"  # a grid id: "+" must be escaped in entity paths


class FakeSimulator(Simulator):
    """Constant intrinsics, a pose that can be set, random frames."""

    def __init__(self) -> None:
        self._K = Intrinsics.from_fov(W, H, 60.0)
        self._pose = np.eye(4)

    @property
    def intrinsics(self) -> Intrinsics:
        return self._K

    @property
    def working_distance(self) -> float:
        return 1.75

    def render(self) -> Frame:
        rng = np.random.default_rng(0)
        return Frame(rng.integers(0, 256, (H, W, 3), dtype=np.uint8))

    def get_pose(self) -> np.ndarray:
        return self._pose.copy()

    def set_pose(self, pose: np.ndarray) -> None:
        self._pose = np.asarray(pose, dtype=float).copy()

    def reference_grid(self) -> list[GridView]:
        return []

    def scene_description(self) -> dict:
        return {"sphere_radius": 1.0}


def _pose(z: float) -> np.ndarray:
    """Looking down the world -z axis from height z (camera z forward = world -z)."""
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[2, 3] = z
    return T


def _features(rng: np.random.Generator, n: int) -> Features:
    return Features(
        rng.uniform((0, 0), (W, H), (n, 2)),
        rng.uniform(-np.pi, np.pi, n),
        rng.uniform(2, 6, n),
        rng.random((n, 128), dtype=np.float32),
    )


def _matched(rng: np.random.Generator, n: int) -> MatchedSet:
    xy = rng.uniform(-0.4, 0.4, (n, 2))
    return MatchedSet(
        xy,
        np.zeros(n),
        np.full(n, 0.01),
        xy + 0.01,
        np.zeros(n),
        np.full(n, 0.01),
        np.arange(n),
    )


def _run(tmp_path: Path, sim: Simulator) -> RunInfo:
    rng = np.random.default_rng(1)
    views = {
        vid: ReferenceView(vid, _pose(z), sim.render().image, _features(rng, 20))
        for vid, z in (("a", 2.75), (GOAL, 2.6))
    }
    return RunInfo(
        output_dir=tmp_path,
        config={"task": {"goal": GOAL}, "seed": 0},
        simulator=sim,
        views=views,
        start_pose=_pose(3.0),
        goal=GOAL,
    )


def _step(i: int, view_id: str, sim: Simulator) -> StepRecord:
    rng = np.random.default_rng(10 + i)
    return StepRecord(
        iteration=i,
        view_id=view_id,
        pose=_pose(3.0 - 0.1 * i),
        frame=sim.render(),
        features=_features(rng, 30),
        matched=_matched(rng, 12),
        error=rng.normal(0, 0.01, 6),
        offset=np.zeros(6),
        twist=np.zeros(6),
        task_error=(0.1 / i, 5.0 / i),
        timings_ms={stage: 1.0 for stage in STAGES},
    )


def _drive(recorder: RerunRecorder, run: RunInfo, sim: Simulator) -> None:
    """The hook sequence of Servo.run, through a pluggy manager as in a real run."""
    pm = pluggy.PluginManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    pm.register(recorder)
    pm.hook.on_run_start(run=run)
    steps = [_step(i, "a" if i < 3 else GOAL, sim) for i in (1, 2, 3)]
    for step in steps:
        pm.hook.on_step(run=run, step=step)
        if step.iteration == 2:
            pm.hook.on_switch(run=run, step=step, previous="a", chosen=GOAL)
    pm.hook.on_run_end(run=run, result={"status": "converged", "reason": f"settled at view {GOAL}"})


@pytest.fixture
def recorded(tmp_path: Path) -> Iterator[Path]:
    sim = FakeSimulator()
    path = tmp_path / "run" / "run.rrd"
    recorder = RerunRecorder(
        path, RecordingConfig(jpeg_quality=70, image_every=3), properties={"seed": "0"}
    )
    _drive(recorder, _run(tmp_path, sim), sim)
    assert not recorder.is_open
    yield path  # the recorder is still alive: the file must be complete without its teardown


def test_file_verifies(recorded: Path) -> None:
    assert recorded.is_file() and recorded.stat().st_size > 0
    proc = subprocess.run(
        [str(RERUN_CLI), "rrd", "verify", str(recorded)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr


def test_entity_paths(recorded: Path) -> None:
    paths = set(RrdReader(recorded).store().schema().entity_paths())
    goal = rr.escape_entity_path_part(GOAL)
    expected = {
        "/world",
        "/world/scene",
        "/world/views/a",
        f"/world/views/{goal}",
        f"/world/views/{goal}/image",
        "/world/goal",
        "/world/camera",
        "/world/camera/image",
        "/world/camera/image/keypoints",
        "/world/camera/image/matches",
        "/world/camera/image/flow",
        "/world/trajectory",
        "/matches/count",
        "/task_error/translation_m",
        "/task_error/rotation_deg",
        "/view/current",
        "/view/id",
        "/events",
        "/config",
        "/result",
    }
    expected |= {f"/errors/{name}" for name in NAMES}
    expected |= {f"/timing_ms/{stage}" for stage in STAGES}
    assert expected <= paths, sorted(expected - paths)
    assert "/world/views/a/image" not in paths  # only the goal view's image
    properties = RrdReader(recorded).store().schema().entity_paths(include_properties=True)
    assert {"/__properties/run", "/__properties/task"} <= set(properties)


def _rows(path: Path, entity: str) -> int:
    chunks = RrdReader(path).store().stream().to_chunks()
    return sum(c.num_rows for c in chunks if c.entity_path == entity and not c.is_static)


def test_rows_per_entity(recorded: Path) -> None:
    assert _rows(recorded, "/errors/x") == 3
    assert _rows(recorded, "/matches/count") == 3
    # image_every=3: step 1, and step 3 because the last step is always logged
    assert _rows(recorded, "/world/camera/image") == 2
    # start, one switch, end
    assert _rows(recorded, "/events") == 3


def test_disabled_writes_nothing(tmp_path: Path) -> None:
    sim = FakeSimulator()
    path = tmp_path / "run.rrd"
    recorder = RerunRecorder(path, RecordingConfig(enabled=False))
    _drive(recorder, _run(tmp_path, sim), sim)
    assert not path.exists()

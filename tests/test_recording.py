"""The Rerun recorder: a fake run driven through every lifecycle hook into a valid ``run.rrd``,
and short real runs whose recordings are read back.

No viewer, no network; the fake run has no rendering simulator (the frames are random images).
Files are checked with ``rerun rrd verify`` and read back with :class:`rerun.chunk.RrdReader`
(rerun-sdk 0.41): ``recordings()`` / ``blueprints()`` give the stores with their application
and recording ids, ``store().schema().entity_paths()`` the entity paths, and the chunks of
``/__properties/<name>`` the recording properties.
"""

from __future__ import annotations

import json
import os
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
from framework.recording import (
    APPLICATION_ID,
    TWIST_NAMES,
    RerunRecorder,
    override_properties,
    recording_id_for,
)
from framework.registry import load_registry
from framework.runner import STAGES, RunInfo, StepRecord
from framework.schema import RecordingConfig
from framework.simulator import Simulator
from framework.types import Features, Frame, GridView, Intrinsics, MatchedSet, ReferenceView

RERUN_CLI = Path(sys.executable).parent / "rerun"
#: The Rerun CLI sends no analytics when ``CI`` is set (re_analytics' pipeline checks it), on
#: top of ``rerun analytics disable`` done by the set-up.
RERUN_ENV = {**os.environ, "CI": "1"}
RECORDING_ID = "test-recording-0"
OVERRIDES = ["+experiment=sphere_local", "strategy=static", "seed=0"]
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
        twist=np.array([0.01 * i, 0.0, 0.0, 0.0, 0.0, -0.002 * i]),
        task_error=(0.1 / i, 5.0 / i),
        timings_ms={stage: 1.0 for stage in STAGES},
        diagnostics={"estimated_cost": 10.0 - i},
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
        step.diagnostics["estimated_cost"] = -1.0  # the strategy refills its dict next cycle
        if step.iteration == 2:
            pm.hook.on_switch(run=run, step=step, previous="a", chosen=GOAL)
    recovery = {"iteration": 3, "failed": GOAL, "origin": "a", "cause": "losing", "matches": 4,
                "to": "a", "to_matches": 30}  # fmt: skip
    pm.hook.on_recovery(run=run, iteration=3, event=recovery)
    pm.hook.on_run_end(run=run, result={"status": "converged", "reason": f"settled at view {GOAL}"})


@pytest.fixture(params=[True, False], ids=["background", "in-loop"])
def recorded(tmp_path: Path, request) -> Iterator[Path]:
    sim = FakeSimulator()
    path = tmp_path / "run" / "run.rrd"
    recorder = RerunRecorder(
        path,
        RecordingConfig(jpeg_quality=70, image_every=3, background=request.param),
        recording_id=RECORDING_ID,
        properties={"seed": "0"},
        overrides=OVERRIDES,
        name="job 0",
    )
    _drive(recorder, _run(tmp_path, sim), sim)
    assert not recorder.is_open
    yield path  # the recorder is still alive: the file must be complete without its teardown


def _verify(path: Path) -> None:
    """``rerun rrd verify``: the file loads and every chunk is interpreted correctly."""
    assert path.is_file() and path.stat().st_size > 0
    proc = subprocess.run(
        [str(RERUN_CLI), "rrd", "verify", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
        env=RERUN_ENV,
    )
    assert proc.returncode == 0, proc.stderr


def test_file_verifies(recorded: Path) -> None:
    _verify(recorded)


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
        "/world/reference",
        "/reference/image",
        "/strategy/estimated_cost",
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
    expected |= {f"/twist/{name}" for name in TWIST_NAMES}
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
    # start, one switch, one recovery, end
    assert _rows(recorded, "/events") == 4


def test_each_image_carries_its_own_steps_overlays(recorded: Path) -> None:
    """Images and overlays go column-wise in batches: each row is still one step's, on that
    step's iteration, with that step's 12 matches (and the JPEG of its frame)."""
    chunks = RrdReader(recorded).store().stream().to_chunks()

    def rows(entity: str, column: str) -> tuple[list, list]:
        (chunk,) = [c for c in chunks if c.entity_path == entity and not c.is_static]
        batch = chunk.to_record_batch()
        return batch.column("iteration").to_pylist(), batch.column(column).to_pylist()

    its, matches = rows("/world/camera/image/matches", "Points2D:positions")
    assert its == [1, 3] and [len(m) for m in matches] == [12, 12]
    its, flows = rows("/world/camera/image/flow", "Arrows2D:vectors")
    assert its == [1, 3] and [len(f) for f in flows] == [12, 12]
    its, blobs = rows("/world/camera/image", "EncodedImage:blob")
    assert its == [1, 3] and all(bytes(b[0][:2]) == b"\xff\xd8" for b in blobs)  # JPEG


def test_values_are_those_of_the_step_they_were_logged_at(recorded: Path) -> None:
    """Logged from the recorder's thread or not, each step's values are as the loop handed
    them over, not as the loop changed them later."""
    chunks = RrdReader(recorded).store().stream().to_chunks()
    (chunk,) = [
        c for c in chunks if c.entity_path == "/strategy/estimated_cost" and not c.is_static
    ]
    batch = chunk.to_record_batch()
    assert batch.column("iteration").to_pylist() == [1, 2, 3]
    assert [v[0] for v in batch.column("Scalars:scalars").to_pylist()] == [9.0, 8.0, 7.0]
    (chunk,) = [c for c in chunks if c.entity_path == "/twist/wz" and not c.is_static]
    values = [v[0] for v in chunk.to_record_batch().column("Scalars:scalars").to_pylist()]
    assert values == pytest.approx([-0.002, -0.004, -0.006])  # the commanded twist


def test_disabled_writes_nothing(tmp_path: Path) -> None:
    sim = FakeSimulator()
    path = tmp_path / "run.rrd"
    recorder = RerunRecorder(path, RecordingConfig(enabled=False))
    _drive(recorder, _run(tmp_path, sim), sim)
    assert not path.exists()


def _property(path: Path, name: str) -> dict[str, list]:
    """The values of the recording property ``name`` (entity ``/__properties/<name>``)."""
    values: dict[str, list] = {}
    for chunk in RrdReader(path).store().stream().to_chunks():
        if chunk.entity_path == f"/__properties/{name}":
            for row in chunk.to_record_batch().to_pylist():
                values.update({k: v for k, v in row.items() if not k.startswith("rerun.")})
    return values


def test_recording_id_application_and_properties(recorded: Path) -> None:
    (store,) = RrdReader(recorded).recordings()
    assert (store.application_id, store.recording_id) == (APPLICATION_ID, RECORDING_ID)
    overrides = _property(recorded, "overrides")
    assert overrides == {"experiment": ["sphere_local"], "strategy": ["static"], "seed": ["0"]}
    assert _property(recorded, "run") == {"seed": ["0"]}
    assert _property(recorded, "task")["goal"] == [GOAL]


def _blueprint_views(path: Path) -> list[tuple[str, str, str]]:
    """(view class, name, origin) of every view of the blueprint stored in ``path``."""
    reader = RrdReader(path)
    (blueprint,) = reader.blueprints()
    assert blueprint.application_id == APPLICATION_ID
    views = []
    for chunk in reader.stream(store=blueprint).to_chunks():
        batch = chunk.to_record_batch()
        if "ViewBlueprint:space_origin" in batch.schema.names:
            columns = ("class_identifier", "display_name", "space_origin")
            lists = [batch.column(f"ViewBlueprint:{c}").to_pylist() for c in columns]
            views += [tuple(v[0] for v in row) for row in zip(*lists, strict=True)]
    return views


def test_default_blueprint_is_sent_and_shows_logged_entities(recorded: Path) -> None:
    views = _blueprint_views(recorded)
    origins = {origin for _, _, origin in views}
    assert {"/world", "/world/camera", "/reference", "/errors", "/strategy", "/matches"} <= origins
    assert {"3D", "2D", "TimeSeries", "TextLog", "TextDocument"} <= {cls for cls, _, _ in views}
    logged = set(RrdReader(recorded).store().schema().entity_paths())
    for cls, name, origin in views:
        if cls == "TextLog":
            continue  # origin "/", its contents are /events and /view/id (checked above)
        shown = {p for p in logged if p == origin or p.startswith(origin + "/")}
        assert shown, f"view {name!r} shows nothing: no entity under {origin}"


def test_override_properties_one_value_per_key() -> None:
    assert override_properties(["+experiment=sphere", "strategy=static", "~task.start"]) == {
        "experiment": "sphere",
        "strategy": "static",
        "task.start": "(deleted)",
    }
    # a later override wins; a value may hold "="; a nameless one is dropped
    assert override_properties(["seed=1", "seed=2", "simulator.texture=/a=b", "=x"]) == {
        "seed": "2",
        "simulator.texture": "/a=b",
    }


def test_recording_ids_are_deterministic_and_distinct_per_job(tmp_path: Path) -> None:
    config = {"seed": 0, "strategy": {"name": "static"}}
    first = recording_id_for(tmp_path / "0", config)
    assert first == recording_id_for(tmp_path / "0", dict(config))
    assert first != recording_id_for(tmp_path / "1", config)  # another job of the sweep
    assert first != recording_id_for(tmp_path / "0", {**config, "seed": 1})


# -- real runs ----------------------------------------------------------------------------------

#: A short run on the rendered globe: one taught view, a few servo steps (a timeout is fine).
SHORT = ["+experiment=sphere_local", "stop.max_iterations=4", "recording.image_every=2"]


def test_recordings_of_real_jobs_verify_and_read_back(run_task) -> None:
    """Two jobs as in a sweep: each recording verifies, has its own recording id (the one in
    result.json), the job's overrides as properties, the default blueprint and the entities."""
    ids = []
    for job in (0, 1):
        result, out = run_task([*SHORT, f"seed={job}"], name=str(job))
        rrd = out / "run.rrd"
        _verify(rrd)
        (store,) = RrdReader(rrd).recordings()
        assert store.application_id == APPLICATION_ID
        assert store.recording_id == result["recording_id"]
        assert json.loads((out / "result.json").read_text())["recording_id"] == store.recording_id
        props = _property(rrd, "overrides")
        assert props["experiment"] == ["sphere_local"] and props["seed"] == [str(job)]
        assert props["stop.max_iterations"] == ["4"]
        assert _property(rrd, "run")["strategy"] == ["fixed"]
        paths = set(RrdReader(rrd).store().schema().entity_paths())
        assert {
            "/world/camera",
            "/world/camera/image",
            "/world/camera/image/matches",
            "/world/trajectory",
            "/reference/image",
            "/errors/x",
            "/matches/count",
            "/events",
        } <= paths
        assert len(RrdReader(rrd).blueprints()) == 1
        ids.append(store.recording_id)
    assert len(set(ids)) == 2


class _FailingPlugin:
    """A lifecycle plugin with a bug: it raises at the second step."""

    @hookspecs.hookimpl
    def on_step(self, run: RunInfo, step: StepRecord) -> None:
        if step.iteration == 2:
            raise ValueError("plugin bug")


def test_recording_is_complete_when_the_loop_raises(run_task, tmp_path: Path) -> None:
    registry = load_registry()
    registry.pm.register(_FailingPlugin())
    with pytest.raises(ValueError, match="plugin bug"):
        run_task(SHORT, name="failed", registry=registry)
    out = tmp_path / "failed"  # run_task's run directory
    result = json.loads((out / "result.json").read_text())
    assert result["status"] == "error" and "plugin bug" in result["reason"]
    _verify(out / "run.rrd")
    (store,) = RrdReader(out / "run.rrd").recordings()
    assert store.recording_id == result["recording_id"]

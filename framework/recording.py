"""The Rerun recording ``run.rrd`` of one servo run, as a lifecycle-hook plugin.

:class:`RerunRecorder` implements the lifecycle hooks of :mod:`framework.hookspecs`; register an
instance with the plugin manager for one run and the loop never knows it is recorded. Each
recorder owns its own :class:`rerun.RecordingStream` that writes straight to a file: it never
touches the global recording, never spawns a viewer and opens no network connection. The file
is complete (footer written, stream closed) when :meth:`RerunRecorder.on_run_end` returns;
open it with ``rerun run.rrd``.

Entity layout (time-varying entities are on the sequence timeline ``iteration`` = the step's
iteration; ``static`` ones are logged once at run start):

======================================  ==============================  =======================
Entity path                             Archetype                       When
======================================  ==============================  =======================
``world``                               ViewCoordinates (RH, z up)      static
``world/scene``                         Ellipsoids3D (the sphere)       static, if the scene
                                                                        has ``sphere_radius``
``world/scene/<name>``                  Mesh3D (e.g. the cylinder)      static, the scene's
                                                                        ``meshes``
``world/robot``                         LineStrips3D (+ ``joints``      every step, if the
                                        Points3D): the arm's links      simulator has moving
                                                                        parts (``scene_state``)
``world/views/<id>``                    Transform3D (T_wc) + Pinhole    static, every view
``world/views/<goal>/image``            EncodedImage (JPEG)             static, goal view only
``world/goal``                          Transform3D + TransformAxes3D   static
``world/camera``                        Pinhole (static), Transform3D   every step (*)
``world/camera/image``                  EncodedImage (JPEG)             every ``image_every``
                                                                        steps (and the last)
``world/camera/image/keypoints``        Points2D, pixels                with the image
``world/camera/image/matches``          Points2D, pixels                with the image
``world/camera/image/flow``             Arrows2D, each match to its     with the image
                                        reference position, pixels
``world/trajectory``                    LineStrips3D, path so far       every step (*)
``errors/<name>``                       Scalars, ``moments.NAMES``      every step (*)
``matches/count``                       Scalars                         every step
``twist/<vx..wz>``                      Scalars, the commanded twist    every step
                                        (camera frame, per period)
``task_error/translation_m``            Scalars                         every step
``task_error/rotation_deg``             Scalars                         every step
``timing_ms/<stage>``                   Scalars, ``runner.STAGES``      every step
``view/current``                        Scalars, index in ``run.views`` every step
``view/id``                             TextLog, the current view's id  when it changes
``events``                              TextLog: start, switches,       on events
                                        recoveries, end
``world/graph``                         LineStrips3D, the view graph    static, with a graph
``world/plan``                          LineStrips3D, Dijkstra path     at start and switches
``world/reference``                     Points3D, current ref. view     when it changes
``reference/image``                     EncodedImage, its image         when it changes
``strategy/<name>``                     Scalars, e.g. estimated_cost    every step it is set
``config``                              TextDocument (JSON)             static
``result``                              TextDocument (JSON)             static, at run end
======================================  ==============================  =======================

(*) All ``Scalars`` entities, the camera's transform and the trajectory, and the camera
images (JPEG-encoded as they come) with their keypoints, matches and flow are buffered and sent
column-wise every :data:`SCALAR_BATCH` steps and at the end: one call per entity, which keeps
the recorder's cost in the loop to about 0.5 ms a step; the Pinhole of ``world/camera`` and
the colours and radii of the 2D overlays and the trajectory are static, only positions go per
step.

View ids are escaped with :func:`rerun.escape_entity_path_part` (``lat+30_lon+015`` becomes
``world/views/lat\\+30_lon\\+015``).

Recording: application id :data:`APPLICATION_ID` for every run, so a sweep's recordings opened
together share one blueprint and can be compared; the recording id is
:func:`recording_id_for` the run directory and config (deterministic, distinct per job; the run
writes it to ``result.json`` as ``recording_id``). The default blueprint of
:mod:`framework.blueprint` goes with every file. Recording properties: ``overrides`` holds the
job's command-line overrides, one value per key (``strategy=static`` -> ``strategy: static``;
see :func:`override_properties`), ``run`` the ``properties`` given to the recorder (the
overrides as one string, plugin names and the like), ``task`` the goal, the number of views,
the simulator and its working distance. The recording name is the ``name`` given to the
recorder, or else the name of the run's output directory.

Camera frames follow :mod:`framework.types`: ``T_wc`` maps camera to world coordinates and the
camera is OpenCV's RDF frame, which is also the Pinhole's default ``camera_xyz``. Matched
positions are normalised coordinates in :class:`framework.types.MatchedSet`; they are drawn in
pixels (``u = x fx + cx``).
"""

from __future__ import annotations

import hashlib
import json
import logging
import uuid
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import rerun as rr

from framework.blueprint import TIMELINE, default_blueprint
from framework.hookspecs import hookimpl
from framework.moments import NAMES
from framework.runner import RunInfo, StepRecord
from framework.schema import RecordingConfig
from framework.types import Intrinsics

log = logging.getLogger(__name__)
APPLICATION_ID = "large_view_servoing"
#: Namespace of the recording ids (:func:`recording_id_for`).
_RECORDING_NAMESPACE = uuid.uuid5(uuid.NAMESPACE_URL, "urn:large_view_servoing:recording")
#: the twist's components, as its entities are named (``twist/vx``)
TWIST_NAMES = ("vx", "vy", "vz", "wx", "wy", "wz")
#: Scalars are buffered and sent column-wise every this many steps (and at run end): one
#: ``rr.log`` per scalar would cost ~60 us each, a third of the per-step budget.
SCALAR_BATCH = 50

_KEYPOINT_COLOR = (255, 200, 0)
_MATCH_COLOR = (0, 255, 80)
_FLOW_COLOR = (0, 200, 255)
_VIEW_COLOR = (150, 150, 150)
_GOAL_COLOR = (255, 60, 60)
_CAMERA_COLOR = (0, 160, 255)
_TRAJECTORY_COLOR = (255, 140, 0)
_SCENE_COLOR = (80, 120, 200)
_GRAPH_COLOR = (120, 120, 120)
_PLAN_COLOR = (60, 220, 120)
_ROBOT_COLOR = (230, 230, 230)
_ROBOT_JOINT_COLOR = (255, 120, 40)


def jpeg_bytes(image: np.ndarray, quality: int) -> bytes:
    """An RGB uint8 image as JPEG bytes (OpenCV's encoder is the fastest here: about 0.5 ms
    at 320x240, half of ``rr.Image(...).compress``)."""
    bgr = cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2BGR)
    ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise RuntimeError("JPEG encoding failed")
    return buf.tobytes()


def encode_jpeg(image: np.ndarray, quality: int) -> rr.EncodedImage:
    """An RGB uint8 image as a JPEG :class:`rerun.EncodedImage`."""
    return rr.EncodedImage(contents=jpeg_bytes(image, quality), media_type="image/jpeg")


def pinhole(K: Intrinsics, image_plane_distance: float, color: tuple[int, int, int]) -> rr.Pinhole:
    """A Pinhole for the intrinsics (camera_xyz defaults to RDF, OpenCV's frame)."""
    return rr.Pinhole(
        image_from_camera=K.matrix,
        resolution=[K.width, K.height],
        image_plane_distance=image_plane_distance,
        color=color,
    )


def transform(pose: np.ndarray) -> rr.Transform3D:
    """A Transform3D (parent from child) for a pose T_wc."""
    T = np.asarray(pose, dtype=float)
    return rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3])


def to_pixels(K: Intrinsics, xy: np.ndarray) -> np.ndarray:
    """Normalised image coordinates (n, 2) -> pixels (n, 2)."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    return np.column_stack((xy[:, 0] * K.fx + K.cx, xy[:, 1] * K.fy + K.cy))


def log_scene(rec: rr.RecordingStream, scene: dict[str, Any], moving_parts: bool) -> None:
    """The static scene of :meth:`Simulator.scene_description`: a sphere as a wireframe
    ellipsoid, meshes as :class:`rerun.Mesh3D` under ``world/scene/<name>``, and, if the
    simulator has ``moving_parts``, their style (``world/robot``)."""
    if "sphere_radius" in scene:
        r = float(scene["sphere_radius"])
        center = np.asarray(scene.get("sphere_center", (0.0, 0.0, 0.0)), dtype=float)
        rec.log(
            "world/scene",
            rr.Ellipsoids3D(
                centers=[center],
                half_sizes=[[r, r, r]],
                colors=[_SCENE_COLOR],
                fill_mode=rr.components.FillMode.MajorWireframe,
                line_radii=[-0.75],
            ),
            static=True,
        )
    for mesh in scene.get("meshes", ()):
        colors = mesh.get("vertex_colors")
        rec.log(
            f"world/scene/{rr.escape_entity_path_part(str(mesh['name']))}",
            rr.Mesh3D(
                vertex_positions=np.asarray(mesh["vertices"], dtype=np.float32),
                triangle_indices=np.asarray(mesh["triangles"], dtype=np.uint32),
                vertex_colors=None if colors is None else np.asarray(colors, dtype=np.uint8),
                albedo_factor=None if colors is not None else _SCENE_COLOR,
            ),
            static=True,
        )
    if not moving_parts:
        return
    rec.log(
        "world/robot",
        rr.LineStrips3D.from_fields(colors=[_ROBOT_COLOR], radii=[0.012]),
        static=True,
    )
    rec.log(
        "world/robot/joints",
        rr.Points3D.from_fields(colors=[_ROBOT_JOINT_COLOR], radii=[0.016]),
        static=True,
    )


def log_moving_parts(rec: rr.RecordingStream, state: dict[str, np.ndarray]) -> None:
    """The moving parts of :meth:`Simulator.scene_state` at the current time: the link frames'
    origins as one line strip (the arm) and points (its joints)."""
    if not state:
        return
    origins = np.array([np.asarray(T, dtype=float)[:3, 3] for T in state.values()], np.float32)
    rec.log("world/robot", rr.LineStrips3D([origins]))
    rec.log("world/robot/joints", rr.Points3D(origins))


def _log_plan(rec: rr.RecordingStream, points: np.ndarray | None) -> None:
    """The planned path (the views' positions), if there is one."""
    if points is not None:
        rec.log("world/plan", rr.LineStrips3D([points], colors=[_PLAN_COLOR], radii=[-2.5]))


def _text(value: Any) -> str:
    return json.dumps(value, indent=2, sort_keys=True, default=str)


def recording_id_for(output_dir: Path | str, config: Any) -> str:
    """The recording id of a run: a UUID (version 5) of the resolved run directory and a
    digest of the composed config.

    Deterministic, so it can be recomputed from a run directory and a test can predict it;
    distinct for the jobs of a sweep (each has its own directory) and for two sweeps (their
    directories differ), so their recordings never merge in the Viewer, which pools data by
    recording id. Writing a different config into the same directory gives a new id too.
    """
    digest = hashlib.sha256(
        json.dumps(config, sort_keys=True, default=str).encode("utf-8")
    ).hexdigest()
    return str(uuid.uuid5(_RECORDING_NAMESPACE, f"{Path(output_dir).resolve()}\n{digest}"))


def override_properties(overrides: Sequence[str]) -> dict[str, str]:
    """Command-line overrides as recording-property values, one per key: ``strategy=static``
    -> ``{"strategy": "static"}``, ``+experiment=sphere`` -> ``{"experiment": "sphere"}``
    (Hydra's ``+``/``++`` prefixes dropped), ``~key`` -> ``{"key": "(deleted)"}``. A later
    override of the same key wins, as on the command line."""
    values: dict[str, str] = {}
    for text in overrides:
        key, sep, value = str(text).strip().partition("=")
        if key.startswith("~"):
            key, value = key.lstrip("~"), "(deleted)" if not sep else f"(deleted: {value})"
        else:
            key = key.lstrip("+")
        if key:  # a property needs a name
            values[key] = value
    return values


class RerunRecorder:
    """Writes one ``.rrd`` per run from the lifecycle hooks.

    ``path`` is the file to write (e.g. ``run_dir / "run.rrd"``), created with its parent
    directory at construction; ``settings`` the run's :class:`RecordingConfig` (with
    ``enabled=False`` the recorder writes nothing); ``recording_id`` the recording's id (a
    fresh UUID when ``None``; runs pass :func:`recording_id_for`); ``properties`` values of the
    ``run`` property (plugin names and the like); ``overrides`` the job's command-line
    overrides, sent as the ``overrides`` property (:func:`override_properties`); ``name`` the
    recording name shown in the Viewer (default: the run directory's name). The default
    blueprint (:func:`framework.blueprint.default_blueprint`) is written at the start of the
    file. One recorder serves one run: after :meth:`on_run_end` (or :meth:`close`) the stream
    is closed and further hook calls are ignored.
    """

    def __init__(
        self,
        path: Path,
        settings: RecordingConfig,
        recording_id: str | None = None,
        properties: dict[str, str] | None = None,
        overrides: Sequence[str] = (),
        name: str | None = None,
    ):
        self.path = Path(path)
        self.settings = settings
        self.properties = dict(properties or {})
        self.overrides = override_properties(overrides)
        self.name = name
        self.recording_id = recording_id or str(uuid.uuid4())
        self._every = max(1, int(settings.image_every))
        self._quality = int(np.clip(settings.jpeg_quality, 1, 100))
        self._intrinsics: Intrinsics | None = None
        self._view_index: dict[str, int] = {}
        self._trajectory: list[np.ndarray] = []
        self._poses: list[tuple[int, np.ndarray]] = []  # not yet sent (:meth:`_send_path`)
        self._steps = 0
        self._last_view: str | None = None
        self._last_phase = ""
        self._pending: StepRecord | None = None  # last step whose image was not logged
        self._scalars: dict[str, tuple[list[int], list[float]]] = {}
        #: camera images not yet sent: (iteration, JPEG, keypoints, matches, flow), pixels
        self._images: list[tuple[int, bytes, np.ndarray, np.ndarray, np.ndarray]] = []
        self._stream: rr.RecordingStream | None = None
        self._worker: ThreadPoolExecutor | None = None
        self._failure: BaseException | None = None
        if settings.enabled:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            stream = rr.RecordingStream(APPLICATION_ID, recording_id=self.recording_id)
            stream.save(self.path, default_blueprint=default_blueprint(TIMELINE))
            self._stream = stream
            if settings.background:
                self._worker = ThreadPoolExecutor(1, thread_name_prefix="recording")

    @property
    def is_open(self) -> bool:
        """Whether the stream still accepts data."""
        return self._stream is not None

    # -- lifecycle hooks ---------------------------------------------------------------------

    @hookimpl
    def on_run_start(self, run: RunInfo) -> None:
        rec = self._stream
        if rec is None:
            return
        sim = run.simulator
        K = sim.intrinsics
        wd = float(sim.working_distance)
        self._intrinsics = K
        self._view_index = {view_id: i for i, view_id in enumerate(run.views)}

        rec.send_recording_name(self.name or Path(run.output_dir).name or str(run.output_dir))
        if self.overrides:
            rec.send_property("overrides", rr.AnyValues(**self.overrides))
        if self.properties:
            values = {k: str(v) for k, v in self.properties.items()}
            rec.send_property("run", rr.AnyValues(**values))
        rec.send_property(
            "task",
            rr.AnyValues(
                goal=str(run.goal),
                views=len(run.views),
                simulator=type(sim).__name__,
                working_distance=wd,
            ),
        )
        rec.log("config", rr.TextDocument(_text(run.config)), static=True)

        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        log_scene(rec, sim.scene_description(), bool(sim.scene_state()))

        for view_id, view in run.views.items():
            is_goal = view_id == run.goal
            entity = f"world/views/{rr.escape_entity_path_part(str(view_id))}"
            color = _GOAL_COLOR if is_goal else _VIEW_COLOR
            rec.log(entity, transform(view.pose), pinhole(K, 0.15 * wd, color), static=True)
            if is_goal and view.image is not None:
                rec.log(f"{entity}/image", encode_jpeg(view.image, self._quality), static=True)
        rec.log(
            "world/goal",
            transform(run.goal_pose),
            rr.TransformAxes3D(0.2 * wd),
            static=True,
        )
        rec.log("world/camera", pinhole(K, 0.3 * wd, _CAMERA_COLOR), static=True)
        rec.log(
            "world/trajectory",
            rr.LineStrips3D.from_fields(colors=[_TRAJECTORY_COLOR], radii=[-1.5]),
            static=True,
        )
        image = "world/camera/image"
        style = rr.Points2D.from_fields(colors=[_KEYPOINT_COLOR], radii=[1.5])
        rec.log(f"{image}/keypoints", style, static=True)
        style = rr.Points2D.from_fields(colors=[_MATCH_COLOR], radii=[2.5])
        rec.log(f"{image}/matches", style, static=True)
        rec.log(f"{image}/flow", rr.Arrows2D.from_fields(colors=[_FLOW_COLOR]), static=True)

        graph = run.graph
        if graph is not None:
            pos = {vid: np.asarray(v.pose[:3, 3], dtype=np.float32) for vid, v in run.views.items()}
            edges = {tuple(sorted(e)) for e in graph.g.edges()}
            segments = [np.stack((pos[a], pos[b])) for a, b in sorted(edges)]
            if segments:
                rec.log(
                    "world/graph",
                    rr.LineStrips3D(segments, colors=[_GRAPH_COLOR], radii=[-0.5]),
                    static=True,
                )
        rec.set_time(TIMELINE, sequence=0)
        _log_plan(rec, self._plan(run, run.initial_view or run.goal))
        text = f"start: goal {run.goal}, {len(run.views)} views"
        rec.log("events", rr.TextLog(text, level=rr.TextLogLevel.INFO))

    @hookimpl
    def on_step(self, run: RunInfo, step: StepRecord) -> None:
        if self._stream is None:
            return
        if self._worker is not None:  # logged later: take now what the loop changes after
            # this call (the strategy's diagnostics are one dict it refills; the timings)
            step = replace(
                step, timings_ms=dict(step.timings_ms), diagnostics=dict(step.diagnostics)
            )
        self._submit(self._log_step, run, step, run.simulator.scene_state())

    def _log_step(self, run: RunInfo, step: StepRecord, scene_state: dict) -> None:
        rec = self._stream
        if rec is None:
            return
        K = self._intrinsics or run.simulator.intrinsics
        rec.set_time(TIMELINE, sequence=int(step.iteration))

        pose = np.asarray(step.pose, dtype=float)
        self._poses.append((int(step.iteration), pose))  # sent column-wise, with the scalars
        log_moving_parts(rec, scene_state)

        if self._steps % self._every == 0:
            self._log_image(rec, K, step)
            self._pending = None
        else:
            self._pending = step
        self._steps += 1

        it = int(step.iteration)
        error = np.asarray(step.error, dtype=float).ravel()
        for name, value in zip(NAMES, error, strict=False):
            self._scalar(f"errors/{name}", it, value)
        self._scalar("matches/count", it, len(step.matched))
        for name, value in zip(
            TWIST_NAMES, np.asarray(step.twist, dtype=float).ravel(), strict=False
        ):
            self._scalar(f"twist/{name}", it, value)
        translation, rotation = step.task_error
        self._scalar("task_error/translation_m", it, translation)
        self._scalar("task_error/rotation_deg", it, rotation)
        for stage, ms in step.timings_ms.items():
            self._scalar(f"timing_ms/{stage}", it, ms)
        self._scalar("view/current", it, self._view_index.get(step.view_id, -1))
        for key, value in step.diagnostics.items():
            if np.isfinite(value):
                self._scalar(f"strategy/{key}", it, value)
        if step.phase and step.phase != self._last_phase:  # the controller's law changed
            rec.log("controller/phase", rr.TextLog(step.phase))
            self._last_phase = step.phase
        if step.view_id != self._last_view:
            rec.log("view/id", rr.TextLog(str(step.view_id)))
            view = run.views[step.view_id]
            rec.log(
                "world/reference",
                rr.Points3D([view.pose[:3, 3]], colors=[_GOAL_COLOR], radii=[-8.0]),
            )
            rec.log("reference/image", encode_jpeg(view.image, self._quality))
            self._last_view = step.view_id
        if self._steps % SCALAR_BATCH == 0:
            self._send_scalars(rec)

    @hookimpl
    def on_switch(self, run: RunInfo, step: StepRecord, previous: str, chosen: str) -> None:
        if self._stream is None:
            return
        text = rr.TextLog(f"switch {previous} -> {chosen}", level=rr.TextLogLevel.INFO)
        self._submit(self._log_event, int(step.iteration), text, self._plan(run, chosen))

    @hookimpl
    def on_recovery(self, run: RunInfo, iteration: int, event: dict[str, Any]) -> None:
        if self._stream is None:
            return
        text = (
            f"recovery: {event['cause']} at {event['failed']} ({event['matches']} matches); "
            f"back to {event['to']} ({event['to_matches']} matches)"
            + (f" after retracing {event['retraced']} cycles" if event.get("retraced") else "")
        )
        entry = rr.TextLog(text, level=rr.TextLogLevel.WARN)
        self._submit(self._log_event, int(iteration), entry, self._plan(run, event["to"]))

    @hookimpl
    def on_run_end(self, run: RunInfo, result: dict[str, Any]) -> None:
        if self._stream is None:
            return
        try:
            self._submit(self._log_end, run, result)
            self._drain()
        finally:
            self.close()
        if self._failure is not None:
            raise self._failure

    def _log_event(self, iteration: int, text: rr.TextLog, plan: np.ndarray | None) -> None:
        rec = self._stream
        if rec is None:
            return
        rec.set_time(TIMELINE, sequence=iteration)
        rec.log("events", text)
        _log_plan(rec, plan)

    def _log_end(self, run: RunInfo, result: dict[str, Any]) -> None:
        rec = self._stream
        if rec is None:
            return
        if self._pending is not None:
            K = self._intrinsics or run.simulator.intrinsics
            rec.set_time(TIMELINE, sequence=int(self._pending.iteration))
            self._log_image(rec, K, self._pending)
            self._pending = None
        status = str(result.get("status", "?"))
        reason = str(result.get("reason", ""))
        iterations = int(result.get("iterations", self._steps))
        rec.set_time(TIMELINE, sequence=iterations)
        level = rr.TextLogLevel.INFO if status == "converged" else rr.TextLogLevel.WARN
        text = f"{status}: {reason}" if reason else status
        rec.log("events", rr.TextLog(text, level=level))
        rec.log("result", rr.TextDocument(_text(result)), static=True)

    # -- helpers -----------------------------------------------------------------------------

    def _submit(self, log: Callable[..., None], *args: Any) -> None:
        """Log now, or hand over to the recorder's thread (``background``): one thread, so
        the recording keeps the order of the hooks; the loop only waits at the run's end."""
        if self._worker is None:
            log(*args)
            return
        self._worker.submit(log, *args).add_done_callback(self._note_failure)

    def _note_failure(self, done: Future) -> None:
        if done.exception() is not None and self._failure is None:
            self._failure = done.exception()

    def _drain(self) -> None:
        """Wait until the recorder's thread has logged everything handed over."""
        worker, self._worker = self._worker, None
        if worker is not None:
            worker.shutdown(wait=True)

    def _plan(self, run: RunInfo, view: str) -> np.ndarray | None:
        """The planned path from ``view`` to the goal (Dijkstra on the view graph), as the
        graph is now (a recovery changes it)."""
        graph = run.graph
        if graph is None or not graph.reachable(view):
            return None
        return np.array([run.views[v].pose[:3, 3] for v in graph.path(view)], dtype=np.float32)

    def _log_image(self, rec: rr.RecordingStream, K: Intrinsics, step: StepRecord) -> None:
        """The camera image with its keypoints, matches and flow, encoded now and sent with
        the scalars (:meth:`_send_images`)."""
        keypoints = np.asarray(step.features.positions, dtype=np.float32).reshape(-1, 2)
        current = to_pixels(K, step.matched.positions).astype(np.float32).reshape(-1, 2)
        reference = to_pixels(K, step.matched.ref_positions).astype(np.float32).reshape(-1, 2)
        jpeg = jpeg_bytes(step.frame.image, self._quality)
        self._images.append((int(step.iteration), jpeg, keypoints, current, reference - current))

    def _send_images(self, rec: rr.RecordingStream) -> None:
        """Send the buffered camera images and overlays column-wise, one call per entity
        (colours and radii are static, logged at run start: only positions go per image)."""
        if not self._images:
            return
        its, jpegs, keypoints, matches, flows = zip(*self._images, strict=True)
        index = [rr.TimeColumn(TIMELINE, sequence=list(its))]
        rec.send_columns(
            "world/camera/image",
            indexes=index,
            columns=rr.EncodedImage.columns(blob=list(jpegs), media_type=["image/jpeg"] * len(its)),
        )
        lengths = [len(m) for m in matches]
        rec.send_columns(
            "world/camera/image/keypoints",
            indexes=index,
            columns=rr.Points2D.columns(positions=np.concatenate(keypoints)).partition(
                [len(k) for k in keypoints]
            ),
        )
        rec.send_columns(
            "world/camera/image/matches",
            indexes=index,
            columns=rr.Points2D.columns(positions=np.concatenate(matches)).partition(lengths),
        )
        rec.send_columns(
            "world/camera/image/flow",
            indexes=index,
            columns=rr.Arrows2D.columns(
                origins=np.concatenate(matches), vectors=np.concatenate(flows)
            ).partition(lengths),
        )
        self._images = []

    def _scalar(self, entity: str, iteration: int, value: float) -> None:
        its, values = self._scalars.setdefault(entity, ([], []))
        its.append(iteration)
        values.append(float(value))

    def _send_path(self, rec: rr.RecordingStream) -> None:
        """Send the buffered camera poses column-wise: the camera's transform and the
        trajectory so far, one row per step (two calls, not two per step)."""
        if not self._poses:
            return
        its = [it for it, _ in self._poses]
        poses = np.array([pose for _, pose in self._poses])
        index = [rr.TimeColumn(TIMELINE, sequence=its)]
        rec.send_columns(
            "world/camera",
            indexes=index,
            columns=rr.Transform3D.columns(translation=poses[:, :3, 3], mat3x3=poses[:, :3, :3]),
        )
        before = len(self._trajectory)
        self._trajectory.extend(poses[:, :3, 3].astype(np.float32))
        strips = [np.asarray(self._trajectory[: before + k + 1]) for k in range(len(its))]
        rec.send_columns(
            "world/trajectory", indexes=index, columns=rr.LineStrips3D.columns(strips=strips)
        )
        self._poses = []

    def _send_scalars(self, rec: rr.RecordingStream) -> None:
        """Send the buffered scalars column-wise (one call per entity, not one per value),
        with the camera's path and images."""
        self._send_path(rec)
        self._send_images(rec)
        for entity, (its, values) in self._scalars.items():
            if its:
                rec.send_columns(
                    entity,
                    indexes=[rr.TimeColumn(TIMELINE, sequence=its)],
                    columns=rr.Scalars.columns(scalars=values),
                )
        self._scalars = {}

    def close(self) -> None:
        """Flush and close the file (idempotent); the ``.rrd`` is complete afterwards."""
        self._drain()
        rec, self._stream = self._stream, None
        if rec is None:
            return
        try:
            self._send_scalars(rec)
            rec.flush()
            rec.disconnect()
        except RuntimeError as exc:  # the file could not be written (a full disk): the run's
            # result must not be lost with its recording
            log.warning("recording: %s is incomplete (%s)", self.path, exc)

    def __enter__(self) -> RerunRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

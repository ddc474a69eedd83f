"""The per-step trace of a run (``trace.json``) and its switches, for reports and plots.

:class:`Tracer` is a lifecycle plugin like the Rerun recorder: it listens to ``on_step`` and
``on_switch`` and keeps a few numbers per control cycle, so the servo loop knows nothing of
it. ``trace.json`` holds parallel lists, one entry per cycle::

    {"iteration": [...], "view": [...], "translation_m": [...], "rotation_deg": [...],
     "matches": [...], "position": [[x, y, z], ...], "orientation": [[x, y, z, w], ...],
     "twist": [[vx, vy, vz, wx, wy, wz], ...], "phase": [...]}

and ``recoveries``, one entry per recovery (:class:`framework.recovery.Event`: ``iteration``,
``failed``, ``origin``, ``cause``, ``matches``, ``to``, ``to_matches``).
``position`` and ``orientation`` (a unit quaternion, scalar last) are the camera's pose in world
coordinates; ``twist`` the controller's command for the cycle in the camera frame (metres and
radians per control period, saturated; what the velocity plots of a servoing paper show) and
``phase`` the law it came from (e.g. far, near); the task-space errors are those of
``result.json`` (to the goal pose), measured before the cycle's twist is applied. The switches
go into ``result.json`` (``switches``: ``iteration``, ``from``, ``to``) together with
``path_length_m``, the length of the camera's path.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from framework.hookspecs import hookimpl
from framework.runner import RunInfo, StepRecord

TRACE_KEYS = ("iteration", "view", "translation_m", "rotation_deg", "matches", "position")
#: also per cycle (traces written before them lack them)
MOTION_KEYS = ("orientation", "twist", "phase")


class Tracer:
    """Collects the trace of one run."""

    def __init__(self) -> None:
        self.trace: dict[str, list] = {k: [] for k in (*TRACE_KEYS, *MOTION_KEYS)}
        self.switches: list[dict[str, Any]] = []
        self.trace["recoveries"] = []

    @hookimpl
    def on_step(self, run: RunInfo, step: StepRecord) -> None:
        t = self.trace
        t["iteration"].append(int(step.iteration))
        t["view"].append(step.view_id)
        t["translation_m"].append(round(float(step.task_error[0]), 6))
        t["rotation_deg"].append(round(float(step.task_error[1]), 4))
        t["matches"].append(len(step.matched))
        pose = np.asarray(step.pose, dtype=float)
        t["position"].append(np.round(pose[:3, 3], 5).tolist())
        t["orientation"].append(np.round(Rotation.from_matrix(pose[:3, :3]).as_quat(), 6).tolist())
        t["twist"].append(np.round(np.asarray(step.twist, dtype=float).ravel(), 6).tolist())
        t["phase"].append(step.phase)

    @hookimpl
    def on_switch(self, run: RunInfo, step: StepRecord, previous: str, chosen: str) -> None:
        self.switches.append({"iteration": int(step.iteration), "from": previous, "to": chosen})

    @hookimpl
    def on_recovery(self, run: RunInfo, iteration: int, event: dict[str, Any]) -> None:
        self.trace["recoveries"].append(dict(event))

    def path_length(self) -> float:
        """Length of the camera path through the traced positions."""
        points = [np.asarray(p, float) for p in self.trace["position"]]
        if len(points) < 2:
            return 0.0
        return float(np.linalg.norm(np.diff(np.array(points), axis=0), axis=1).sum())

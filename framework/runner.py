"""The servo loop.

One control cycle: render -> extract -> match against the current reference view -> moments
and control (eq. 1-3) -> strategy (which view next) -> apply the twist. The loop emits the
lifecycle hooks of :mod:`framework.hookspecs`; recorders and metrics listen there, the loop
does not know them.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from framework.control import Controller
from framework.extractor import Extractor
from framework.geometry import pose_error
from framework.matching import Matcher
from framework.moments import feature_error
from framework.simulator import Simulator
from framework.strategy import Navigation, Observation, Strategy
from framework.types import Features, Frame, MatchedSet, ReferenceView

STATUSES = ("converged", "lost", "timeout", "diverged", "interrupted")
STAGES = ("render", "extract", "match", "control", "plan")


@dataclass(frozen=True)
class StopRule:
    """When a run ends.

    The arrival test is image-based: the camera offset the image error implies to first order,
    ``L^+ e`` (see :meth:`Controller.offset`), must stay within the tolerances for
    ``settle_steps`` consecutive cycles. Tolerances are fractions of the working distance and
    degrees; the task-space error reported in ``result.json`` is measured independently from
    the simulator's poses.
    """

    tolerance_translation: float = 0.006
    tolerance_rotation_deg: float = 0.3
    settle_steps: int = 3
    max_iterations: int = 300
    lost_below: int = 3
    #: diverged: the offset stays above ``diverge_ratio`` x its baseline at the current view
    #: for ``diverge_steps`` consecutive cycles; the baseline is the largest offset of the
    #: first ``diverge_steps`` cycles there (new features entering a dynamic set make the
    #: first estimates jump while the camera moves the right way)
    diverge_ratio: float = 4.0
    diverge_steps: int = 5


@dataclass
class RunInfo:
    """What the lifecycle hooks know of a run."""

    output_dir: Path
    config: dict[str, Any]
    simulator: Simulator
    views: Mapping[str, ReferenceView]
    start_pose: np.ndarray
    goal: str
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def goal_pose(self) -> np.ndarray:
        return self.views[self.goal].pose


@dataclass
class StepRecord:
    """One control cycle, as the hooks see it."""

    iteration: int
    view_id: str
    pose: np.ndarray
    frame: Frame
    features: Features
    matched: MatchedSet
    error: np.ndarray
    offset: np.ndarray
    twist: np.ndarray
    task_error: tuple[float, float]
    timings_ms: dict[str, float]
    #: the strategy's scalars about its last decision (e.g. estimated_cost)
    diagnostics: dict[str, float] = field(default_factory=dict)


def _normalised(offset: np.ndarray, wd: float) -> float:
    """Size of a camera offset: translation in working distances, rotation in radians."""
    return float(np.hypot(np.linalg.norm(offset[:3]) / wd, np.linalg.norm(offset[3:])))


class Servo:
    """Runs the loop for one task with the parts it is given."""

    def __init__(
        self,
        simulator: Simulator,
        extractor: Extractor,
        matcher: Matcher,
        controller: Controller,
        strategy: Strategy,
        stop: StopRule,
        max_points: int = 200,
        hook: Any = None,
    ):
        self.sim, self.extractor, self.matcher = simulator, extractor, matcher
        self.controller, self.strategy, self.stop = controller, strategy, stop
        self.max_points = max_points
        self.hook = hook

    def _emit(self, name: str, **kwargs: Any) -> None:
        if self.hook is not None:
            getattr(self.hook, name)(**kwargs)

    def run(self, info: RunInfo, nav: Navigation) -> dict[str, Any]:
        sim, stop, views = self.sim, self.stop, info.views
        wd = sim.working_distance
        sim.set_pose(info.start_pose)
        nav.start_features = self.extractor.detect(sim.render())
        timings: dict[str, list[float]] = {s: [] for s in STAGES}
        match_counts: list[int] = []
        status, reason, settled_for = "timeout", "", 0
        at_view: list[float] = []  # offsets since the last switch, for the divergence test
        iteration = 0
        try:
            current = self.strategy.start(nav)
        except RuntimeError as exc:
            current, status, reason = info.goal, "lost", f"at the start: {exc}"
        sequence = [current]
        info.extras["initial_view"] = current
        self._emit("on_run_start", run=info)
        cycles = range(1, stop.max_iterations + 1) if status != "lost" else range(0)
        try:
            for iteration in cycles:
                t0 = time.perf_counter()
                frame = sim.render()
                t1 = time.perf_counter()
                features = self.extractor.detect(frame)
                t2 = time.perf_counter()
                view = views[current]
                matched = self.matcher.match(view.features, features)
                t3 = time.perf_counter()
                match_counts.append(len(matched))
                if len(matched) < max(stop.lost_below, 3):
                    status = "lost"
                    reason = (
                        f"{len(matched)} matches with view {current} at iteration {iteration}"
                        f" (fewer than {max(stop.lost_below, 3)})"
                    )
                    break
                error = feature_error(matched, self.max_points)
                offset = self.controller.offset(view.interaction, error)
                twist = self.controller.twist(view.interaction, error)
                t4 = time.perf_counter()
                size = _normalised(offset, wd)
                at_view.append(size)
                within = (
                    np.linalg.norm(offset[:3]) < stop.tolerance_translation * wd
                    and np.degrees(np.linalg.norm(offset[3:])) < stop.tolerance_rotation_deg
                )
                settled_for = settled_for + 1 if within else 0
                pose = sim.get_pose()
                record = StepRecord(
                    iteration,
                    current,
                    pose,
                    frame,
                    features,
                    matched,
                    error,
                    offset,
                    twist,
                    pose_error(pose, info.goal_pose),
                    {},
                    dict(getattr(self.strategy, "diagnostics", {})),
                )
                settled = settled_for >= stop.settle_steps
                if current == info.goal and settled:
                    status = "converged"
                    reason = f"settled at view {current}"
                    self._record_timings(record, timings, (t0, t1, t2, t3, t4, t4))
                    self._emit("on_step", run=info, step=record)
                    break
                chosen = self.strategy.select(
                    Observation(iteration, current, matched, error, settled, features)
                )
                t5 = time.perf_counter()
                self._record_timings(record, timings, (t0, t1, t2, t3, t4, t5))
                self._emit("on_step", run=info, step=record)
                growth = _growth(at_view, stop.diverge_steps)
                if growth > stop.diverge_ratio:
                    status = "diverged"
                    reason = (
                        f"offset grew {growth:.1f}x over {stop.diverge_steps} cycles "
                        f"at view {current}"
                    )
                    break
                if chosen != current:
                    if chosen not in views:
                        raise KeyError(f"strategy chose unknown view '{chosen}'")
                    self._emit("on_switch", run=info, step=record, previous=current, chosen=chosen)
                    current, settled_for, at_view = chosen, 0, []
                    sequence.append(current)
                sim.apply_twist(twist)
        except KeyboardInterrupt:
            status, reason = "interrupted", f"interrupted at iteration {iteration}"
        translation, rotation = pose_error(sim.get_pose(), info.goal_pose)
        result = {
            "status": status,
            "reason": reason,
            "iterations": iteration,
            "view_sequence": sequence,
            "final_view": current,
            "final_error": {
                "translation_m": translation,
                "rotation_deg": rotation,
                "translation_rel": translation / wd,
            },
            "timing_ms": {s: float(np.median(v)) if v else 0.0 for s, v in timings.items()},
            "matches": {
                "min": int(min(match_counts)) if match_counts else 0,
                "median": float(np.median(match_counts)) if match_counts else 0.0,
                "final": int(match_counts[-1]) if match_counts else 0,
            },
        }
        self._emit("on_run_end", run=info, result=result)
        return result

    @staticmethod
    def _record_timings(record: StepRecord, timings: dict, marks: tuple) -> None:
        for stage, a, b in zip(STAGES, marks[:-1], marks[1:], strict=True):
            ms = (b - a) * 1e3
            record.timings_ms[stage] = ms
            timings[stage].append(ms)


def _growth(offsets: list[float], steps: int) -> float:
    """How many times the offset has grown over its baseline at this view, held for ``steps``
    cycles: the smallest of the last ``steps`` offsets over the largest of the first
    ``steps`` (at least 0.05, so that a settled camera's noise is no growth). 0 until there
    are ``2 * steps`` cycles at the view."""
    steps = max(int(steps), 1)
    if len(offsets) < 2 * steps:
        return 0.0
    return min(offsets[-steps:]) / max(max(offsets[:steps]), 0.05)

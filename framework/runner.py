"""The navigation run: the servo loop with a switching strategy and the stop rule.

One control cycle (:mod:`framework.loop`): render -> extract -> match against the current
reference view -> f(I) (eq. 1-3) and the controller's command; then the stop rule
(:mod:`framework.stop`), the strategy (which view next) and the twist applied. The run emits
the lifecycle hooks of :mod:`framework.hookspecs`; recorders and metrics listen there, the run
does not know them.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from framework.geometry import pose_error
from framework.loop import Loop
from framework.recovery import Event, Recovery
from framework.schema import NavigationConfig
from framework.simulator import Simulator
from framework.stop import Monitor, StopRule
from framework.strategy import Navigation, Observation, Strategy
from framework.types import Features, Frame, MatchedSet, ReferenceView

STAGES = ("render", "extract", "match", "control", "plan")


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
    #: the controller's law in this cycle (e.g. far / near)
    phase: str = ""


def _count(nav: Navigation, features: Features, view: str) -> int:
    return len(nav.match(features, view))


class Servo:
    """Runs the loop for one task with the parts it is given, under the stop rule and the
    navigation's rules (recovery, costs learned on the way: :mod:`framework.recovery`)."""

    def __init__(
        self,
        loop: Loop,
        strategy: Strategy,
        stop: StopRule,
        hook: Any = None,
        navigation: NavigationConfig | None = None,
        seed: int = 0,
    ):
        self.loop, self.strategy, self.stop = loop, strategy, stop
        self.hook = hook
        self.navigation = navigation or NavigationConfig()
        #: the run's perturbations are drawn from this (a perturbed loop's)
        self.seed = seed

    def _emit(self, name: str, **kwargs: Any) -> None:
        if self.hook is not None:
            getattr(self.hook, name)(**kwargs)

    def run(self, info: RunInfo, nav: Navigation) -> dict[str, Any]:
        sim, stop, views, loop = self.loop.sim, self.stop, info.views, self.loop
        wd = sim.working_distance
        sim.set_pose(info.start_pose)
        loop.begin(self.seed)
        nav.start_features = loop.extractor.detect(loop.camera())
        timings: dict[str, list[float]] = {s: [] for s in STAGES}
        match_counts: list[int] = []
        phases: dict[str, int] = {}
        status, reason = "timeout", ""
        monitor = Monitor(stop, wd)  # the arrival and divergence tests at the current view
        recovery = Recovery(self.navigation.recovery, nav.least_matches())
        learned: list[dict[str, Any]] = []
        iteration = 0
        try:
            current = self.strategy.start(nav)
        except RuntimeError as exc:
            current, status, reason = info.goal, "lost", f"at the start: {exc}"
        sequence = [current]
        # the current transition: the view it started from ("" at the start or after a
        # recovery: no edge of the graph), the iteration it began, whether it has settled
        origin, began, arrived = "", 0, False
        # the last progress: the start, a view the route had not visited, a recovery; a run
        # that makes none for navigation.recovery.stall cycles (at one view, or going back
        # and forth between views it has seen) has stalled
        progress = 0
        info.extras["initial_view"] = current
        self._emit("on_run_start", run=info)
        cycles = range(1, stop.max_iterations + 1) if status != "lost" else range(0)
        try:
            for iteration in cycles:
                cycle = loop.observe(views[current])
                matched = cycle.matched
                match_counts.append(len(matched))
                command = cycle.command
                chosen = current
                if command is not None:
                    phases[command.phase] = phases.get(command.phase, 0) + 1
                    monitor.update(command.offset, command.arrivable)
                    pose = sim.get_pose()
                    record = StepRecord(
                        iteration,
                        current,
                        pose,
                        cycle.frame,
                        cycle.features,
                        matched,
                        cycle.error,
                        command.offset,
                        command.twist,
                        pose_error(pose, info.goal_pose),
                        dict(cycle.timings_ms),
                        dict(getattr(self.strategy, "diagnostics", {})),
                        command.phase,
                    )
                    if current == info.goal and monitor.settled:
                        status = "converged"
                        reason = f"settled at view {current}"
                        self._record_timings(record, timings, 0.0)
                        self._emit("on_step", run=info, step=record)
                        break
                    t = time.perf_counter()
                    seen = Observation(
                        iteration, current, matched, cycle.error, monitor.settled, cycle.features
                    )
                    chosen = self.strategy.select(seen)
                    self._record_timings(record, timings, (time.perf_counter() - t) * 1e3)
                    self._emit("on_step", run=info, step=record)
                cause = recovery.cause(
                    len(matched), cycle.lost, monitor.diverged, iteration - progress
                )
                if cause is not None:
                    back = None
                    if recovery.left > 0:
                        back = recovery.fallback(
                            sequence,
                            current,
                            partial(_count, nav, cycle.features),
                            list(views),
                        )
                    if back is None:
                        status, reason = self._failure(cause, recovery, current, matched, monitor)
                        reason = f"{reason} at iteration {iteration}"
                        break
                    event = Event(iteration, current, origin, cause, len(matched), *back)
                    recovery.events.append(event)
                    nav.failed.add((origin, current))
                    if nav.graph is not None and origin:
                        nav.graph.forbid(origin, current)
                    self.strategy.recovered(event.to)
                    self._emit("on_recovery", run=info, iteration=iteration, event=event.as_dict())
                    current, origin, began, arrived = event.to, "", iteration, False
                    progress = iteration
                    monitor.reset()
                    recovery.switched()
                    sequence.append(current)
                    continue  # this cycle's twist led away: not applied
                if monitor.settled and not arrived:
                    arrived = True
                    if self.navigation.learn_costs and origin and nav.graph is not None:
                        nav.graph.learn(origin, current, iteration - began)
                        learned.append(
                            {"from": origin, "to": current, "iterations": iteration - began}
                        )
                if chosen != current:
                    if chosen not in views:
                        raise KeyError(f"strategy chose unknown view '{chosen}'")
                    self._emit("on_switch", run=info, step=record, previous=current, chosen=chosen)
                    origin, began, arrived = current, iteration, False
                    if chosen not in sequence:
                        progress = iteration
                    current = chosen
                    monitor.reset()
                    recovery.switched()
                    sequence.append(current)
                loop.act(cycle)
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
            "phases": phases,
            "recoveries": [e.as_dict() for e in recovery.events],
            "learned_costs": learned,
        }
        self._emit("on_run_end", run=info, result=result)
        return result

    def _failure(
        self, cause: str, recovery: Recovery, current: str, matched: MatchedSet, monitor: Monitor
    ) -> tuple[str, str]:
        """The status and reason of a run whose transition failed with no recovery left."""
        spent = (
            f" (after {len(recovery.events)} recoveries, navigation.recovery.budget)"
            if self.navigation.recovery.enabled
            else ""
        )
        if cause == "stalled":
            return "timeout", (
                f"{self.navigation.recovery.stall} cycles without progress, at view {current}"
                f"{spent}"
            )
        if cause == "diverged":
            return "diverged", (
                f"offset grew {monitor.growth:.1f}x over {self.stop.diverge_steps} cycles at "
                f"view {current}{spent}"
            )
        if recovery.left > 0:  # recovery was possible, but no view matches any more
            return "lost", (
                f"no reference view shares {recovery.least} features with the image any more "
                f"({len(matched)} matches with view {current})"
            )
        return "lost", (
            f"{len(matched)} matches with view {current} (fewer than "
            f"{self.loop.least_matches if cause == 'lost' else self.navigation.recovery.below})"
            f"{spent}"
        )

    @staticmethod
    def _record_timings(record: StepRecord, timings: dict, plan_ms: float) -> None:
        record.timings_ms["plan"] = plan_ms
        for stage in STAGES:
            timings[stage].append(record.timings_ms[stage])

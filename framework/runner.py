"""The navigation run: the servo loop with a switching strategy and the stop rule.

One control cycle (:mod:`framework.loop`): render -> extract -> match against the current
reference view -> f(I) (eq. 1-3) and the controller's command; then the stop rule
(:mod:`framework.stop`), the strategy (which view next) and the twist applied. The run emits
the lifecycle hooks of :mod:`framework.hookspecs`; recorders and metrics listen there, the run
does not know them.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from framework.geometry import pose_error
from framework.graph import ViewGraph
from framework.loop import Loop
from framework.recovery import Event, Recovery
from framework.schema import NavigationConfig
from framework.signals import raise_pending
from framework.simulator import Simulator
from framework.stop import Monitor, StopRule
from framework.strategy import Navigation, Observation, Strategy
from framework.transition import arrival_floor, converged, convergence_threshold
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
    #: the view graph the strategy navigates (None for a single-view task)
    graph: ViewGraph | None = None
    #: the first view the strategy chose (set when the run starts)
    initial_view: str = ""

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


@dataclass
class _Run:
    """The state of one navigation run as its cycles go by."""

    #: the arrival and divergence tests at the current view
    monitor: Monitor
    recovery: Recovery
    current: str = ""
    sequence: list[str] = field(default_factory=list)
    iteration: int = 0
    status: str = "timeout"
    reason: str = ""
    #: the current transition: the view it started from ("" at the start or after a
    #: recovery: no edge of the graph), the iteration it began, whether it has settled
    origin: str = ""
    began: int = 0
    arrived: bool = False
    #: the current transition's convergence thresholds (:meth:`Servo._reached`; set at its
    #: first observed cycle)
    threshold: np.ndarray | None = None
    #: the last progress: the start, a view the route had not visited, a recovery; a run that
    #: makes none for navigation.recovery.stall cycles (at one view, or going back and forth
    #: between views it has seen) has stalled
    progress: int = 0
    timings: dict[str, list[float]] = field(default_factory=lambda: {s: [] for s in STAGES})
    match_counts: list[int] = field(default_factory=list)
    phases: dict[str, int] = field(default_factory=dict)
    learned: list[dict[str, Any]] = field(default_factory=list)
    #: the twists the camera applied, the latest last (as many as it may retrace)
    applied: deque = field(default_factory=deque)
    #: retracing them (no view to go back to): the failure's cause, its matches, cycles done
    retracing: tuple[str, int, int] | None = None

    def go(self, view: str, origin: str, progress: bool) -> None:
        """Servo to ``view`` from this cycle on (a switch, or a recovery's way back)."""
        self.origin, self.began, self.arrived = origin, self.iteration, False
        self.threshold = None
        if progress:
            self.progress = self.iteration
        self.current = view
        self.monitor.reset()
        self.recovery.switched()
        self.sequence.append(view)

    def result(self, pose: np.ndarray, goal_pose: np.ndarray, wd: float) -> dict[str, Any]:
        translation, rotation = pose_error(pose, goal_pose)
        counts = self.match_counts
        return {
            "status": self.status,
            "reason": self.reason,
            "iterations": self.iteration,
            "view_sequence": self.sequence,
            "final_view": self.current,
            "final_error": {
                "translation_m": translation,
                "rotation_deg": rotation,
                "translation_rel": translation / wd,
            },
            # the true error within the stop rule's tolerances: the arrival the stop rule
            # tells is the controller's own estimate, which a poor law gets wrong
            "within_tolerance": bool(
                translation < self.monitor.rule.tolerance_translation * wd
                and rotation < self.monitor.rule.tolerance_rotation_deg
            ),
            "timing_ms": {s: float(np.median(v)) if v else 0.0 for s, v in self.timings.items()},
            # the mean: a stage that costs more on some cycles (a detection every few frames,
            # candidates every few cycles) counts in full
            "timing_mean_ms": {s: float(np.mean(v)) if v else 0.0 for s, v in self.timings.items()},
            "matches": {
                "min": int(min(counts)) if counts else 0,
                "median": float(np.median(counts)) if counts else 0.0,
                "final": int(counts[-1]) if counts else 0,
            },
            "phases": self.phases,
            "recoveries": [e.as_dict() for e in self.recovery.events],
            "learned_costs": self.learned,
        }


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

    def start(self, start_pose: np.ndarray) -> Features:
        """Put the camera at ``start_pose``, begin the loop (its perturbations drawn from the
        run's seed) and return the features of the camera's first image: what the strategy
        chooses its first view from (:attr:`Navigation.start_features`). Then :meth:`run`."""
        self.loop.sim.set_pose(start_pose)
        self.loop.begin(self.seed)
        return self.loop.extractor.detect(self.loop.camera())

    def run(self, info: RunInfo, nav: Navigation) -> dict[str, Any]:
        """Servo from where :meth:`start` put the camera until the goal view is reached, the
        run fails or the iterations run out; emits the lifecycle hooks and returns the run's
        result."""
        sim = self.loop.sim
        monitor = Monitor(self.stop, sim.working_distance)
        run = _Run(
            monitor,
            Recovery(
                self.navigation.recovery,
                nav.least_matches(),
                self.stop.coast,
                sim.working_distance,
            ),
        )
        run.applied = deque(maxlen=self.navigation.recovery.retrace)
        try:
            run.current = self.strategy.start(nav)
        except RuntimeError as exc:
            run.current, run.status, run.reason = info.goal, "lost", f"at the start: {exc}"
        run.sequence = [run.current]
        info.initial_view = run.current
        self._emit("on_run_start", run=info)
        cycles = range(1, self.stop.max_iterations + 1) if run.status != "lost" else range(0)
        looping = time.perf_counter()
        try:
            for run.iteration in cycles:
                raise_pending()  # an interrupt a library swallowed (framework.signals)
                if self._cycle(run, info, nav):
                    break
        except KeyboardInterrupt:
            run.status, run.reason = "interrupted", f"interrupted at iteration {run.iteration}"
        if run.status == "timeout" and not run.reason:  # the budget ran out, nothing failed
            run.reason = (
                f"not arrived within stop.max_iterations ({self.stop.max_iterations}), "
                f"servoing to view {run.current}"
            )
        looped = time.perf_counter() - looping
        result = run.result(sim.get_pose(), info.goal_pose, sim.working_distance)
        # servo cycles per second of the loop's wall clock (hooks, recording included)
        result["loop_hz"] = run.iteration / looped if run.iteration and looped > 0 else 0.0
        self._emit("on_run_end", run=info, result=result)
        return result

    def _cycle(self, run: _Run, info: RunInfo, nav: Navigation) -> bool:
        """One control cycle: observe, test arrival, let the strategy choose, recover from a
        failing transition, learn an arrived one's cost, switch, act. True: the run ends."""
        if run.retracing is not None:
            return self._retrace(run, info, nav)
        cycle = self.loop.observe(info.views[run.current])
        run.match_counts.append(len(cycle.matched))
        chosen, record, reached = run.current, None, False
        if cycle.command is not None:
            command = cycle.command
            run.phases[command.phase] = run.phases.get(command.phase, 0) + 1
            run.monitor.update(command.offset, command.arrivable)
            pose = self.loop.sim.get_pose()
            record = StepRecord(
                run.iteration,
                run.current,
                pose,
                cycle.frame,
                cycle.features,
                cycle.matched,
                cycle.error,
                command.offset,
                command.twist,
                pose_error(pose, info.goal_pose),
                dict(cycle.timings_ms),
                dict(getattr(self.strategy, "diagnostics", {})),
                command.phase,
            )
            if run.current == info.goal and run.monitor.settled:
                run.status, run.reason = "converged", f"settled at view {run.current}"
                self._record_timings(record, run.timings, 0.0)
                self._emit("on_step", run=info, step=record)
                return True
            t = time.perf_counter()
            # a coasting cycle's error is the last one observed, no new measurement
            reached = not cycle.coasting and self._reached(run, info, nav, cycle.error)
            seen = Observation(
                run.iteration,
                run.current,
                cycle.matched,
                cycle.error,
                run.monitor.settled,
                cycle.features,
                reached,
            )
            chosen = self.strategy.select(seen)
            self._record_timings(record, run.timings, (time.perf_counter() - t) * 1e3)
            self._emit("on_step", run=info, step=record)
        cause = run.recovery.cause(
            len(cycle.matched), cycle.lost, run.monitor.diverged, run.iteration - run.progress
        )
        if cause is not None:
            return self._recover(run, info, nav, cause, cycle)
        if (run.monitor.settled or reached) and not run.arrived:
            run.arrived = True  # the transition's cost, in the unit of the graph's costs
            if self.navigation.learn_costs and run.origin and nav.graph is not None:
                taken = run.iteration - run.began
                nav.graph.learn(run.origin, run.current, taken)
                run.learned.append({"from": run.origin, "to": run.current, "iterations": taken})
        if chosen != run.current:
            if chosen not in info.views:
                raise KeyError(f"strategy chose unknown view '{chosen}'")
            self._emit("on_switch", run=info, step=record, previous=run.current, chosen=chosen)
            run.go(chosen, origin=run.current, progress=chosen not in run.sequence)
        self.loop.act(cycle)
        if cycle.command is not None:
            run.recovery.moved(cycle.command.twist)
            if np.any(cycle.command.twist):
                run.applied.append(np.array(cycle.command.twist, dtype=float))
        return False

    def _reached(self, run: _Run, info: RunInfo, nav: Navigation, error: np.ndarray) -> bool:
        """Whether the transition to the current view has converged by the rule the costs
        count to (:attr:`Observation.reached`); its thresholds fixed at its first cycle."""
        if nav.transition is None:
            return False
        if run.threshold is None:
            view = info.views[run.current]
            floor = arrival_floor(self.stop, self.loop.sim.working_distance, view)
            run.threshold = convergence_threshold(nav.transition, error, floor)
        return converged(error, run.threshold)

    def _recover(self, run: _Run, info: RunInfo, nav: Navigation, cause: str, cycle) -> bool:
        """The transition fails (``cause``): back to a view that still matches, the transition
        marked failed and the graph re-planned; with none, the camera retraces its motion
        (:meth:`_retrace`); with no recovery left, the run's end (True)."""
        back = None
        if run.recovery.left > 0:
            back = run.recovery.fallback(
                run.sequence,
                run.current,
                partial(_count, nav, cycle.features),
                list(info.views),
            )
        strong = back is not None and back[1] >= self.navigation.recovery.min_matches
        if not strong and run.recovery.left > 0 and run.applied:
            run.retracing = (cause, len(cycle.matched), 0)  # a view that matches well first
            return False
        if back is None:
            return self._end(run, cause, len(cycle.matched))
        event = Event(run.iteration, run.current, run.origin, cause, len(cycle.matched), *back)
        return self._back(run, info, nav, event)

    def _retrace(self, run: _Run, info: RunInfo, nav: Navigation) -> bool:
        """One cycle of retracing: undo the latest applied twist for one control period, then
        look for a view to go back to (all features detected anew) that shares the recovery's
        ``min_matches``; once the retrace is spent, any view that matches at all; the run is
        lost when none does (True)."""
        cause, matches, done = run.retracing
        self.loop.sim.apply_twist(-run.applied.pop())
        done += 1
        features = self.loop.extractor.detect(self.loop.camera())
        back = run.recovery.fallback(
            run.sequence, run.current, partial(_count, nav, features), list(info.views)
        )
        weak = back is not None and back[1] < self.navigation.recovery.min_matches
        if back is None or (weak and run.applied):
            if run.applied:
                run.retracing = (cause, matches, done)
                return False
            return self._end(run, cause, matches, f", after retracing {done} cycles,")
        run.retracing = None
        self.loop.extractor.restart()  # the features followed before the retrace are gone
        event = Event(run.iteration, run.current, run.origin, cause, matches, *back, done)
        return self._back(run, info, nav, event)

    def _end(self, run: _Run, cause: str, matches: int, how: str = "") -> bool:
        """The run ends: its transition failed with nothing to go back to (True)."""
        run.status, run.reason = self._failure(
            cause, run.recovery, run.current, matches, run.monitor
        )
        run.reason += f"{how} at iteration {run.iteration}"
        return True

    def _back(self, run: _Run, info: RunInfo, nav: Navigation, event: Event) -> bool:
        """Go back to the recovery's view: the failed transition marked, the graph re-planned."""
        run.recovery.events.append(event)
        nav.fail(run.origin, run.current)
        if event.to != run.origin and event.to != run.current:
            # nor from the view it goes back to (the start's own transition has no origin):
            # the camera returns to where the transition failed from
            nav.fail(event.to, run.current)
        self.strategy.recovered(event.to)
        self._emit("on_recovery", run=info, iteration=run.iteration, event=event.as_dict())
        run.go(event.to, origin="", progress=True)  # this cycle's twist led away: not applied
        return False

    def _failure(
        self, cause: str, recovery: Recovery, current: str, matches: int, monitor: Monitor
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
        if cause == "dithering":
            rule = self.navigation.recovery
            return "timeout", (
                f"dithering at view {current}: the camera travelled a working distance in "
                f"{rule.dither} cycles and came less than {rule.dither_net:g} of it nearer "
                f"anywhere{spent}"
            )
        if cause == "diverged":
            return "diverged", (
                f"offset grew {monitor.growth:.1f}x over {self.stop.diverge_steps} cycles at "
                f"view {current}{spent}"
            )
        if recovery.left > 0:  # recovery was possible, but no view matches any more
            return "lost", (
                f"no reference view shares {recovery.least} features with the image any more "
                f"({matches} matches with view {current})"
            )
        return "lost", (
            f"{matches} matches with view {current} (fewer than "
            f"{self.loop.least_matches if cause == 'lost' else self.navigation.recovery.below})"
            f"{spent}"
        )

    @staticmethod
    def _record_timings(record: StepRecord, timings: dict, plan_ms: float) -> None:
        record.timings_ms["plan"] = plan_ms
        for stage in STAGES:
            timings[stage].append(record.timings_ms[stage])

"""One control cycle, the same in every servo loop of the framework.

render -> extract -> match against the target view -> f(I) (eq. 1-3) -> controller -> twist.
A frame with fewer than the loop's ``least_matches`` is a dropout: for up to ``coast``
consecutive frames the camera keeps the last twist, or stands still (``coast_motion="hold"``;
the cycle is *coasting*, and its error and offset are the last observed ones); only after that
is the view lost. A random occlusion or a marginal match that hides the features for a frame or
two does not end the transition (beyond the paper, which does not say; ``stop.coast=0``: lost
at the first such frame).
Navigation runs (:mod:`framework.runner`), training transitions and the oracle
(:mod:`framework.transition`), the noise ceiling and the edge study all step through
:meth:`Loop.observe` and :meth:`Loop.act`, so a controller, a perturbation or the loss rule
acts everywhere at once. What ends a run (arrival, divergence, a budget) is the caller's: a
navigation's stop rule (:mod:`framework.stop`) or a training transition's convergence rule.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from framework.controller import Command, Controller, checked_command
from framework.extractor import Extractor
from framework.matching import Matcher
from framework.moments import feature_error
from framework.perturbation import Perturbation
from framework.simulator import Simulator
from framework.stop import Monitor, StopRule
from framework.types import Features, Frame, MatchedSet, ReferenceView


@dataclass
class Cycle:
    """One cycle's observation and command. ``error`` and ``command`` are ``None`` when
    fewer than the loop's ``least_matches`` features matched and the coasting is spent (the
    view is lost); a coasting cycle's are the last observed error and the last command
    (phase ``coast``, never arrivable)."""

    frame: Frame
    features: Features
    matched: MatchedSet
    error: np.ndarray | None
    command: Command | None
    #: wall milliseconds of the stages render, extract, match, control
    timings_ms: dict[str, float] = field(default_factory=dict)
    coasting: bool = False

    @property
    def lost(self) -> bool:
        return self.command is None


class Loop:
    """The parts one control cycle uses, and the target's state (the controller is reset when
    the target view changes or :meth:`begin` starts a transition)."""

    def __init__(
        self,
        sim: Simulator,
        extractor: Extractor,
        matcher: Matcher,
        controller: Controller,
        max_points: int = 200,
        least_matches: int = 3,
        perturbation: Perturbation | None = None,
        coast: int = 0,
        coast_motion: str = "last",
    ):
        self.sim, self.extractor, self.matcher = sim, extractor, matcher
        self.controller = controller
        self.max_points = max_points
        self.least_matches = max(int(least_matches), 3)
        #: dropout frames the camera coasts through on its last twist before the view is lost
        self.coast = max(int(coast), 0)
        #: ``last``: the camera keeps its last twist while coasting; ``hold``: it stands still
        self.coast_motion = coast_motion
        #: what the camera does to each rendered frame (None: nothing; the live loop's)
        self.perturbation = perturbation
        self._target: str | None = None
        self._last: Frame | None = None
        self._held: tuple[np.ndarray, Command] | None = None  # last error and command
        self._dropouts = 0

    def begin(self, seed: int | None = None) -> None:
        """A new transition starts (from a restored or a new state): reset the controller (and
        draw the perturbations from ``seed``)."""
        self._target = None
        self._last = None
        self._held, self._dropouts = None, 0
        self.extractor.restart()
        if self.perturbation is not None and seed is not None:
            self.perturbation.reset(seed)

    def camera(self) -> Frame:
        """The rendered frame, as the (perturbed) camera delivers it."""
        frame = self.sim.render()
        if self.perturbation is None:
            return frame
        delivered = self.perturbation.apply(frame)
        if delivered is None:  # dropped: the last frame again (the first is never dropped)
            delivered = self._last if self._last is not None else frame
        self._last = delivered
        return delivered

    def observe(self, view: ReferenceView) -> Cycle:
        """Render, extract, match against ``view`` and compute this cycle's command."""
        if view.id != self._target:
            self.controller.reset()
            self._target = view.id
            self._held, self._dropouts = None, 0
        t0 = time.perf_counter()
        frame = self.camera()
        t1 = time.perf_counter()
        features = self.extractor.follow(frame)
        t2 = time.perf_counter()
        matched = self.matcher.match(view.features, features)
        t3 = time.perf_counter()
        error = command = None
        coasting = False
        if len(matched) >= self.least_matches:
            error = feature_error(matched, self.max_points)
            command = checked_command(
                self.controller.command(matched, error, view, self.sim.twist_basis()),
                self.controller,
            )
            self._held, self._dropouts = (error, command), 0
        elif self._held is not None and self._dropouts < self.coast:
            self._dropouts += 1
            error, last = self._held
            twist = last.twist if self.coast_motion == "last" else np.zeros_like(last.twist)
            command, coasting = Command(twist, last.offset, False, "coast"), True
        t4 = time.perf_counter()
        ms = {
            "render": (t1 - t0) * 1e3,
            "extract": (t2 - t1) * 1e3,
            "match": (t3 - t2) * 1e3,
            "control": (t4 - t3) * 1e3,
        }
        return Cycle(frame, features, matched, error, command, ms, coasting)

    def act(self, cycle: Cycle) -> None:
        """Apply the cycle's twist for one control period."""
        if cycle.command is not None:
            self.sim.apply_twist(cycle.command.twist)


@dataclass
class Arrival:
    """How one servo run to a single view ended (:func:`servo_to`): ``status`` converged,
    lost, diverged or timeout, the cycles it took, and per cycle the match count and the
    controller's phase."""

    status: str
    iterations: int
    matches: list[int]
    phases: list[str]


def servo_to(
    loop: Loop, view: ReferenceView, rule: StopRule, budget: int, seed: int | None = None
) -> Arrival:
    """Servo from the simulator's current state to ``view`` under the stop rule
    (:class:`framework.stop.Monitor`: settled, diverged; lost below the loop's least matches)
    within ``budget`` cycles (a perturbed loop's perturbations drawn from ``seed``). The
    navigation run applies the same rule at every view it servoes to, with a strategy choosing
    the view (:mod:`framework.runner`)."""
    loop.begin(seed)
    monitor = Monitor(rule, loop.sim.working_distance)
    matches: list[int] = []
    phases: list[str] = []
    for iteration in range(1, budget + 1):
        cycle = loop.observe(view)
        matches.append(len(cycle.matched))
        if cycle.lost:
            return Arrival("lost", iteration, matches, phases)
        phases.append(cycle.command.phase)
        monitor.update(cycle.command.offset, cycle.command.arrivable)
        if monitor.settled:
            return Arrival("converged", iteration, matches, phases)
        if monitor.diverged:
            return Arrival("diverged", iteration, matches, phases)
        loop.act(cycle)
    return Arrival("timeout", budget, matches, phases)

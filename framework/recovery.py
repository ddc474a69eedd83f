"""Recovery from a failing transition (beyond the paper): go back, mark, re-plan.

The paper's navigation ends a run the first time a transition fails: the features of the view
being servoed to are lost, or the camera moves away from it. A transition can fail for reasons
no estimate foresaw (a view chosen on 15 matches shares 2 a few cycles later; the ocean).
Recovery makes the run survive such a transition, whatever the strategy:

* **When.** The run is *losing* its current view when the matches with it fall below
  ``below`` and below ``fraction`` of the most it had there (a view chosen on few matches is
  not losing while it keeps them) for more than the stop rule's ``coast`` consecutive cycles
  (a frame or two of occlusion is a dropout, not a failing transition), when the view is lost
  (fewer than the stop rule's ``lost_below`` for longer than that, :mod:`framework.loop`), when
  the stop rule's divergence test fires, or when it has *stalled*: ``stall`` cycles without
  progress (no view the route had not visited yet): a law that holds the camera near a view
  but never within the stop rule's tolerances (the goal included: on the semi-cylinder the law
  held the camera 15 cm below a sky-only goal for 370 cycles after a four-row transition that
  a route through the rows between arrives by), a view the strategy finds no way on from (a
  dead end: the transition that led there is marked failed), or a strategy going back and
  forth between two views.
* **Where to.** Back to the most recent view of the run's route that still shares
  ``min_matches`` features with the current image; when none does, the view (of all) sharing
  the most, if it shares enough to servo on (the candidates' least, n_min).
* **Retracing.** When no view shares ``min_matches`` features to go back to, the camera
  retraces its own motion (as a robot knows it: the twists it applied, undone one control
  period each, last first) for up to ``retrace`` cycles, until one does; once the retrace is
  spent, any view sharing the candidates' least will do, and only with none is the run lost.
  A view found on a handful of matches where the camera lost its way is seldom one it can
  servo to: the paper's law, lost over the equator pole to pole, went back and forth between
  two such views until its recoveries ran out. Each retracing cycle counts as an iteration;
  the recovery's event says how many it took.
* **What it learns.** The transition that failed (the view it was servoed to, from the view
  before it) is marked failed for the rest of the run: no strategy is offered it again as a
  candidate from that view, and the view graph loses that edge (Dijkstra re-plans). So is the
  transition from the view gone back to, when that is another (the start's own transition
  has no view before it): the camera returns to where the failed one began. On the
  semi-cylinder a start's first view three rows down failed, and from the view gone back to
  it was chosen again, four times (751 iterations; 398 with this rule).

A run ends ``lost`` only when no reference view matches any more and ``diverged`` only when
the recoveries are exhausted (``budget``). ``navigation.recovery.enabled=false`` gives the
paper's behaviour. Every recovery is an event (:class:`Event`): ``recoveries`` in
``result.json``, a column of ``summary.csv``, an entry in ``trace.json`` and in the Rerun
recording.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from framework.errors import ConfigError
from framework.geometry import apply_twist


@dataclass
class RecoveryRule:
    """Settings of recovery (config group ``navigation.recovery``)."""

    enabled: bool = True
    #: recoveries a run may make; the next failure ends it (lost or diverged)
    budget: int = 10
    #: losing: fewer matches than this with the current view (the config: a candidate's
    #: least, criteria.n_min; with 8, 30 % occlusion made every one-row step south of lat-30
    #: on the globe "losing" on its way, and pole to pole spent its recoveries there) ...
    below: int = 5
    #: ... and fewer than this fraction of the most it had at this view
    fraction: float = 0.5
    #: a view of the route to go back to must share this many features with the image
    min_matches: int = 12
    #: stalled: this many cycles without a view the route had not visited
    #: (0: never)
    stall: int = 200
    #: no view to go back to: retrace up to this many of the last cycles' motions, in reverse,
    #: until one matches (0: the run is lost at once)
    retrace: int = 30
    #: dithering: over this many cycles at one view the camera travelled a working distance or
    #: more (its odometry) ... (0: never)
    dither: int = 40
    #: ... and its net displacement was less than this fraction of the way it travelled
    dither_net: float = 0.1

    def check(self) -> None:
        checked = (
            ("budget", 0),
            ("below", 0),
            ("min_matches", 3),
            ("stall", 0),
            ("retrace", 0),
            ("dither", 0),
        )
        for name, least in checked:
            if getattr(self, name) < least:
                raise ConfigError(
                    f"navigation.recovery.{name}: {getattr(self, name)}; allowed: {least} or more"
                )
        for name in ("fraction", "dither_net"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value <= 1.0):
                raise ConfigError(
                    f"navigation.recovery.{name}: {value:g}; allowed: between 0 and 1"
                )


@dataclass
class Event:
    """One recovery: at ``iteration`` the transition to ``failed`` (from ``origin``, empty for
    the start) failed for ``cause`` (losing, lost, diverged) with ``matches`` matches left;
    the run went back to ``to``, which shared ``to_matches`` features with the image after the
    camera had retraced its last ``retraced`` cycles' motions (0: at once)."""

    iteration: int
    failed: str
    origin: str
    cause: str
    matches: int
    to: str
    to_matches: int
    retraced: int = 0

    def as_dict(self) -> dict:
        return asdict(self)


class Odometry:
    """The camera's poses at one view as its applied twists put them
    (:func:`framework.geometry.apply_twist`), in working distances, over its last ``keep``
    cycles: how far it travelled and how far it got."""

    def __init__(self, working_distance: float = 1.0, keep: int = 1):
        self.wd = float(working_distance)
        self.keep = max(int(keep), 1) + 1
        self.reset()

    def reset(self) -> None:
        self.pose = np.eye(4)
        self.positions: deque = deque([np.zeros(3)], maxlen=self.keep)
        self.travelled: deque = deque([0.0], maxlen=self.keep)

    def add(self, twist) -> None:
        """One cycle's twist (camera frame, one control period; zero: it stood still)."""
        self.pose = apply_twist(self.pose, np.asarray(twist, dtype=float))
        position = self.pose[:3, 3] / self.wd
        self.travelled.append(
            self.travelled[-1] + float(np.linalg.norm(position - self.positions[-1]))
        )
        self.positions.append(position)

    def dithering(self, window: int, net: float) -> bool:
        """Whether over the last ``window`` cycles (at most ``keep``) the camera travelled a
        working distance or more and ended less than ``net`` of that from where it was."""
        if window < 1 or len(self.positions) <= window:
            return False
        way = self.travelled[-1] - self.travelled[-1 - window]
        gone = float(np.linalg.norm(self.positions[-1] - self.positions[-1 - window]))
        return way >= 1.0 and gone < net * way


class Recovery:
    """The recovery rule applied through one run: :meth:`cause` tells whether the current
    transition is failing, :meth:`fallback` where to go back to."""

    def __init__(
        self, rule: RecoveryRule, least: int, patience: int = 0, working_distance: float = 1.0
    ):
        self.rule = rule
        self.odometry = Odometry(working_distance, rule.dither)
        #: the fewest matches a view needs to be servoed to at all
        self.least = max(int(least), 3)
        #: losing cycles in a row tolerated as a dropout (the stop rule's ``coast``)
        self.patience = max(int(patience), 0)
        self.events: list[Event] = []
        self.peak = 0
        self.losing_for = 0

    @property
    def left(self) -> int:
        return self.rule.budget - len(self.events) if self.rule.enabled else 0

    def switched(self) -> None:
        """A new target view: its match count and its odometry start afresh."""
        self.peak = self.losing_for = 0
        self.odometry.reset()

    def moved(self, twist) -> None:
        """The camera applied ``twist`` (camera frame, one control period); kept only while
        the dithering rule applies."""
        if self.rule.enabled and self.rule.dither:
            self.odometry.add(twist)

    def cause(self, matches: int, lost: bool, diverged: bool, cycles: int = 0) -> str | None:
        """``losing``, ``lost``, ``diverged``, ``stalled`` or ``dithering`` when the
        transition fails this cycle, ``cycles`` after the run's last progress."""
        self.peak = max(self.peak, matches)
        if lost:
            return "lost"
        if diverged:
            return "diverged"
        rule = self.rule
        if not rule.enabled:
            return None
        if matches < rule.below and matches < rule.fraction * self.peak:
            self.losing_for += 1
            if self.losing_for > self.patience:
                return "losing"
        else:
            self.losing_for = 0
        if rule.stall and cycles >= rule.stall:
            return "stalled"
        if rule.dither and self.odometry.dithering(rule.dither, rule.dither_net):
            return "dithering"
        return None

    def fallback(
        self,
        route: Sequence[str],
        failed: str,
        count: Callable[[str], int],
        views: Iterable[str],
    ) -> tuple[str, int] | None:
        """The view to go back to, and its matches with the current image: the most recent of
        ``route`` sharing ``min_matches``, else the best of ``views`` sharing ``least``; never
        ``failed``. ``None`` when no view matches."""
        tried: dict[str, int] = {}

        def matches(v: str) -> int:
            if v not in tried:
                tried[v] = count(v)
            return tried[v]

        for v in reversed(route):
            if v != failed and matches(v) >= self.rule.min_matches:
                return v, tried[v]
        others = [v for v in views if v != failed]
        if not others:
            return None
        best = max(others, key=matches)
        return (best, tried[best]) if tried[best] >= self.least else None

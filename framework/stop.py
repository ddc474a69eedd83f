"""When a servo run ends: arrival, divergence, loss and the iteration budget.

The rule is the same for every controller: each controller reports, every cycle, its estimate
of the camera's displacement from the reference view (:attr:`framework.controller.Command.
offset`) and whether its law in that cycle can tell an arrival (:attr:`Command.arrivable`);
the camera has arrived when that offset stays within the tolerances for ``settle_steps``
consecutive cycles. Tolerances are fractions of the working distance and degrees; the
task-space error a run reports is measured independently, from the simulator's poses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from framework.errors import ConfigError

#: what a coasting camera does (:mod:`framework.loop`)
COAST_MOTIONS = ("hold", "last")


@dataclass
class StopRule:
    """The stop rule of a servo run (config group ``stop``)."""

    #: arrival: the controller's offset within these (x working distance, degrees) ...
    tolerance_translation: float = 0.006
    tolerance_rotation_deg: float = 0.3
    #: ... for this many consecutive cycles
    settle_steps: int = 3
    max_iterations: int = 300
    #: lost: fewer matches than this with the current view (never fewer than 3) ...
    lost_below: int = 3
    #: ... for more than this many consecutive cycles, the camera standing still meanwhile
    #: (:mod:`framework.loop`; a navigation's losing test waits as long,
    #: :mod:`framework.recovery`); 0: lost at once, the paper's reading
    coast: int = 3
    #: what the camera does meanwhile: ``hold``, stand still; ``last``, the last twist
    coast_motion: str = "hold"
    #: diverged: the offset stays above ``diverge_ratio`` x its baseline at the current view
    #: for ``diverge_steps`` consecutive cycles; the baseline is the largest offset of the
    #: first ``diverge_steps`` cycles there (new features entering a dynamic set make the
    #: first estimates jump while the camera moves the right way)
    diverge_ratio: float = 4.0
    diverge_steps: int = 5

    def check(self) -> None:
        for name in ("tolerance_translation", "tolerance_rotation_deg"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(
                    f"stop.{name}: {value:g}; allowed: a finite number >= 0 (0: never arrive)"
                )
        if not (math.isfinite(self.diverge_ratio) and self.diverge_ratio > 0):
            raise ConfigError(
                f"stop.diverge_ratio: {self.diverge_ratio:g}; allowed: a finite number > 0"
            )
        for name in ("settle_steps", "max_iterations", "diverge_steps"):
            value = getattr(self, name)
            if value < 1:
                raise ConfigError(f"stop.{name}: {value}; allowed: 1 or more")
        if self.coast_motion not in COAST_MOTIONS:
            raise ConfigError(
                f"stop.coast_motion: '{self.coast_motion}'; allowed: {', '.join(COAST_MOTIONS)}"
            )
        for name in ("lost_below", "coast"):
            if getattr(self, name) < 0:
                raise ConfigError(f"stop.{name}: {getattr(self, name)}; allowed: 0 or more")

    def transition_key(self) -> tuple:
        """The settings a single transition's outcome depends on (the cache keys of training
        runs and of simulated edge costs): the tolerances set the noise floor, ``lost_below``
        and the coasting end a lost run (without coasting: the keys as before it)."""
        used = (self.tolerance_translation, self.tolerance_rotation_deg, self.lost_below)
        return used + ((self.coast, self.coast_motion) if self.coast else ())

    @property
    def least_matches(self) -> int:
        """The fewest matches a cycle can servo on."""
        return max(int(self.lost_below), 3)

    def within(self, offset: np.ndarray, working_distance: float) -> bool:
        """Whether a camera offset (m, rad) is within the arrival tolerances."""
        return bool(
            np.linalg.norm(offset[:3]) < self.tolerance_translation * working_distance
            and np.degrees(np.linalg.norm(offset[3:])) < self.tolerance_rotation_deg
        )


def offset_size(offset: np.ndarray, working_distance: float) -> float:
    """Size of a camera offset: translation in working distances, rotation in radians."""
    return float(
        np.hypot(np.linalg.norm(offset[:3]) / working_distance, np.linalg.norm(offset[3:]))
    )


def growth(offsets: list[float], steps: int) -> float:
    """How many times the offset has grown over its baseline at this view, held for ``steps``
    cycles: the smallest of the last ``steps`` offsets over the largest of the first
    ``steps`` (at least 0.05, so that a settled camera's noise is no growth). 0 until there
    are ``2 * steps`` cycles at the view."""
    steps = max(int(steps), 1)
    if len(offsets) < 2 * steps:
        return 0.0
    return min(offsets[-steps:]) / max(max(offsets[:steps]), 0.05)


class Monitor:
    """The stop rule applied cycle by cycle at one reference view: :meth:`reset` when the
    target changes, :meth:`update` with each cycle's command."""

    def __init__(self, rule: StopRule, working_distance: float):
        self.rule, self.wd = rule, working_distance
        self.reset()

    def reset(self) -> None:
        self.settled_for = 0
        self.sizes: list[float] = []

    def update(self, offset: np.ndarray, arrivable: bool = True) -> None:
        self.settled_for = (
            self.settled_for + 1 if arrivable and self.rule.within(offset, self.wd) else 0
        )
        self.sizes.append(offset_size(offset, self.wd))

    @property
    def settled(self) -> bool:
        return self.settled_for >= self.rule.settle_steps

    @property
    def growth(self) -> float:
        return growth(self.sizes, self.rule.diverge_steps)

    @property
    def diverged(self) -> bool:
        return self.growth > self.rule.diverge_ratio

"""A transition: servoing from a given simulator state to one reference view, step by step
through the one control cycle of :mod:`framework.loop` (whatever the controller).

This is what the cost of a transition *is*: the training runs record it to label samples with
the iterations still needed, and the oracle estimator runs it to know a cost exactly. Both use
this one function, so the oracle's answer is by construction the iterations of actually running
that transition.

Convergence of a transition (section III-B): every feature error within 10% of its average
initial value. The training data fixes those thresholds (10% of each feature's mean initial
error over the training runs, :func:`framework.dataset.thresholds`) and hands them to every
transition, the oracle's included; without them a transition uses 10% of its own initial
errors. Either way, each component also counts as converged below the error that an offset of
the controller's arrival tolerance causes at that view, ``|L| @ tolerance``: SIFT noise lives
there.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from framework.criteria import CriteriaSettings, control_criteria
from framework.rig import Rig
from framework.types import ReferenceView


@dataclass(frozen=True)
class TransitionSettings:
    ratio: float = 0.1
    max_iterations: int = 80
    criteria: CriteriaSettings = field(default_factory=CriteriaSettings)
    #: fixed per-feature thresholds (the training data's); None: ``ratio`` of the run's own
    #: initial errors
    thresholds: tuple[float, ...] | None = None


@dataclass
class Trace:
    """Per control step of one transition: raw feature error f(I) (6), criteria c(I) (7), match
    count; ``converged_at`` is the first step meeting the convergence rule (``None``: never).
    A coasting step (a dropout, :mod:`framework.loop`) has NaN f(I) and c(I)."""

    target: str
    f: np.ndarray
    c: np.ndarray
    n: np.ndarray
    converged_at: int | None
    status: str

    @property
    def iterations(self) -> int | None:
        return self.converged_at


def noise_floor(rig: Rig, view: ReferenceView) -> np.ndarray:
    """Per-component feature error of a camera offset at the arrival tolerance."""
    return arrival_floor(rig.stop, rig.sim.working_distance, view)


def arrival_floor(stop: Any, working_distance: float, view: ReferenceView) -> np.ndarray:
    """:func:`noise_floor` from the stop rule's tolerances and the scene's working distance."""
    tol = np.array(
        [stop.tolerance_translation * working_distance] * 3
        + [np.radians(stop.tolerance_rotation_deg)] * 3
    )
    return np.abs(view.interaction) @ tol


def convergence_threshold(
    settings: TransitionSettings, first_error: np.ndarray, floor: np.ndarray
) -> np.ndarray:
    """Per-feature threshold of the convergence rule (section III-B): the training data's fixed
    thresholds, or ``ratio`` of the transition's own first error; never below ``floor``."""
    if settings.thresholds is None:
        return np.maximum(settings.ratio * np.abs(first_error), floor)
    return np.maximum(np.array(settings.thresholds), floor)


def converged(error: np.ndarray, threshold: np.ndarray) -> bool:
    """Whether every feature error is within its threshold."""
    return bool(np.all(np.abs(error) <= threshold))


def run_transition(
    rig: Rig,
    view: ReferenceView,
    start_state: Any,
    settings: TransitionSettings,
    disturbance: tuple[int, np.ndarray] | None = None,
) -> Trace:
    """Restore ``start_state`` and servo to ``view`` until the convergence rule holds.

    ``disturbance = (step, delta)`` moves the camera by the relative pose ``delta`` just before
    the image of ``step`` is taken (the label-noise probes of :mod:`framework.noise_ceiling`)."""
    sim, loop = rig.sim, rig.loop
    sim.restore_state(start_state)
    loop.begin()
    floor = noise_floor(rig, view)
    fs, cs, ns = [], [], []
    converged_at, status, threshold = None, "timeout", None
    for step in range(settings.max_iterations + 1):
        if disturbance is not None and step == disturbance[0]:
            sim.set_pose(sim.get_pose() @ disturbance[1])
        cycle = loop.observe(view)
        if cycle.lost:
            status = "lost"
            break
        if cycle.coasting:  # a dropout (framework.loop): a step without an observation
            fs.append(np.full(6, np.nan))
            cs.append(np.full(7, np.nan))
            ns.append(len(cycle.matched))
            loop.act(cycle)
            continue
        e = cycle.error
        fs.append(e)
        cs.append(control_criteria(cycle.matched, sim.intrinsics, settings.criteria))
        ns.append(len(cycle.matched))
        if threshold is None:
            threshold = convergence_threshold(settings, e, floor)
        if converged(e, threshold):
            converged_at, status = step, "converged"
            break
        loop.act(cycle)
    return Trace(
        view.id,
        np.array(fs).reshape(-1, 6),
        np.array(cs).reshape(-1, 7),
        np.array(ns, dtype=int),
        converged_at,
        status,
    )

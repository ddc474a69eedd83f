"""The time-to-convergence estimator interface (paper, section III).

An estimator predicts how many control cycles a transition to a reference view will take.
Batched: ``estimate(f, c)`` takes the raw feature errors f(I) (m, 6) and the control criteria
c(I) (m, 7) of m candidate transitions and returns an :class:`Estimate`: the iterations each
takes when it converges (the paper's network, trained on converged runs) and the probability
that it converges at all. Learned estimators use only those inputs; an estimator that needs the
transitions themselves (the oracle, which simulates them) also receives ``starts``: the
simulator state each transition starts from and its target view.

The paper's training runs all converge, so its network only ever says how long. Between views
two grid steps apart, or over the feature-poor ocean, transitions also fail (features are
lost); an estimate that only says how long would call such a transition cheap. The cost a
planner uses, :meth:`Estimator.predict`, is therefore the expected number of iterations when a
failed attempt wastes the iteration budget of the training runs and is then repeated:
``time + budget * (1 - success) / success`` (the mean number of failures before a success of a
geometric trial is ``(1 - p) / p``). A transition that surely fails costs ``inf``, and the
view graph has no edge there.

Learned estimators are built from :class:`TrainingData` (split by run) and read their inputs
through :func:`design_matrix`, so ``estimator.inputs=f`` or ``f+c`` means the same everywhere.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from framework.criteria import normalised_error
from framework.errors import ConfigError

INPUTS = ("f", "f+c")


@dataclass(frozen=True)
class Start:
    """Where a transition starts (an opaque simulator state) and the view it goes to."""

    state: Any
    target: str


@dataclass(frozen=True)
class Estimate:
    """Per transition: ``time``, the iterations to convergence if it converges, and
    ``success``, the probability that it converges within the budget; ``failure_cost``, the
    iterations a failed attempt wastes (the training runs' budget)."""

    time: np.ndarray
    success: np.ndarray
    failure_cost: float = 0.0

    @property
    def expected(self) -> np.ndarray:
        """Expected iterations when every failed attempt costs ``failure_cost`` and is
        repeated: ``time + failure_cost * (1 - success) / success`` (``inf`` where success
        is 0)."""
        time = np.asarray(self.time, dtype=float)
        p = np.asarray(self.success, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            waste = self.failure_cost * (1.0 - p) / np.maximum(p, 1e-300)
        return np.where(p > 0.0, time + waste, np.inf)


class EstimateError(RuntimeError):
    """An estimator plugin returned what no planner can use (its bug, not the user's input)."""


def checked(estimate: Estimate, n: int, estimator: object) -> Estimate:
    """``estimate`` of ``n`` transitions, or :class:`EstimateError` naming the estimator when
    a time is negative or NaN, a success is not a probability, the failure cost is negative
    or not finite, or a shape is not (n,): Dijkstra on such costs plans nonsense silently."""
    name = type(estimator).__name__
    time = np.asarray(estimate.time, dtype=float)
    success = np.asarray(estimate.success, dtype=float)
    problems = []
    if time.shape != (n,) or success.shape != (n,):
        problems.append(f"shapes {time.shape} and {success.shape} for {n} transitions")
    else:
        bad_time = int(np.sum(np.isnan(time) | (time < 0)))
        bad_success = int(np.sum(~((success >= 0) & (success <= 1))))  # NaN too
        if bad_time:
            problems.append(f"a negative or NaN time for {bad_time} of {n} transitions")
        if bad_success:
            problems.append(f"a success outside [0, 1] (or NaN) for {bad_success} of {n}")
    if not (np.isfinite(estimate.failure_cost) and estimate.failure_cost >= 0):
        problems.append(f"failure_cost {estimate.failure_cost}")
    if problems:
        raise EstimateError(
            f"estimator {name} returned {'; '.join(problems)}; allowed: times >= 0 (inf for "
            "none), successes in [0, 1], a finite failure_cost >= 0, one of each per transition"
        )
    return estimate


def check_inputs(inputs: str) -> str:
    if inputs not in INPUTS:
        raise ConfigError(f"estimator.inputs: '{inputs}'; allowed: {', '.join(INPUTS)}")
    return inputs


def design_matrix(f: np.ndarray, c: np.ndarray, ranges: np.ndarray, inputs: str) -> np.ndarray:
    """Model inputs: the normalised feature errors |f_i| / range_i (section III-A), followed by
    c(I) when ``inputs`` is ``f+c``."""
    fn = normalised_error(np.atleast_2d(f), ranges)
    if inputs == "f":
        return fn
    return np.hstack((fn, np.atleast_2d(c)))


class Estimator(ABC):
    """Base class of every estimator plugin."""

    inputs: str = "f+c"

    @abstractmethod
    def estimate(
        self, f: np.ndarray, c: np.ndarray, starts: Sequence[Start] | None = None
    ) -> Estimate:
        """Time to convergence and probability of convergence of each transition."""

    def shard_key(self) -> Any:
        """For an estimator that simulates transitions (slow: the view graph's edges can then
        be estimated in shards by the jobs of a multirun, :mod:`framework.shards`), every
        setting its estimate of a transition depends on beyond the rig and the views; ``None``
        (the default): its estimates are made where they are needed."""
        return None

    def predict(
        self, f: np.ndarray, c: np.ndarray, starts: Sequence[Start] | None = None
    ) -> np.ndarray:
        """The cost of each transition for planning, (m,): :attr:`Estimate.expected`."""
        return self.estimate(f, c, starts).expected

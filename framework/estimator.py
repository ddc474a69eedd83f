"""The time-to-convergence estimator interface (paper, section III).

An estimator predicts how many control cycles a transition to a reference view will take.
Batched: ``predict(f, c)`` takes the raw feature errors f(I) (m, 6) and the control criteria
c(I) (m, 7) of m candidate transitions and returns (m,) iterations. Learned estimators use only
those; an estimator that needs the transitions themselves (the oracle, which simulates them)
also receives ``starts``: the simulator state each transition starts from and its target view.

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
    def predict(
        self, f: np.ndarray, c: np.ndarray, starts: Sequence[Start] | None = None
    ) -> np.ndarray:
        """Predicted iterations of each transition, (m,)."""

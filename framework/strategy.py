"""The switching-strategy interface: which reference view the controller servos to."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from framework.types import Features, MatchedSet, ReferenceView


@dataclass
class Observation:
    """What a strategy sees after one control cycle.

    ``settled`` is the controller's convergence test to the current view (the error is at its
    tolerance); ``features`` are the current image's keypoints, so a strategy can match them
    against other reference views.
    """

    iteration: int
    current_view: str
    matched: MatchedSet
    error: np.ndarray
    settled: bool
    features: Features


class Strategy(ABC):
    """Base class of every strategy plugin. It only chooses views; it never moves the camera."""

    def views_needed(self, goal: str, grid: list[str]) -> list[str]:
        """The reference views this strategy may servo to; they are taught before the run.
        By default every view of the scene's grid."""
        return list(grid)

    @abstractmethod
    def start(self, goal: str, views: Mapping[str, ReferenceView]) -> str:
        """The first reference view to servo to."""

    @abstractmethod
    def select(self, observation: Observation) -> str:
        """The reference view for the next control cycle (the current one to stay)."""

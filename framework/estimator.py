"""The time-to-convergence estimator interface (paper, section III)."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


class Estimator(ABC):
    """Predicts the iterations a transition will take, batched.

    ``f`` is (m, 6): the feature errors f(I); ``c`` is (m, 7): the control criteria c(I)
    (eq. 5-9). Returns (m,) predicted iterations.
    """

    @abstractmethod
    def predict(self, f: np.ndarray, c: np.ndarray) -> np.ndarray: ...

"""``linear``: least squares on the same inputs as the network (the baseline of Table II)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from framework import hookimpl
from framework.dataset import TrainingData
from framework.estimator import Estimator, check_inputs, design_matrix


@dataclass
class LinearConfig:
    inputs: str = "f+c"


class LinearEstimator(Estimator):
    """Iterations as an affine function of the inputs, fitted by least squares."""

    def __init__(self, inputs: str, ranges: np.ndarray, coef: np.ndarray):
        self.inputs, self.ranges, self.coef = inputs, ranges, coef

    @classmethod
    def fit(cls, inputs: str, data: TrainingData) -> LinearEstimator:
        ranges = data.ranges
        X = design_matrix(data.train.f, data.train.c, ranges, inputs)
        A = np.hstack((X, np.ones((len(X), 1))))
        coef = np.linalg.lstsq(A, data.train.label.astype(float), rcond=None)[0]
        return cls(inputs, ranges, coef)

    def predict(self, f, c, starts=None) -> np.ndarray:
        X = design_matrix(f, c, self.ranges, self.inputs)
        return np.maximum(X @ self.coef[:-1] + self.coef[-1], 0.0)


def create(cfg: LinearConfig, training, **_: object) -> LinearEstimator:
    """Least squares on the normalised feature errors (and criteria): the linear baseline."""
    return LinearEstimator.fit(check_inputs(cfg.inputs), training())


@hookimpl
def register_estimators(register):
    register("linear", create, config=LinearConfig)

"""``linear``: least squares on the same inputs as the network (the baseline of Table II).

The time to convergence is an affine function of the inputs, fitted by least squares on the
converged training runs; whether a transition converges is a logistic regression on every
training run (maximum likelihood with scipy's L-BFGS), as the network's success model.
Both fits take a fraction of a second (0.16 s on the globe study's 800 runs), so the model is
fitted from the cached dataset in every run rather than stored like the network.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize
from scipy.special import expit, log_expit

from framework import hookimpl
from framework.dataset import TrainingData
from framework.errors import ConfigError
from framework.estimator import Estimate, Estimator, check_inputs, design_matrix


@dataclass
class LinearConfig:
    inputs: str = "f+c"
    #: L2 penalty of the logistic regression (on standardised inputs)
    l2: float = 1e-3

    def check(self) -> None:
        """Called by the registry when the config group is read."""
        check_inputs(self.inputs)
        if not (math.isfinite(self.l2) and self.l2 >= 0):
            raise ConfigError(f"estimator.l2: {self.l2}; allowed: a finite number >= 0")


def _with_bias(X: np.ndarray) -> np.ndarray:
    return np.hstack((X, np.ones((len(X), 1))))


def logistic_regression(X: np.ndarray, y: np.ndarray, l2: float) -> np.ndarray:
    """Coefficients (bias last) maximising the likelihood of ``y`` in {0, 1}."""
    A = _with_bias(X)
    sign = 2.0 * np.asarray(y, dtype=float) - 1.0

    def loss(w: np.ndarray) -> tuple[float, np.ndarray]:
        z = sign * (A @ w)
        value = -log_expit(z).mean() + 0.5 * l2 * (w[:-1] @ w[:-1])
        grad = -(A.T @ (sign * expit(-z))) / len(A)
        grad[:-1] += l2 * w[:-1]
        return value, grad

    return minimize(loss, np.zeros(A.shape[1]), jac=True, method="L-BFGS-B").x


class LinearEstimator(Estimator):
    """Iterations as an affine function of the inputs; success as a logistic one."""

    def __init__(self, inputs, ranges, coef, success_coef, x_mean, x_std, budget):
        self.inputs, self.ranges, self.coef, self.budget = inputs, ranges, coef, float(budget)
        self.success_coef, self.x_mean, self.x_std = success_coef, x_mean, x_std

    @classmethod
    def fit(cls, cfg: LinearConfig, data: TrainingData) -> LinearEstimator:
        ranges = data.ranges
        done = data.train.converged()
        X = design_matrix(done.f, done.c, ranges, cfg.inputs)
        coef = np.linalg.lstsq(_with_bias(X), done.label.astype(float), rcond=None)[0]
        Xa = design_matrix(data.train.f, data.train.c, ranges, cfg.inputs)
        x_mean, x_std = Xa.mean(axis=0), np.maximum(Xa.std(axis=0), 1e-9)
        success = logistic_regression((Xa - x_mean) / x_std, ~data.train.censored, cfg.l2)
        return cls(cfg.inputs, ranges, coef, success, x_mean, x_std, data.budget)

    def estimate(self, f, c, starts=None) -> Estimate:
        X = design_matrix(f, c, self.ranges, self.inputs)
        time = np.maximum(_with_bias(X) @ self.coef, 0.0)
        success = expit(_with_bias((X - self.x_mean) / self.x_std) @ self.success_coef)
        return Estimate(time, success, self.budget)


def create(cfg: LinearConfig, training, **_: object) -> LinearEstimator:
    """Least squares on the normalised feature errors (and criteria): the linear baseline."""
    cfg.check()
    return LinearEstimator.fit(cfg, training())


@hookimpl
def register_estimators(register):
    register("linear", create, config=LinearConfig)

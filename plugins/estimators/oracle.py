"""``oracle``: the true cost of a transition, by running it.

The simulator's state is saved, the start state restored, the transition servoed with the
run's own rig (same controller, extractor, matcher) until the convergence rule of
:mod:`framework.transition` holds, and the state put back. Exact and expensive: an upper bound
on what any learned estimator can do, and the reference that tests hold them against.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from framework import hookimpl
from framework.errors import ConfigError
from framework.estimator import Estimator
from framework.transition import TransitionSettings, run_transition


@dataclass
class OracleConfig:
    #: cost given to a transition that does not converge within the iteration budget
    failure_cost: float = 200.0


class OracleEstimator(Estimator):
    """Simulates each transition and counts its iterations."""

    inputs = "f+c"

    def __init__(self, cfg: OracleConfig, rig, views, transition: TransitionSettings):
        self.cfg, self.rig, self.views, self.transition = cfg, rig, views, transition

    def predict(self, f, c, starts=None) -> np.ndarray:
        if starts is None:
            raise ValueError("the oracle needs the start state and target of each transition")
        sim = self.rig.sim
        saved = sim.save_state()
        try:
            costs = []
            for start in starts:
                trace = run_transition(
                    self.rig, self.views[start.target], start.state, self.transition
                )
                costs.append(
                    self.cfg.failure_cost if trace.converged_at is None else trace.converged_at
                )
        finally:
            sim.restore_state(saved)
        return np.array(costs, dtype=float)


def create(cfg: OracleConfig, rig=None, views=None, transition=None, **_: object):
    """The true cost, by running each transition in the simulator (exact, slow)."""
    if rig is None or views is None:
        raise ConfigError("estimator 'oracle' needs a simulator: it cannot be trained offline")
    return OracleEstimator(cfg, rig, views, transition or TransitionSettings())


@hookimpl
def register_estimators(register):
    register("oracle", create, config=OracleConfig)

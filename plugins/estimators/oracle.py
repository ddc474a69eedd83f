"""``oracle``: the true cost of a transition, by running it.

The simulator's state is saved, the start state restored, the transition servoed with the
run's own rig (same controller, extractor, matcher) until the convergence rule of
:mod:`framework.transition` holds, and the state put back. A transition that converges has
success 1 and its iterations as time; one that does not (lost, or over the budget) success 0,
so its planning cost is ``inf``. Exact and expensive: an upper bound
on what any learned estimator can do, and the reference that tests hold them against.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np
from tqdm import tqdm

from framework import hookimpl
from framework.errors import ConfigError
from framework.estimator import Estimate, Estimator, check_inputs
from framework.transition import TransitionSettings, run_transition

#: batches of at least this many transitions show a progress bar
PROGRESS_FROM = 20


@dataclass
class OracleConfig:
    #: accepted (f or f+c) so that one sweep can set ``estimator.inputs`` for every
    #: estimator; the oracle's answer does not depend on it: it runs the transition
    inputs: str = "f+c"
    #: iteration budget of a simulated transition (0: the training runs' budget)
    max_iterations: int = 0

    def check(self) -> None:
        check_inputs(self.inputs)
        if self.max_iterations < 0:
            raise ConfigError(
                f"estimator.max_iterations: {self.max_iterations}; allowed: 0 (the training "
                "runs' budget) or a positive number of iterations"
            )


class OracleEstimator(Estimator):
    """Simulates each transition and counts its iterations."""

    def __init__(self, cfg: OracleConfig, rig, views, transition: TransitionSettings):
        if cfg.max_iterations > 0:
            transition = replace(transition, max_iterations=cfg.max_iterations)
        self.cfg, self.rig, self.views, self.transition = cfg, rig, views, transition
        self.inputs = cfg.inputs

    def shard_key(self) -> dict:
        """The transition rule it servoes by (its budget included): with the rig and the views,
        all an estimate depends on."""
        return {"estimator": "oracle", "transition": asdict(self.transition)}

    def estimate(self, f, c, starts=None) -> Estimate:
        if starts is None:
            raise ValueError("the oracle needs the start state and target of each transition")
        sim = self.rig.sim
        saved = sim.save_state()
        # a view graph's edges are hundreds of transitions (minutes): show their progress;
        # the few candidates of an online decision pass without a bar
        shown = tqdm(starts, desc="oracle transitions", disable=len(starts) < PROGRESS_FROM)
        try:
            traces = [
                run_transition(self.rig, self.views[s.target], s.state, self.transition)
                for s in shown
            ]
        finally:
            sim.restore_state(saved)
        time = [len(t.f) if t.converged_at is None else t.converged_at for t in traces]
        success = [t.converged_at is not None for t in traces]
        return Estimate(
            np.array(time, dtype=float),
            np.array(success, dtype=float),
            float(self.transition.max_iterations),
        )


def create(cfg: OracleConfig, rig=None, views=None, transition=None, **_: object):
    """The true cost, by running each transition in the simulator (exact, slow)."""
    cfg.check()
    if rig is None or views is None:
        raise ConfigError("estimator 'oracle' needs a simulator: it cannot be trained offline")
    return OracleEstimator(cfg, rig, views, transition or TransitionSettings())


@hookimpl
def register_estimators(register):
    register("oracle", create, config=OracleConfig, requires=("rig", "views", "transition"))

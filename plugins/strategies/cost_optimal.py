"""``cost_optimal``: the paper's online switching (section III-C.2).

Every ``every``-th control cycle the current image is matched against the reference views
around the current one in the view graph (at the start: around the view the start image shares
most features with); each view sharing at least n_min features is a
candidate, scored by the estimated cost of servoing to it plus its Dijkstra cost-to-go to the
goal, the latter weighted by the number of nodes on its path to the goal (so views nearer the
goal are more attractive and switching back is suppressed). A better view is taken only when it
wins ``confirmations`` (two) consecutive evaluations: the hysteresis that keeps the controller
out of a limit cycle around the switching point.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from framework import hookimpl
from framework.strategy import Candidate, Navigation, Observation, Strategy

log = logging.getLogger(__name__)


@dataclass
class CostOptimalConfig:
    every: int = 5
    confirmations: int = 2
    #: hops: cost-to-go weighted by the nodes to the goal (the paper); none: unweighted
    weighting: str = "hops"
    #: graph distance around the current view searched for candidates (0: every view)
    neighbourhood: int = 1


def score(nav: Navigation, cand: Candidate, weighting: str) -> float:
    """Estimated cost to the candidate + its (weighted) cost-to-go."""
    graph = nav.graph
    weight = max(graph.hops(cand.view), 1) if weighting == "hops" else 1
    return cand.cost + weight * graph.cost_to_go[cand.view]


class CostOptimalStrategy(Strategy):
    """Switch to the view with the lowest estimated total cost, confirmed twice."""

    def __init__(self, cfg: CostOptimalConfig):
        if cfg.weighting not in ("hops", "none"):
            raise ValueError("strategy.weighting must be 'hops' or 'none'")
        self.cfg = cfg
        self.diagnostics: dict[str, float] = {}

    def _best(self, features, views) -> tuple[str | None, float, int]:
        nav = self.nav
        scored = [
            (score(nav, c, self.cfg.weighting), c)
            for c in nav.candidates(features, views)
            if nav.graph.reachable(c.view)
        ]
        if not scored:
            return None, float("nan"), 0
        scored.sort(key=lambda sc: sc[0])
        log.debug(
            "candidates: %s",
            ", ".join(
                f"{c.view} (matches {c.matches}, cost {c.cost:.1f}, to go "
                f"{nav.graph.cost_to_go[c.view]:.1f} in {nav.graph.hops(c.view)}) = {sc:.1f}"
                for sc, c in scored[:6]
            ),
        )
        best_score, best = scored[0]
        return best.view, best_score, len(scored)

    def start(self, nav: Navigation) -> str:
        self.nav, self._pending, self._wins = nav, None, 0
        # Candidates around the view the start image shares most with, as during the run.
        area = nav.around(nav.locate(nav.start_features), self.cfg.neighbourhood)
        view, best_score, n = self._best(nav.start_features, area)
        if view is None:
            raise RuntimeError("no reference view shares enough features with the start image")
        self.diagnostics = {"estimated_cost": best_score, "candidates": n}
        return view

    def select(self, obs: Observation) -> str:
        if obs.iteration % self.cfg.every != 0:
            return obs.current_view
        area = self.nav.around(obs.current_view, self.cfg.neighbourhood)
        best, best_score, n = self._best(obs.features, area)
        self.diagnostics = {"estimated_cost": best_score, "candidates": n}
        if best is None or best == obs.current_view:
            self._pending, self._wins = None, 0
            return obs.current_view
        self._wins = self._wins + 1 if best == self._pending else 1
        self._pending = best
        if self._wins >= self.cfg.confirmations:
            self._pending, self._wins = None, 0
            return best
        return obs.current_view


def create(cfg: CostOptimalConfig, **_: object) -> CostOptimalStrategy:
    """Online switching to the view of least estimated total cost, with hysteresis."""
    return CostOptimalStrategy(cfg)


@hookimpl
def register_strategies(register):
    register("cost_optimal", create, config=CostOptimalConfig)

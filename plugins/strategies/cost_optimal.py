"""``cost_optimal``: the paper's online switching (section III-C.2).

Every ``every``-th control cycle the current image is matched against the reference views
around the current one in the view graph (at the start: around the view the start image shares
most features with); each view sharing at least ``min_matches`` features is a candidate, unless
the estimator gives the transition there less than ``navigation.min_success`` probability of
converging (:class:`framework.strategy.Navigation`). The config sets ``min_matches`` to the
view graph's floor (``graph.min_shared``, the paper's five), so an online switch needs what an
edge of the plan needs, in every scene; the estimator's success probability and its expected
cost (which counts the failures) decide the rest.

A candidate's score is the estimated cost of servoing to it plus its Dijkstra cost-to-go to
the goal, the latter weighted by the number of nodes on its path to the goal (so views nearer
the goal are more attractive and switching back is suppressed). The paper does not give the
weight's scale; by default (``weighting=relative``) it is the candidate's nodes to the goal
over the current view's, a discount for every node gained and a penalty for every node lost.
The literal product (``weighting=hops``: cost-to-go x nodes) makes one node gained worth a
whole cost-to-go, far more than any transition's estimated cost, so it jumps to any visible
view nearer the goal however poor its features (measured on the globe: two grid steps from the
pole, diverged). A better view is taken only when it wins ``confirmations`` (two) consecutive
evaluations: the hysteresis that keeps the controller out of a limit cycle around the
switching point. Once the camera has settled at a view that is not the goal, that view is no
candidate any more: its cost-to-go may run over an edge the current image no longer supports
(on the globe a two-step edge of exactly 15 shared features, 14 matches online), and staying
would then win every evaluation for ever.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from framework import hookimpl
from framework.errors import ConfigError
from framework.strategy import Candidate, Navigation, Observation, Strategy

log = logging.getLogger(__name__)


@dataclass
class CostOptimalConfig:
    every: int = 5
    confirmations: int = 2
    #: relative: cost-to-go x the candidate's nodes to the goal / the current view's;
    #: hops: cost-to-go x the candidate's nodes to the goal; none: unweighted
    weighting: str = "relative"
    #: graph distance around the current view searched for candidates (0: every view)
    neighbourhood: int = 1
    #: matches a view needs with the current image to be a candidate (the config sets it to
    #: the graph's edge threshold; n_min at the least, and 0 means n_min)
    min_matches: int = 0


WEIGHTINGS = ("relative", "hops", "none")


def score(nav: Navigation, cand: Candidate, weighting: str, current: str | None = None) -> float:
    """Estimated cost to the candidate + its cost-to-go, weighted by its nodes to the goal."""
    graph = nav.graph
    if weighting == "hops":
        weight = max(graph.hops(cand.view), 1)
    elif weighting == "relative" and current is not None and graph.reachable(current):
        weight = max(graph.hops(cand.view), 1) / max(graph.hops(current), 1)
    else:
        weight = 1.0
    return cand.cost + weight * graph.cost_to_go[cand.view]


class CostOptimalStrategy(Strategy):
    """Switch to the view with the lowest estimated total cost, confirmed twice."""

    def __init__(self, cfg: CostOptimalConfig):
        if cfg.weighting not in WEIGHTINGS:
            raise ConfigError(
                f"strategy.weighting: '{cfg.weighting}'; allowed: {', '.join(WEIGHTINGS)}"
            )
        self.cfg = cfg
        self.diagnostics: dict[str, float] = {}

    def _best(
        self, features, views, current=None, leave: bool = False
    ) -> tuple[str | None, float, int]:
        nav = self.nav
        scored = [
            (score(nav, c, self.cfg.weighting, current), c)
            for c in nav.candidates(features, views, self.cfg.min_matches, current)
            if nav.graph.reachable(c.view)
            and np.isfinite(c.cost)
            and not (leave and c.view == current)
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
        here = nav.locate(nav.start_features)
        area = nav.around(here, self.cfg.neighbourhood)
        view, best_score, n = self._best(nav.start_features, area, here)
        if view is None:
            raise nav.no_start_view(self.cfg.min_matches)
        self.diagnostics = {"estimated_cost": best_score, "candidates": n}
        return view

    def recovered(self, view: str) -> None:
        self._pending, self._wins = None, 0  # a confirmation counts from the new view on

    def select(self, obs: Observation) -> str:
        if obs.iteration % self.cfg.every != 0 or obs.current_view == self.nav.goal:
            # once servoing to the goal, stay: its cost-to-go is zero, and any other view
            # would add a route back (estimates of a settled camera's small errors are noise)
            return obs.current_view
        area = self.nav.around(obs.current_view, self.cfg.neighbourhood)
        # Settled at a view that is not the goal: staying can only be best while its planned
        # next view is out of sight (its cost-to-go runs over an edge whose matches are now
        # just below min_matches), and then it is best forever. Move on to the best view in
        # sight, as static would to its next planned one.
        best, best_score, n = self._best(obs.features, area, obs.current_view, obs.settled)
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

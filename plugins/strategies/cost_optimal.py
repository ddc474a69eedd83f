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
switching point.

A switch must also make progress (beyond the paper): the candidate's cost-to-go must be less
than the current view's. The hop weighting only makes going back dearer, and the online
estimate of the transition just begun (the camera still near the view it left, few matches with
the new one) can exceed the edge the plan costed it at by more than that: on the globe the
strategy went back, and forth, every ten cycles (lat-60_lon+000 <-> lat-60_lon-060). With the
cost-to-go falling at every switch no such cycle exists; a recovery (which re-plans) is the
only way back.

Once the transition to a view that is not the goal has converged by the rule its cost counts
to (:attr:`Observation.reached`: every feature error within 10% of the training runs' mean
initial error, section III-B), or the camera has settled there, the strategy moves on in that
very cycle, without waiting for the next evaluation or a confirmation: there is no switching
point to hesitate around, only the choice of the next view. Converging further gains nothing
any cost tells (an edge's cost counts from the view to that rule), and it is the time the
paper's static scheme "wastes in phases at which the feature error is already low but not
yet fully converged" (section IV): the optimal scheme "switches for substantially larger
residual errors". With ``move_on=settled`` it waits for the camera to settle.

The view it leaves is no candidate any more, and the plan's next view from it is one even when
the online estimate filters it out: the current image is then the view's own, whose edge the
teach-in estimated (online a five-match edge to the goal passed ``min_success`` one evaluation
and failed it the next, and without this the settled camera went back the way it came, then
forth again: a limit cycle of 700 cycles on a globe pair). Only views the image shares
``min_matches`` features with qualify; a transition that then fails is the recovery's
(:mod:`framework.recovery`). Where no view ahead qualifies (a dead end) the best of the rest is
taken; a dead end that leads nowhere is the recovery's stall rule's.

A settled view whose plan's next view it shares too few features with (a five-shared edge
two grid steps long, say, which the online match of a camera a little off the view misses)
would be such a dead end, and the best of the rest is a view further from the goal: from there
the progress rule let the camera back to the settled view, and it settled, and left again, a
limit cycle of 1099 cycles on a pair of the relief-map globe. So that edge, which cannot start
from where the camera is, leaves the run's graph (as a failed transition does) and the plan is
made anew before any dead end is declared.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from framework import hookimpl
from framework.errors import ConfigError, check_range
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
    #: a view short of the goal is left once its transition has "reached" (converged by the
    #: rule the costs count to), or only once the camera has "settled" there
    move_on: str = "reached"
    #: a switch must lower the cost-to-go (false: the paper's hop weighting alone)
    progress: bool = True

    def check(self) -> None:
        check_range("strategy.every", self.every, 1)
        check_range("strategy.confirmations", self.confirmations, 0)
        check_range("strategy.neighbourhood", self.neighbourhood, 0)
        check_range("strategy.min_matches", self.min_matches, 0)
        if self.weighting not in WEIGHTINGS:
            raise ConfigError(
                f"strategy.weighting: '{self.weighting}'; allowed: {', '.join(WEIGHTINGS)}"
            )
        if self.move_on not in MOVE_ON:
            raise ConfigError(f"strategy.move_on: '{self.move_on}'; allowed: {', '.join(MOVE_ON)}")


WEIGHTINGS = ("relative", "hops", "none")
MOVE_ON = ("reached", "settled")
#: a settled view's plan is made anew at most this many times in one cycle (:meth:`_onward`)
REPLANS = 8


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
        cfg.check()
        self.cfg = cfg
        self.diagnostics: dict[str, float] = {}

    def _best(
        self, features, views, current=None, leave: bool = False
    ) -> tuple[str | None, float, int]:
        nav = self.nav
        graph = nav.graph
        if current is not None and graph.reachable(current) and self.cfg.progress and not leave:
            # only the current view and views nearer the goal can win (below): the others
            # need not be matched and estimated at all
            views = [v for v in views if v == current or _nearer(graph, v, current)]
        found = nav.candidates(features, views, self.cfg.min_matches, current)
        if current is not None and graph.reachable(current):
            if leave:  # settled: the current view is no candidate, the plan's next one is
                found = self._onward(features, current, found)
            else:
                found = [*self._ahead(found, current), *(c for c in found if c.view == current)]
        scored = [
            (score(nav, c, self.cfg.weighting, current), c)
            for c in found
            if nav.graph.reachable(c.view) and np.isfinite(c.cost)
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

    def _ahead(self, found: list[Candidate], current: str) -> list[Candidate]:
        """The candidates a switch from ``current`` may go to: views on a path to the goal,
        and with ``progress`` (a switch makes progress) only those with less cost-to-go."""
        graph = self.nav.graph
        ahead = [c for c in found if c.view != current and graph.reachable(c.view)]
        if self.cfg.progress:
            ahead = [c for c in ahead if _nearer(graph, c.view, current)]
        return ahead

    def _onward(self, features, current: str, found: list[Candidate]) -> list[Candidate]:
        """Settled at ``current``: the candidates nearer the goal, and the plan's next view.
        Where none qualifies because the plan's next view shares fewer than ``min_matches``
        features with the image (the view's own, nearly), that edge cannot start: it leaves
        the run's graph (:meth:`Navigation.fail`) and the plan is made anew, until a view is
        ahead; where it is the only way to the goal from here, the best of the rest."""
        graph = self.nav.graph
        for _ in range(REPLANS):
            if not graph.reachable(current) or graph.hops(current) < 1:
                break
            ahead = [c for c in self._ahead(found, current) if np.isfinite(c.cost)]
            ahead += self._planned(features, current, ahead)
            after = graph.path(current)[1]
            if ahead or not graph.reachable_without(current, after):
                return ahead or [c for c in found if c.view != current]
            self.nav.fail(current, after)
        return [c for c in found if c.view != current]

    def _planned(self, features, current: str, found: list[Candidate]) -> list[Candidate]:
        """The plan's next view from ``current``, costed by its edge, when the online
        estimate left it out (or found it would not converge) but the image shares
        ``min_matches`` features with it."""
        graph, nav = self.nav.graph, self.nav
        if not graph.reachable(current) or graph.hops(current) < 1:
            return []
        after = graph.path(current)[1]
        if any(c.view == after for c in found) or (current, after) in nav.failed:
            return []
        matches = len(nav.match(features, after))
        if matches < nav.least_matches(self.cfg.min_matches):
            return []
        return [Candidate(after, matches, graph.edge_cost(current, after))]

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
        at_goal = obs.current_view == self.nav.goal
        # once servoing to the goal, stay: its cost-to-go is zero, and any other view would
        # add a route back (estimates of a settled camera's small errors are noise)
        arrived = obs.settled or (obs.reached and self.cfg.move_on == "reached")
        leave = arrived and not at_goal
        if at_goal or (obs.iteration % self.cfg.every != 0 and not leave):
            return obs.current_view
        area = self.nav.around(obs.current_view, self.cfg.neighbourhood)
        best, best_score, n = self._best(obs.features, area, obs.current_view, leave)
        self.diagnostics = {"estimated_cost": best_score, "candidates": n}
        if best is None or best == obs.current_view:
            self._pending, self._wins = None, 0
            return obs.current_view
        self._wins = self._wins + 1 if best == self._pending else 1
        self._pending = best
        if leave or self._wins >= self.cfg.confirmations:
            self._pending, self._wins = None, 0
            return best
        return obs.current_view


def _nearer(graph, view: str, current: str) -> bool:
    """Whether ``view`` is reachable with less cost-to-go than ``current``."""
    return graph.reachable(view) and graph.cost_to_go[view] < graph.cost_to_go[current]


def create(cfg: CostOptimalConfig, **_: object) -> CostOptimalStrategy:
    """Online switching to the view of least estimated total cost, with hysteresis."""
    return CostOptimalStrategy(cfg)


@hookimpl
def register_strategies(register):
    register("cost_optimal", create, config=CostOptimalConfig)

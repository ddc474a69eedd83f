"""``distance``: switch to the view nearest the goal pose once it is seen (section IV).

Knows what the image-based strategies do not: the poses of the reference views. Every
``every``-th cycle, among the views around the current one that share at least ``min_matches``
features with the current image ("once the minimal number of visual features is perceived"),
it takes the one whose camera position is nearest the goal's, if that is nearer than the
current view. It ignores the quality of the matched features: an upper bound on speed where
features are plentiful, and not robust where they are not.

The distance to the goal is, by default (``metric: path``), the task-space length of the
shortest route to the goal through the view graph: the camera positions of neighbouring
reference views are known, so is the length of every route through them. ``metric: straight``
takes the straight line to the goal pose instead; it walks into dead ends. On the semi-cylinder
it went down to the bottom row inside the feature-poor stretch (r5_c03), whose only neighbours
are the views above it, and stayed there for the whole run.

The minimal number is 15 in ``conf/strategy/distance.yaml``, above the view graph's floor of
five (the paper's n_min): the strategy weighs no cost, so with five it jumps to any view five
features reach. Pole to pole on the globe it then went from view to view that five matches
reached and lost each within a few cycles, until its recoveries were spent; on the
semi-cylinder it went three rows down into the feature-poor ground (r2_c01 -> r5_c02).

A start whose image shares ``min_matches`` features with no view (on the second panorama's
top row, sky above a strip of scenery: the run was lost before it began) takes the view nearest
the goal among those it shares the floor with, as a settled camera does (below).

Once the camera has settled at a view short of the goal (beyond the paper, which does not say),
no later cycle can show it more: there the paper's minimal number (n_min, the view graph's
floor) decides, and the view nearest the goal among those the image shares that many features
with is taken. On the globe a camera settled one grid step from a goal over the ocean, which
its image shared 5 to 14 features with, stayed until the stall rule fired, again and again
(4 timeouts in 70 random pairs of two globes).
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np

from framework import hookimpl
from framework.errors import ConfigError, check_range
from framework.strategy import Navigation, Observation, Strategy

METRICS = ("path", "straight")


@dataclass
class DistanceConfig:
    every: int = 5
    #: graph distance around the current view searched for candidates (0: every view)
    neighbourhood: int = 1
    #: matches a view needs with the current image to be a candidate (n_min at the least, and
    #: 0 means n_min; the config sets 15)
    min_matches: int = 0
    #: distance to the goal: ``path`` through the view graph, or the ``straight`` line
    metric: str = "path"

    def check(self) -> None:
        check_range("strategy.every", self.every, 1)
        check_range("strategy.neighbourhood", self.neighbourhood, 0)
        check_range("strategy.min_matches", self.min_matches, 0)


class DistanceStrategy(Strategy):
    """Greedy in task space: the visible view nearest the goal pose."""

    def __init__(self, cfg: DistanceConfig):
        if cfg.metric not in METRICS:
            raise ConfigError(f"strategy.metric: '{cfg.metric}'; allowed: {', '.join(METRICS)}")
        self.cfg = cfg
        self.diagnostics: dict[str, float] = {}
        self._to_goal: dict[str, float] = {}

    def _position(self, view: str) -> np.ndarray:
        return self.nav.views[view].pose[:3, 3]

    def _route_lengths(self, nav: Navigation) -> dict[str, float]:
        """Task-space length of the shortest route from every view to the goal, over the
        view graph's edges (Dijkstra on the reversed graph, edges as long as the distance
        between the two views' camera positions)."""
        g = nav.graph.g

        def length(a: str, b: str, _: dict) -> float:
            return float(np.linalg.norm(self._position(a) - self._position(b)))

        return nx.single_source_dijkstra_path_length(g.reverse(copy=False), nav.goal, weight=length)

    def _distance(self, view: str) -> float:
        if self.cfg.metric == "path":
            return float(self._to_goal.get(view, np.inf))
        return float(np.linalg.norm(self._position(view) - self._position(self.nav.goal)))

    def _nearest(
        self, features, views, current: str | None = None, min_matches: int | None = None
    ) -> str | None:
        nav = self.nav
        least = self.cfg.min_matches if min_matches is None else min_matches
        seen = [c.view for c in nav.candidates(features, views, least, current)]
        # min() keeps the first of equally near views: the grid order, not feature quality
        seen = [v for v in seen if np.isfinite(self._distance(v))]
        return min(seen, key=self._distance) if seen else None

    def start(self, nav: Navigation) -> str:
        self.nav = nav
        if self.cfg.metric == "path":
            self._to_goal = self._route_lengths(nav)
        area = nav.around(nav.locate(nav.start_features), self.cfg.neighbourhood)
        view = self._nearest(nav.start_features, area)
        if view is None:  # no view shows min_matches: as when settled, the graph's floor
            view = self._nearest(nav.start_features, area, min_matches=0)
        if view is None:
            raise nav.no_start_view()
        self.diagnostics = {"goal_distance": self._distance(view)}
        return view

    def recovered(self, view: str) -> None:
        if self.cfg.metric == "path":  # the graph has lost the failed edge
            self._to_goal = self._route_lengths(self.nav)

    def _nearer(self, view: str | None, current: str) -> bool:
        return view is not None and self._distance(view) < self._distance(current) - 1e-9

    def select(self, obs: Observation) -> str:
        current = obs.current_view
        # settled short of the goal: nothing is left to wait for (as cost_optimal's leaving)
        settled = obs.settled and current != self.nav.goal
        if obs.iteration % self.cfg.every != 0 and not settled:
            return current
        area = self.nav.around(current, self.cfg.neighbourhood)
        best = self._nearest(obs.features, area, current)
        if settled and not self._nearer(best, current):
            # No view nearer the goal shows min_matches features: at a view's own pose the
            # graph's edges are what it shares, so the paper's minimal number (n_min) decides.
            best = self._nearest(obs.features, area, current, min_matches=0)
        if self._nearer(best, current):
            self.diagnostics = {"goal_distance": self._distance(best)}
            return best
        return current


def create(cfg: DistanceConfig, **_: object) -> DistanceStrategy:
    """Switch to the visible view nearest the goal pose (knows the views' poses)."""
    return DistanceStrategy(cfg)


@hookimpl
def register_strategies(register):
    register("distance", create, config=DistanceConfig)

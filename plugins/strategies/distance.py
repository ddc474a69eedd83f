"""``distance``: switch to the view nearest the goal pose once it is seen (section IV).

Knows what the image-based strategies do not: the poses of the reference views. Every
``every``-th cycle, among the views around the current one that share at least n_min features
with the current image, it takes the one whose camera position is nearest the goal's, if that
is nearer than the current view. It ignores the number and quality of the matched features:
an upper bound on speed where features are plentiful, and not robust where they are not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from framework import hookimpl
from framework.strategy import Navigation, Observation, Strategy


@dataclass
class DistanceConfig:
    every: int = 5
    #: graph distance around the current view searched for candidates (0: every view)
    neighbourhood: int = 1


class DistanceStrategy(Strategy):
    """Greedy in task space: the visible view nearest the goal pose."""

    def __init__(self, cfg: DistanceConfig):
        self.cfg = cfg
        self.diagnostics: dict[str, float] = {}

    def _distance(self, view: str) -> float:
        goal = self.nav.views[self.nav.goal].pose[:3, 3]
        return float(np.linalg.norm(self.nav.views[view].pose[:3, 3] - goal))

    def _nearest(self, features, views) -> str | None:
        seen = [c.view for c in self.nav.candidates(features, views)]
        # min() keeps the first of equally near views: the grid order, not feature quality
        return min(seen, key=self._distance) if seen else None

    def start(self, nav: Navigation) -> str:
        self.nav = nav
        area = nav.around(nav.locate(nav.start_features), self.cfg.neighbourhood)
        view = self._nearest(nav.start_features, area)
        if view is None:
            raise RuntimeError("no reference view shares enough features with the start image")
        self.diagnostics = {"goal_distance": self._distance(view)}
        return view

    def select(self, obs: Observation) -> str:
        if obs.iteration % self.cfg.every != 0:
            return obs.current_view
        area = self.nav.around(obs.current_view, self.cfg.neighbourhood)
        best = self._nearest(obs.features, area)
        if best is not None and self._distance(best) < self._distance(obs.current_view) - 1e-9:
            self.diagnostics = {"goal_distance": self._distance(best)}
            return best
        return obs.current_view


def create(cfg: DistanceConfig, **_: object) -> DistanceStrategy:
    """Switch to the visible view nearest the goal pose (knows the views' poses)."""
    return DistanceStrategy(cfg)


@hookimpl
def register_strategies(register):
    register("distance", create, config=DistanceConfig)

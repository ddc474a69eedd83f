"""``static``: follow the initial Dijkstra path, switching on convergence (section IV).

At the start the current image is matched against the views around the one it shares most
features with; the view with the lowest
estimated cost plus cost-to-go begins the path, which is then the graph's cheapest path to the
goal, fixed for the whole run. The strategy moves to the next view of the path only once the
controller has converged to the current one. Robust, never opportunistic: it wastes iterations
while the error is already small but not yet converged.
"""

from __future__ import annotations

from framework import hookimpl
from framework.strategy import Navigation, Observation, Strategy


class StaticStrategy(Strategy):
    """The initially planned path, one view after another, each to convergence."""

    def __init__(self) -> None:
        self.diagnostics: dict[str, float] = {}
        self.path: list[str] = []

    def start(self, nav: Navigation) -> str:
        self.nav = nav
        graph = nav.graph
        area = nav.around(nav.locate(nav.start_features), 1)
        found = [c for c in nav.candidates(nav.start_features, area) if graph.reachable(c.view)]
        if not found:
            raise RuntimeError("no reference view on a path to the goal shares enough features")
        first = min(found, key=lambda c: c.cost + graph.cost_to_go[c.view])
        self.path = graph.path(first.view)
        self.diagnostics = {"planned_cost": first.cost + graph.cost_to_go[first.view]}
        return self.path[0]

    def recovered(self, view: str) -> None:
        """A new fixed path: the graph's cheapest from the view the run went back to (the
        failed edge removed)."""
        graph = self.nav.graph
        self.path = graph.path(view) if graph.reachable(view) else [view]

    def select(self, obs: Observation) -> str:
        if obs.settled and obs.current_view in self.path:
            i = self.path.index(obs.current_view)
            if i + 1 < len(self.path):
                return self.path[i + 1]
        return obs.current_view


def create(cfg: None, **_: object) -> StaticStrategy:
    """Follow the initial Dijkstra path, switching on convergence to each view."""
    return StaticStrategy()


@hookimpl
def register_strategies(register):
    register("static", create)

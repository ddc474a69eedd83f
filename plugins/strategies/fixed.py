"""``fixed``: servo straight to the goal view, never switching (classic single-view IBVS)."""

from __future__ import annotations

from framework import hookimpl
from framework.strategy import Navigation, Observation, Strategy


class FixedStrategy(Strategy):
    """One reference view for the whole run: the goal. The baseline that large-view servoing
    improves on; it only works where the goal's features are visible from the start."""

    needs_graph = False

    def __init__(self) -> None:
        self.diagnostics: dict[str, float] = {}

    def views_needed(self, goal, grid):
        return [goal]

    def start(self, nav: Navigation) -> str:
        self._goal = nav.goal
        return nav.goal

    def select(self, observation: Observation) -> str:
        return self._goal


def create(cfg: None, **_: object) -> FixedStrategy:
    """Servo straight to the goal view, no switching."""
    return FixedStrategy()


@hookimpl
def register_strategies(register):
    register("fixed", create)

"""A strategy with a bug (it raises on its first decision): a sweep must survive it."""

from __future__ import annotations

from framework import hookimpl
from framework.strategy import Observation, Strategy


class BuggyStrategy(Strategy):
    needs_graph = False

    def __init__(self, cfg=None):
        self.cfg = cfg

    def views_needed(self, goal, grid):
        return [goal]

    def start(self, nav):
        return nav.goal

    def select(self, observation: Observation) -> str:
        raise ZeroDivisionError("a bug in a strategy")


@hookimpl
def register_strategies(register):
    register("buggy", BuggyStrategy)

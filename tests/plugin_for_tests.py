"""A plugin as a user would write one, living in a test module (not installed, not packaged):
a strategy and a lifecycle listener. Selected through the ``plugins`` config key."""

from __future__ import annotations

from dataclasses import dataclass

from framework import hookimpl
from framework.strategy import Observation, Strategy

EVENTS: list[str] = []


@dataclass
class PatientConfig:
    #: a setting of its own, to show that plugin settings arrive validated
    note: str = "hello"


class PatientStrategy(Strategy):
    """Servo to the goal, remembering every observation it was shown."""

    def __init__(self, cfg: PatientConfig):
        self.cfg = cfg
        self.seen: list[int] = []

    def views_needed(self, goal, grid):
        return [goal]

    needs_graph = False

    def start(self, nav):
        EVENTS.append(f"start:{nav.goal}:{self.cfg.note}")
        return nav.goal

    def select(self, observation: Observation) -> str:
        self.seen.append(observation.iteration)
        EVENTS.append(f"select:{observation.iteration}")
        return observation.current_view


@hookimpl
def register_strategies(register):
    register("patient", PatientStrategy, config=PatientConfig)


@hookimpl
def on_run_start(run):
    EVENTS.append("run_start")


@hookimpl
def on_step(run, step):
    EVENTS.append(f"step:{step.iteration}")


@hookimpl
def on_run_end(run, result):
    EVENTS.append(f"run_end:{result['status']}")

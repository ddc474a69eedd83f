"""A controller as a user would write one, living in a test module (not installed, not
packaged): classic point-feature IBVS with every depth set to the working distance (the
textbook constant-depth approximation). Selected with ``plugins=[controller_for_tests]`` and
its YAML (``tests/conf/controller/flat_ibvs.yaml``) on Hydra's search path."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from framework import hookimpl
from framework.controller import Command, Controller, saturate, solve_in_subspace
from plugins.controllers.epipolar import point_interaction

CALLS: list[str] = []


@dataclass
class FlatConfig:
    gain: float = 0.3
    max_translation: float = 0.05


class FlatIBVS(Controller):
    def __init__(self, cfg: FlatConfig, working_distance: float):
        self.cfg, self.wd = cfg, working_distance

    def reset(self) -> None:
        CALLS.append("reset")

    def command(self, matched, error, view, basis):
        CALLS.append("command")
        L = point_interaction(matched.ref_positions, np.full(len(matched), self.wd))
        e = (matched.positions - matched.ref_positions).ravel()
        offset = solve_in_subspace(L, e, basis, normalise_rows=False)
        twist = saturate(-self.cfg.gain * offset, self.cfg.max_translation * self.wd, 0.07)
        return Command(twist, offset, True, "flat")


@hookimpl
def register_controllers(register):
    register(
        "flat_ibvs",
        lambda cfg, working_distance, **_: FlatIBVS(cfg, working_distance),
        config=FlatConfig,
        description="point IBVS with constant depth",
    )

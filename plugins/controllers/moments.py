"""``moments``: the paper's control law on the decoupled moments (section II).

``v = -lambda L^+ e``, with ``e`` the feature error f(I) of eq. 1-3 and ``L`` the 6x6
interaction matrix of the moments estimated at the reference view at teach-in
(:mod:`framework.interaction`), restricted to the motions the camera can make and saturated by
one common factor. ``interaction: diagonal`` keeps only L's diagonal (for comparison: the
moments are not decoupled enough for it to reach the tolerance).

Arrival is the first-order camera offset the error implies, ``L^+ e``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from framework import hookimpl
from framework.controller import Command, Controller, check_gain, saturate, solve_in_subspace
from framework.errors import ConfigError, check_range
from framework.types import MatchedSet, ReferenceView

INTERACTIONS = ("full", "diagonal")


@dataclass
class MomentsConfig:
    """The moments law; lengths are fractions of the working distance."""

    gain: float = 0.3
    #: full: the estimated 6x6 interaction matrix; diagonal: only its diagonal (comparison)
    interaction: str = "full"
    #: twist saturation per control period (one common factor)
    max_translation: float = 0.05
    max_rotation_deg: float = 4.0
    #: fewer achievable motions than moments (an arm): weigh each moment's residual by the
    #: inverse norm of its row of L (framework.controller.solve_in_subspace)
    normalise_rows: bool = True

    def check(self) -> None:
        if self.interaction not in INTERACTIONS:
            raise ConfigError(
                f"controller.interaction: '{self.interaction}'; allowed: {', '.join(INTERACTIONS)}"
            )
        for name in ("gain", "max_translation", "max_rotation_deg"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"controller.{name}: {value:g}; allowed: a finite number > 0")
        check_range("controller.max_rotation_deg", self.max_rotation_deg, 0, 180, low_open=True)
        check_gain(self.gain)


class MomentsController(Controller):
    """``v = -lambda B (L B)^+ e`` in the achievable motions ``B`` (6 x k); with all six the
    plain ``-lambda L^+ e``."""

    def __init__(self, cfg: MomentsConfig, working_distance: float):
        self.cfg = cfg
        self._max_v = cfg.max_translation * working_distance
        self._max_w = np.radians(cfg.max_rotation_deg)

    def offset(self, L: np.ndarray, error: np.ndarray, basis: np.ndarray) -> np.ndarray:
        """First-order estimate of the camera displacement from the reference view,
        ``B (L B)^+ e`` (m, rad), row-normalised when fewer motions than moments can be made
        (f_z, a mean SIFT scale, moves about a hundredth as much as the centroid: unweighted,
        the fit would spend its residual for free and, on the semi-cylinder, back the camera
        away from the wall to fit f_x instead of orbiting)."""
        if self.cfg.interaction == "diagonal":
            L = np.diag(np.diag(L))
        return solve_in_subspace(L, error, basis, self.cfg.normalise_rows)

    def command(
        self, matched: MatchedSet, error: np.ndarray, view: ReferenceView, basis: np.ndarray
    ) -> Command:
        offset = self.offset(view.interaction, error, basis)
        twist = saturate(-self.cfg.gain * offset, self._max_v, self._max_w)
        return Command(twist, offset, True, "moments")


def create(cfg: MomentsConfig, working_distance: float = 1.0, **_: object) -> MomentsController:
    """The paper's law: v = -lambda L^+ f(I) on the decoupled moments (eq. 1-3)."""
    return MomentsController(cfg, working_distance)


@hookimpl
def register_controllers(register):
    register("moments", create, config=MomentsConfig)

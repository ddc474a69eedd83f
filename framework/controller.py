"""The controller interface: from the features matched at a reference view to a camera twist.

A controller is a plugin (``register_controllers``, config group ``controller``). Every servo
loop of the framework (navigation runs, training transitions, the oracle, the noise ceiling,
the edge study) calls it through one control cycle (:mod:`framework.loop`), so a controller
acts everywhere at once. Each cycle it gets the matched set, the moments' feature error f(I)
(eq. 1-3, which the estimators read whatever the controller), the reference view (its
interaction matrix of the moments, its keypoints' depths) and the camera motions that can be
made now (a robot arm: its Jacobian's columns); it returns a :class:`Command`.

A controller may keep state over a transition (a latched phase, say): :meth:`Controller.reset`
is called whenever the target view changes or a transition starts from a restored state.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from framework.types import MatchedSet, ReferenceView


@dataclass
class Command:
    """What a controller decided in one cycle.

    ``twist`` is the saturated camera twist for the period (camera frame). ``offset`` is the
    controller's estimate of the camera's displacement from the reference view (m, rad): the
    stop rule's arrival and divergence tests measure it (:mod:`framework.stop`), so each
    controller says what arrival means in its own error. ``arrivable`` is false in a cycle
    whose law cannot tell an arrival (e.g. a far-from-the-view phase). ``phase`` names the
    law used, for recordings."""

    twist: np.ndarray
    offset: np.ndarray
    arrivable: bool = True
    phase: str = ""


class CommandError(RuntimeError):
    """A controller plugin returned a command the loop cannot apply (its bug, not the user's)."""


def checked_command(command: object, controller: object) -> Command:
    """``command``, or :class:`CommandError` naming the controller when it is no
    :class:`Command`, or its twist or offset is not 6 finite numbers: applied, it would move
    the camera by NaN or fail deep inside the simulator."""
    name = type(controller).__name__
    if not isinstance(command, Command):
        raise CommandError(
            f"controller {name} returned {type(command).__name__}; allowed: a Command"
        )
    for field in ("twist", "offset"):
        value = np.asarray(getattr(command, field), dtype=float)
        finite = bool(np.all(np.isfinite(value)))
        if value.shape != (6,) or not finite:
            raise CommandError(
                f"controller {name} returned {'an' if field == 'offset' else 'a'} {field} of "
                f"shape {value.shape}{'' if finite else ' with NaN or inf'}; allowed: 6 "
                "finite numbers (vx, vy, vz, wx, wy, wz)"
            )
    return command


class Controller(ABC):
    """Base class of every controller plugin. Factories receive ``working_distance`` (m) and
    ``intrinsics`` (:class:`framework.types.Intrinsics`)."""

    def reset(self) -> None:  # noqa: B027 (optional: a stateless law has nothing to reset)
        """A new transition begins: forget any state kept about the previous one."""

    @abstractmethod
    def command(
        self, matched: MatchedSet, error: np.ndarray, view: ReferenceView, basis: np.ndarray
    ) -> Command:
        """The command for this cycle. ``matched`` has at least three matches; ``error`` is
        f(I) of ``matched``; ``basis`` (6 x k) holds the camera twists that can be made now,
        as columns (the identity for a free camera): the twist must be a combination of
        them."""


def solve_in_subspace(
    A: np.ndarray, b: np.ndarray, basis: np.ndarray, normalise_rows: bool = True
) -> np.ndarray:
    """The achievable twist ``B a`` whose first-order effect ``A B a`` best matches ``b``.

    ``A`` (m x 6) maps a camera twist to the change of some measured quantities, ``b`` (m) is
    the change wanted, ``B`` (6 x k) the achievable twists. With ``k`` >= the rank the system
    needs this is the exact solution ``B (A B)^+ b``. With fewer achievable motions it is a
    least-squares fit, and the rows may come in different units (a moment of SIFT scales moves
    about a hundredth as much as the centroid for the same motion): with ``normalise_rows``
    each row of ``A`` and ``b`` is divided by the norm of that row of ``A``, the quantity's
    change per unit of motion, ``B (W A B)^+ W b``, so every row counts alike. With as many
    motions as rows the fit is exact and ``W`` changes nothing; it is then left out."""
    B = np.asarray(basis, dtype=float)
    if not normalise_rows or B.shape[1] >= A.shape[0]:
        return B @ (np.linalg.pinv(A @ B) @ b)
    w = 1.0 / np.maximum(np.linalg.norm(A, axis=1), 1e-12)
    return B @ (np.linalg.pinv(w[:, None] * (A @ B)) @ (w * b))


def check_gain(gain: float, key: str = "controller.gain") -> None:
    """ConfigError for a gain of 2 or more: a proportional law applied once a control period
    takes the error to ``(1 - gain) e``, which shrinks only for 0 < gain < 2 (beyond, the
    camera overshoots by more than it corrects, and a huge gain overflows)."""
    from framework.errors import ConfigError

    if gain >= 2:
        raise ConfigError(
            f"{key}: {gain:g}; allowed: less than 2 (the error of a control period is "
            "(1 - gain) times the last, which shrinks only for 0 < gain < 2)"
        )


def saturate(twist: np.ndarray, max_v: float, max_w: float) -> np.ndarray:
    """Scale the whole twist by one factor so that |v| <= max_v and |w| <= max_w.

    Clamping v and w separately would bend the camera's path; a common factor keeps it.
    """
    nv, nw = np.linalg.norm(twist[:3]), np.linalg.norm(twist[3:])
    scale = min(1.0, max_v / nv if nv > 0 else 1.0, max_w / nw if nw > 0 else 1.0)
    return twist * scale

"""Image-based visual servoing on the decoupled moments (paper, section II).

The control law is the classic ``v = -lambda * L^+ e`` with ``e`` the feature error f(I) of
eq. 1-3 and ``L`` the 6x6 interaction matrix of the moments at the reference view. ``L`` is
not derived analytically (the moments of a dynamic SIFT set have no closed form): at teach-in
the camera is moved by small known motions about the reference pose, as a robot would, and
``L`` is fitted by central differences.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ControlSettings:
    """The controller, in units of the scene's working distance ``wd`` where lengths occur."""

    gain: float = 0.3
    interaction: str = "full"  # full | diagonal
    probe_translation: float = 0.04  # x wd, finite-difference step
    probe_rotation_deg: float = 3.0
    max_translation: float = 0.05  # x wd per control period
    max_rotation_deg: float = 4.0  # per control period


def estimate_interaction(
    measure: Callable[[np.ndarray], np.ndarray | None],
    translation_step: float,
    rotation_step_rad: float,
) -> np.ndarray:
    """The 6x6 interaction matrix ``L = d e / d twist`` by central differences.

    ``measure(twist)`` displaces the camera from the reference pose by ``twist`` (camera frame)
    and returns the feature error there, or ``None`` when too few features match. Column k is
    ``(e(+h_k) - e(-h_k)) / (2 h_k)``.
    """
    L = np.zeros((6, 6))
    steps = np.array([translation_step] * 3 + [rotation_step_rad] * 3)
    for k in range(6):
        probe = np.zeros(6)
        probe[k] = steps[k]
        plus, minus = measure(probe), measure(-probe)
        if plus is None or minus is None:
            raise RuntimeError(f"interaction matrix: too few matches when probing axis {k}")
        L[:, k] = (plus - minus) / (2.0 * steps[k])
    return L


class Controller:
    """``v = -lambda L^+ e``, restricted to the degrees of freedom the camera can produce,
    saturated by one common factor so the direction of the twist is kept."""

    def __init__(
        self,
        settings: ControlSettings,
        working_distance: float,
        controllable: tuple[bool, ...] = (True,) * 6,
    ):
        if settings.interaction not in ("full", "diagonal"):
            raise ValueError("controller.interaction must be 'full' or 'diagonal'")
        self.settings = settings
        self._dofs = np.array(controllable, dtype=bool)
        self._max_v = settings.max_translation * working_distance
        self._max_w = np.radians(settings.max_rotation_deg)

    def _pinv(self, L: np.ndarray) -> np.ndarray:
        if self.settings.interaction == "diagonal":
            L = np.diag(np.diag(L))
        inv = np.zeros((6, 6))
        inv[self._dofs] = np.linalg.pinv(L[:, self._dofs])
        return inv

    def offset(self, L: np.ndarray, error: np.ndarray) -> np.ndarray:
        """First-order estimate of the camera displacement from the reference view,
        ``L^+ e``, in metres and radians (used for the image-based stop rule)."""
        return self._pinv(L) @ error

    def twist(self, L: np.ndarray, error: np.ndarray) -> np.ndarray:
        """The saturated control twist for one period."""
        v = -self.settings.gain * self.offset(L, error)
        return saturate(v, self._max_v, self._max_w)


def saturate(twist: np.ndarray, max_v: float, max_w: float) -> np.ndarray:
    """Scale the whole twist by one factor so that |v| <= max_v and |w| <= max_w.

    Clamping v and w separately would bend the camera's path; a common factor keeps it.
    """
    nv, nw = np.linalg.norm(twist[:3]), np.linalg.norm(twist[3:])
    scale = min(1.0, max_v / nv if nv > 0 else 1.0, max_w / nw if nw > 0 else 1.0)
    return twist * scale

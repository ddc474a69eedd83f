"""Image-based visual servoing on the decoupled moments (paper, section II).

The control law is the classic ``v = -lambda * L^+ e`` with ``e`` the feature error f(I) of
eq. 1-3 and ``L`` the 6x6 interaction matrix of the moments at the reference view. ``L`` is
not derived analytically (the moments of a dynamic SIFT set have no closed form): at teach-in
the camera is moved by small known motions about the reference pose, as a robot would, and
``L`` is fitted by central differences. A camera that cannot make every motion (the paper's
5-DOF arm, section IV-B) is probed and controlled in the subspace of the motions it can make.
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
    #: weigh each moment's residual by the inverse norm of its row of L when fewer motions
    #: than moments are achievable (see :meth:`Controller.offset`)
    normalise_rows: bool = True


def probe_directions(
    basis: np.ndarray | None, translation_step: float, rotation_step_rad: float
) -> np.ndarray:
    """The probe motions of teach-in, as the columns of a 6 x k matrix.

    With all six motions available (``basis`` ``None`` or of rank 6): one probe per camera
    axis, ``translation_step`` or ``rotation_step_rad`` long. Otherwise ``k`` orthonormal
    directions of the achievable subspace, orthonormal after scaling each axis by its step
    (so each probe is one step long in that metric).
    """
    steps = np.array([translation_step] * 3 + [rotation_step_rad] * 3)
    if basis is None or np.linalg.matrix_rank(np.asarray(basis, dtype=float)) == 6:
        return np.diag(steps)
    scaled = np.asarray(basis, dtype=float) / steps[:, None]
    U, s, _ = np.linalg.svd(scaled, full_matrices=False)
    k = int(np.sum(s > s[0] * 1e-9))
    return steps[:, None] * U[:, :k]


def estimate_interaction(
    measure: Callable[[np.ndarray], np.ndarray | tuple[np.ndarray, np.ndarray] | None],
    translation_step: float,
    rotation_step_rad: float,
    basis: np.ndarray | None = None,
) -> np.ndarray:
    """The 6x6 interaction matrix ``L = d e / d twist`` from probe motions about the
    reference pose (:func:`probe_directions`).

    ``measure(twist)`` moves the camera from the reference pose by ``twist`` (camera frame)
    and returns the feature error there, or ``(error, produced)`` with the motion the camera
    really made (a robot arm cannot make every commanded motion exactly), or ``None`` when too
    few features match. Each probe is made in both directions. When every produced motion is
    the commanded one (to 1e-9 of a step) and the probes are the six axes, column k is the
    central difference ``(e(+h_k) - e(-h_k)) / (2 h_k)``. Otherwise ``L`` is the least-squares
    fit ``E D^+`` of the error differences E on the produced motion differences D (in the
    step-scaled metric): exact on the motions probed, zero on motions the camera cannot make.
    """
    steps = np.array([translation_step] * 3 + [rotation_step_rad] * 3)
    P = probe_directions(basis, translation_step, rotation_step_rad)
    k = P.shape[1]
    E, D = np.zeros((6, k)), np.zeros((6, k))
    for j in range(k):
        results = []
        for sign in (1.0, -1.0):
            out = measure(sign * P[:, j])
            if out is None:
                raise RuntimeError(f"interaction matrix: too few matches when probing axis {j}")
            e, produced = out if isinstance(out, tuple) else (out, sign * P[:, j])
            results.append((np.asarray(e, dtype=float), np.asarray(produced, dtype=float)))
        (e_plus, d_plus), (e_minus, d_minus) = results
        E[:, j] = e_plus - e_minus
        D[:, j] = d_plus - d_minus
    exact = np.all(np.abs(D - 2.0 * P) <= 1e-9 * steps[:, None])
    if exact and k == 6 and np.array_equal(P, np.diag(steps)):
        return E / (2.0 * steps)
    return (E @ np.linalg.pinv(D / steps[:, None])) / steps[None, :]


class Controller:
    """``v = -lambda L^+ e``, restricted to the motions the camera can produce, saturated by
    one common factor so the direction of the twist is kept.

    The achievable motions are the columns of a basis ``B`` (6 x k, camera frame), from
    ``basis()`` at every step (a robot's Jacobian changes with its configuration) or else the
    axes ``controllable`` marks. The law solves in that subspace: ``v = -lambda B (L B)^+ e``,
    the achievable twist whose first-order effect on the features best cancels the error. With
    the full identity basis this is the plain ``-lambda L^+ e``.
    """

    def __init__(
        self,
        settings: ControlSettings,
        working_distance: float,
        controllable: tuple[bool, ...] = (True,) * 6,
        basis: Callable[[], np.ndarray] | None = None,
    ):
        if settings.interaction not in ("full", "diagonal"):
            raise ValueError("controller.interaction must be 'full' or 'diagonal'")
        self.settings = settings
        self._mask_basis = np.eye(6)[:, np.array(controllable, dtype=bool)]
        self._basis = basis
        self._max_v = settings.max_translation * working_distance
        self._max_w = np.radians(settings.max_rotation_deg)

    def basis(self) -> np.ndarray:
        """The achievable camera twists now (columns)."""
        return self._mask_basis if self._basis is None else np.asarray(self._basis(), dtype=float)

    def _pinv(self, L: np.ndarray) -> np.ndarray:
        if self.settings.interaction == "diagonal":
            L = np.diag(np.diag(L))
        B = self.basis()
        if not self.settings.normalise_rows or B.shape[1] == L.shape[0]:
            return B @ np.linalg.pinv(L @ B)
        w = 1.0 / np.maximum(np.linalg.norm(L, axis=1), 1e-12)
        return B @ np.linalg.pinv(w[:, None] * (L @ B)) * w[None, :]

    def offset(self, L: np.ndarray, error: np.ndarray) -> np.ndarray:
        """First-order estimate of the camera displacement from the reference view,
        ``B (L B)^+ e``, in metres and radians (used for the image-based stop rule).

        With fewer achievable motions than moments (an arm, ``B`` 6 x k, k < 6) this is a
        least-squares fit, and the moments come in different units: f_z, a mean SIFT scale,
        moves about a hundredth as much as the centroid for the same motion, so an unweighted
        fit spends the f_z residual for free (on the semi-cylinder it backed the camera away
        from the wall to fit f_x instead of orbiting). With ``normalise_rows`` each row of
        ``L B`` and of ``e`` is divided by the norm of that row of L, the moment's change per
        unit of motion: ``B (W L B)^+ W e``. With all six motions the fit is exact and ``W``
        changes nothing; it is then left out."""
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

"""The interaction matrix of the moments (paper, section II), estimated at teach-in.

``L`` is the 6x6 matrix with ``d f(I) / dt = L @ twist`` for the moments of eq. 1-3 at a
reference view. It is not derived analytically (the moments of a dynamic SIFT set have no
closed form): at teach-in the camera is moved by small known motions about the reference pose,
as a robot would, and ``L`` is fitted by central differences. A camera that cannot make every
motion (the paper's 5-DOF arm, section IV-B) is probed in the subspace of the motions it can
make.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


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

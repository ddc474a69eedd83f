"""The moments law, the interaction-matrix estimate and the saturation, on linear plants."""

from __future__ import annotations

import numpy as np
import pytest

from framework.controller import saturate
from framework.interaction import estimate_interaction, probe_directions
from framework.types import Features, ReferenceView
from plugins.controllers.moments import MomentsConfig, MomentsController

FREE = np.eye(6)


def view_with(L: np.ndarray) -> ReferenceView:
    return ReferenceView("v", np.eye(4), np.zeros((1, 1, 3)), Features.empty(), L)


class Law:
    """The moments controller on a linear plant with interaction matrix L."""

    def __init__(self, basis: np.ndarray = FREE, working_distance: float = 1.75, **settings):
        self.c = MomentsController(MomentsConfig(**settings), working_distance)
        self.basis = basis

    def offset(self, L, e):
        return self.c.offset(L, e, self.basis)

    def twist(self, L, e):
        return self.c.command(None, e, view_with(L), self.basis).twist


def coupled_matrix() -> np.ndarray:
    """An interaction matrix shaped like the globe's: f_alpha nearly collinear with -2 f_y,
    f_beta with -2 f_x (the weak directions are orbits about a point near the surface)."""
    return np.array(
        [
            [-0.54, 0.0, 0.0, 0.0, -1.03, 0.01],
            [0.0, -0.54, 0.0, 1.02, 0.0, 0.01],
            [0.0, 0.0, 0.007, 0.0, 0.0, 0.0],
            [0.0, 1.07, 0.0, -2.06, 0.01, 0.03],
            [1.07, 0.0, -0.02, -0.02, 2.09, -0.05],
            [-0.06, 0.09, 0.02, -0.08, 0.03, -1.08],
        ]
    )


def test_central_differences_recover_a_linear_interaction_matrix():
    L = coupled_matrix()
    estimate = estimate_interaction(lambda twist: L @ twist, 0.07, np.radians(3.0))
    np.testing.assert_allclose(estimate, L, atol=1e-12)


def test_estimation_reports_an_axis_without_matches():
    with pytest.raises(RuntimeError, match="axis 0"):
        estimate_interaction(lambda twist: None, 0.07, 0.05)


def simulate(controller: Law, L: np.ndarray, e0: np.ndarray, steps: int) -> np.ndarray:
    e = e0.copy()
    for _ in range(steps):
        e = e + L @ controller.twist(L, e)
    return e


def test_full_matrix_converges_at_the_gain_rate_the_diagonal_one_much_slower():
    L = coupled_matrix()
    e0 = L @ np.array([0.1, -0.08, 0.1, 0.05, -0.06, 0.1])
    full = Law(gain=0.3)
    diag = Law(gain=0.3, interaction="diagonal")
    full_left = np.linalg.norm(simulate(full, L, e0, 20)) / np.linalg.norm(e0)
    diag_left = np.linalg.norm(simulate(diag, L, e0, 20)) / np.linalg.norm(e0)
    assert full_left == pytest.approx(0.7**20, rel=1e-6)  # e_k+1 = (1 - gain) e_k
    assert diag_left > 5 * full_left


def test_saturation_scales_the_whole_twist_by_one_factor():
    twist = np.array([0.3, 0.4, 0.0, 0.0, 0.0, 0.02])
    out = saturate(twist, max_v=0.1, max_w=1.0)
    assert np.linalg.norm(out[:3]) == pytest.approx(0.1)
    np.testing.assert_allclose(out / np.linalg.norm(out), twist / np.linalg.norm(twist))
    np.testing.assert_array_equal(saturate(twist * 0.01, 0.1, 1.0), twist * 0.01)


def test_offset_is_the_first_order_camera_displacement():
    L = coupled_matrix()
    displacement = np.array([0.02, -0.01, 0.05, 0.01, 0.0, -0.02])
    c = Law()
    np.testing.assert_allclose(c.offset(L, L @ displacement), displacement, atol=1e-9)


def test_uncontrollable_degree_of_freedom_gets_no_velocity():
    L = coupled_matrix()
    c = Law(basis=np.eye(6)[:, :5])
    twist = c.twist(L, L @ np.array([0.02, 0.01, 0.03, 0.01, 0.02, 0.05]))
    assert twist[5] == 0.0
    assert np.linalg.norm(twist[:5]) > 0


def arm_basis() -> np.ndarray:
    """Five achievable twists like the 5-DOF arm's at a reference view: the base yaw couples a
    sideways translation with a yaw about the vertical (camera -y); the pitch joints give
    vy, vz and wx; the wrist roll gives wz."""
    return np.array(
        [
            [-0.37, 0.0, 0.0, 0.0, 0.0],
            [0.0, -0.37, -0.29, -0.18, 0.0],
            [0.0, -0.08, 0.09, 0.0, 0.0],
            [0.0, 1.0, 1.0, 1.0, 0.0],
            [-1.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 1.0],
        ]
    )


def test_identity_basis_is_the_plain_law_exactly():
    L = coupled_matrix()
    e = L @ np.array([0.02, -0.01, 0.05, 0.01, 0.0, -0.02])
    plain = Law()
    np.testing.assert_allclose(plain.offset(L, e), np.linalg.pinv(L) @ e, atol=1e-15)
    np.testing.assert_allclose(plain.twist(L, e), -0.3 * np.linalg.pinv(L) @ e, atol=1e-15)


def test_controller_stays_in_the_achievable_subspace_and_converges():
    L, B = coupled_matrix(), arm_basis()
    c = Law(basis=B, working_distance=0.2, gain=0.3)
    reachable = B @ np.array([0.01, -0.02, 0.01, 0.03, 0.02])  # an offset the arm can undo
    e0 = L @ reachable
    np.testing.assert_allclose(c.offset(L, e0), reachable, atol=1e-12)
    twist = c.twist(L, e0)
    q = np.linalg.lstsq(B, twist, rcond=None)[0]
    np.testing.assert_allclose(B @ q, twist, atol=1e-12)  # in the span of the basis
    left = np.linalg.norm(simulate(c, L, e0, 20)) / np.linalg.norm(e0)
    assert left == pytest.approx(0.7**20, rel=1e-6)
    # The law does not depend on how the subspace is parametrised.
    M = np.random.default_rng(0).normal(size=(5, 5))
    other = Law(basis=B @ M, working_distance=0.2, gain=0.3)
    np.testing.assert_allclose(other.twist(L, e0), twist, atol=1e-12)


def test_an_arm_law_does_not_depend_on_the_units_of_the_moments():
    """With fewer motions than moments the law is a least-squares fit. Measuring one moment in
    other units (f_z, a mean scale, in pixels instead of focal lengths) must not change the
    twist: each row is weighed by its sensitivity. Unweighted, the fit changes."""
    L, B = coupled_matrix(), arm_basis()
    e = L @ (B @ np.array([0.01, -0.02, 0.01, 0.03, 0.02])) + np.array([0, 0, 2e-3, 0, 0, 1e-2])
    units = np.diag([1.0, 1.0, 300.0, 1.0, 1.0, 1.0])
    weighted = Law(basis=B, working_distance=0.2)
    np.testing.assert_allclose(weighted.offset(units @ L, units @ e), weighted.offset(L, e))
    plain = Law(basis=B, working_distance=0.2, normalise_rows=False)
    assert not np.allclose(plain.offset(units @ L, units @ e), plain.offset(L, e), atol=1e-4)


def test_probes_follow_the_basis_and_the_fit_uses_the_motions_produced():
    L, B = coupled_matrix(), arm_basis()
    P = probe_directions(B, 0.008, np.radians(3.0))
    assert P.shape == (6, 5)
    assert np.linalg.matrix_rank(np.column_stack((B, P))) == 5  # probes span the basis
    distortion = np.random.default_rng(1).normal(scale=0.05, size=(5, 5))

    def measure(twist):
        # the arm does not produce the probe exactly, but something in its subspace
        q = np.linalg.lstsq(B, twist, rcond=None)[0]
        produced = B @ (q + distortion @ q)
        return L @ produced, produced

    estimate = estimate_interaction(measure, 0.008, np.radians(3.0), B)
    np.testing.assert_allclose(estimate @ B, L @ B, atol=1e-10)
    assert np.linalg.matrix_rank(estimate) == 5  # zero on the motion never made
    # Produced motions equal to the commanded ones give the central differences exactly.
    exact = estimate_interaction(lambda t: (L @ t, t.copy()), 0.07, np.radians(3.0))
    np.testing.assert_array_equal(
        exact, estimate_interaction(lambda t: L @ t, 0.07, np.radians(3.0))
    )

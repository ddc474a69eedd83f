"""The decoupled moments (eq. 1-3) on synthetic point sets with known camera motions."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from framework.moments import (
    centroid_weights,
    feature_error,
    orientation_error,
    weighted_centroid,
    wrap_angle,
)
from framework.types import MatchedSet

X, Y, Z, ALPHA, BETA, GAMMA = range(6)


def plane_points(n: int = 40, seed: int = 0, offset=(0.15, -0.1)) -> np.ndarray:
    """World points on the plane Z = 1, spread asymmetrically about the optical axis."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-0.3, 0.3, (n, 2)) + np.asarray(offset)
    return np.column_stack((xy, np.ones(n)))


IDENTITY = np.eye(3)


def view(points: np.ndarray, R: np.ndarray = IDENTITY, t=(0.0, 0.0, 0.0), scale0=0.02):
    """Normalised projections and SIFT-like scales (inversely proportional to depth) of world
    points seen by a camera with orientation R and position t (camera-to-world)."""
    pc = (points - np.asarray(t)) @ R  # world -> camera: R^T (p - t)
    return pc[:, :2] / pc[:, 2:], scale0 / pc[:, 2]


def matched(points, motion_R=IDENTITY, motion_t=(0, 0, 0), angles_ref=None, dphi=0.0):
    ref_xy, ref_s = view(points)
    cur_xy, cur_s = view(points, motion_R, motion_t)
    n = len(points)
    phi_ref = np.zeros(n) if angles_ref is None else angles_ref
    return MatchedSet(
        cur_xy, wrap_angle(phi_ref + dphi), cur_s, ref_xy, phi_ref, ref_s, np.arange(n)
    )


def rot(axis: str, deg: float) -> np.ndarray:
    return Rotation.from_euler(axis, deg, degrees=True).as_matrix()


def test_weights_put_reference_centroid_on_principal_point():
    ref_xy, _ = view(plane_points())
    w = centroid_weights(ref_xy)
    assert w.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(weighted_centroid(ref_xy, w), 0.0, atol=1e-12)
    # an asymmetric set gets skewed (non-uniform) weights
    assert w.std() > 0.1 / len(w)


def test_z_translation_leaves_weighted_centroid_unchanged_while_plain_centroid_moves():
    pts = plane_points()
    m = matched(pts, motion_t=(0.0, 0.0, 0.1))  # 10 cm closer
    e = feature_error(m)
    plain = m.positions.mean(axis=0) - m.ref_positions.mean(axis=0)
    assert np.all(np.abs(plain) > 5e-3)
    np.testing.assert_allclose(e[[X, Y]], 0.0, atol=1e-12)
    assert np.all(np.abs(e[[X, Y]]) < 1e-3 * np.abs(plain))


def test_lateral_translation_moves_weighted_centroid_opposite_to_the_camera():
    e = feature_error(matched(plane_points(), motion_t=(0.05, 0.0, 0.0)))
    assert e[X] == pytest.approx(-0.05, rel=1e-6)  # depth 1: image shift = -t
    assert abs(e[Y]) < 1e-9


def test_scale_follows_distance():
    pts = plane_points()
    closer = feature_error(matched(pts, motion_t=(0, 0, 0.2)))
    farther = feature_error(matched(pts, motion_t=(0, 0, -0.2)))
    assert closer[Z] > 0 > farther[Z]
    # mean scale is inversely proportional to depth: 0.02 / 0.8 - 0.02 / 1.0
    assert closer[Z] == pytest.approx(0.02 / 0.8 - 0.02, rel=1e-9)


@pytest.mark.parametrize("theta", [0.3, -0.5, 2.0, 3.0, -3.1])
def test_rotation_about_optical_axis_shifts_f_gamma_by_that_angle(theta):
    rng = np.random.default_rng(1)
    pts = plane_points()
    phi_ref = rng.uniform(-np.pi, np.pi, len(pts))  # many straddle +-pi after the shift
    e = feature_error(matched(pts, angles_ref=phi_ref, dphi=theta))
    assert e[GAMMA] == pytest.approx(theta, abs=1e-9)


def test_orientation_error_averages_wrapped_differences_not_raw_angles():
    # reference just below +pi, current just above -pi: a 0.2 rad turn, not ~2 pi
    assert orientation_error(np.array([-3.04]), np.array([3.04])) == pytest.approx(
        2 * np.pi - 6.08, abs=1e-9
    )


@pytest.mark.parametrize("theta", [np.pi - 0.05, -np.pi + 0.02, np.pi / 2, 0.1])
def test_a_noisy_turn_near_half_a_turn_gives_that_turn(theta):
    # each keypoint's orientation is measured with 0.1 rad of noise: near a half turn the
    # differences straddle +-pi, and their plain mean would say about zero
    rng = np.random.default_rng(2)
    ref = rng.uniform(-np.pi, np.pi, 60)
    cur = ref + theta + rng.normal(0.0, 0.1, 60)
    gap = wrap_angle(orientation_error(cur, ref) - theta)
    assert abs(gap) < 0.05


def test_orientation_error_is_the_plain_mean_away_from_a_half_turn():
    rng = np.random.default_rng(3)
    ref = rng.uniform(-np.pi, np.pi, 40)
    d = rng.normal(0.4, 0.3, 40)
    assert orientation_error(ref + d, ref) == pytest.approx(np.mean(d), abs=1e-12)


@pytest.mark.parametrize(("axis", "index"), [("x", ALPHA), ("y", BETA)])
def test_f_alpha_and_f_beta_change_sign_with_the_rotation(axis, index):
    pts = plane_points(offset=(0.0, 0.0))
    plus = feature_error(matched(pts, motion_R=rot(axis, 4.0)))
    minus = feature_error(matched(pts, motion_R=rot(axis, -4.0)))
    assert abs(plus[index]) > 1e-3
    assert np.sign(plus[index]) == -np.sign(minus[index])
    assert plus[index] == pytest.approx(-minus[index], rel=0.15)


def test_order_of_the_features_does_not_matter():
    pts = plane_points(60)
    m = matched(pts, rot("xyz", [3, -2, 5]), (0.03, -0.02, 0.05), dphi=0.1)
    perm = np.random.default_rng(3).permutation(len(pts))
    np.testing.assert_allclose(feature_error(m), feature_error(m.subset(perm)), atol=1e-12)


def test_zero_error_at_the_reference_and_too_few_matches_rejected():
    m = matched(plane_points())
    np.testing.assert_allclose(feature_error(m), 0.0, atol=1e-12)
    with pytest.raises(ValueError, match="at least 3"):
        feature_error(m.subset(np.arange(2)))


def test_large_sets_are_subsampled_deterministically():
    m = matched(plane_points(500), motion_t=(0.02, 0.01, 0.05))
    a, b = feature_error(m, max_points=100), feature_error(m, max_points=100)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(a, feature_error(m, max_points=None), atol=5e-3)

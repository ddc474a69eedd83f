"""Decoupled visual features from a dynamic set of matched SIFT features (paper, eq. 1-3).

The six moments are ordered ``(f_x, f_y, f_z, f_alpha, f_beta, f_gamma)``, the order of the
feature error f(I) in section III-A. All positions are normalised image coordinates (x right,
y down, origin at the principal point); scales are in the same units (pixels / focal length).

The reference moments are recomputed for every matched subset: only the matched reference
features enter them, with the same weights as the current ones.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from framework.types import MatchedSet

NAMES = ("x", "y", "z", "alpha", "beta", "gamma")

#: The definition of :func:`feature_error`, in the key of everything learned from feature
#: errors (training runs, networks, edge costs): a change of it is a new cache. 2: f_gamma
#: about the differences' circular mean (:func:`orientation_error`).
DEFINITION = 2


def centroid_weights(ref_positions: np.ndarray) -> np.ndarray:
    """Weights of the weighted centroid (eq. 2), computed from the reference positions.

    The smallest change (in the least-squares sense) of the uniform weights 1/n such that
    ``sum w = 1`` and the weighted reference centroid sits on the principal point,
    ``sum w x* = sum w y* = 0``. A translation along the optical axis scales the image about
    the principal point, so it leaves ``sum w x`` at zero to first order: f_x and f_y are
    decoupled from z (the decoupling of the paper's reference [11]). Asymmetric sets get skewed
    weights, as the paper's Fig. 2 describes.
    """
    p = np.asarray(ref_positions, dtype=float)
    n = p.shape[0]
    w0 = np.full(n, 1.0 / n)
    A = np.vstack((np.ones(n), p[:, 0], p[:, 1]))
    residual = A @ w0 - np.array([1.0, 0.0, 0.0])
    # Minimum-norm correction; lstsq copes with collinear sets (rank-deficient A A^T).
    lam = np.linalg.lstsq(A @ A.T, residual, rcond=None)[0]
    return w0 - A.T @ lam


def weighted_centroid(positions: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """f_x, f_y (eq. 2): the weighted mean of the feature positions."""
    return weights @ np.asarray(positions, dtype=float)


def mean_scale(scales: np.ndarray) -> float:
    """f_z (eq. 1): mean SIFT scale, inversely proportional to the distance to the object."""
    return float(np.mean(scales))


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def orientation_error(angles: np.ndarray, ref_angles: np.ndarray) -> float:
    """Delta f_gamma (eq. 1): mean orientation error about the optical axis.

    The mean of eq. 1 over the per-feature differences phi_i - phi*_i, each taken within pi of
    their circular mean (the direction of the mean of their unit vectors), and the result
    wrapped to [-pi, pi). Where the differences lie within pi of zero this is the plain mean
    of the wrapped differences; near a half turn of roll, where they straddle +-pi, the plain
    mean would average -pi and +pi to about zero, and this one gives the half turn.
    """
    d = np.asarray(angles, dtype=float) - np.asarray(ref_angles, dtype=float)
    centre = float(np.arctan2(np.sin(d).sum(), np.cos(d).sum()))
    return float(wrap_angle(centre + np.mean(wrap_angle(d - centre))))


@lru_cache(maxsize=128)
def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The index pairs i < j of n points, computed once per n (read-only: they are shared)."""
    i, j = np.triu_indices(n, k=1)
    i.setflags(write=False)
    j.setflags(write=False)
    return i, j


def line_moments(positions: np.ndarray) -> tuple[float, float]:
    """f_alpha and f_beta (eq. 3): perspective distortion of the lines joining feature pairs.

    ``f_alpha = sum_{i<j} (-y_i - y_j) |p_j - p_i| / sum_{k<l} |p_k - p_l|``; the sign of the
    weight says whether the line lies above or below the horizontal line through the principal
    point. f_beta interchanges the roles of x and y. Vectorised over all n(n-1)/2 pairs.
    """
    p = np.asarray(positions, dtype=float)
    i, j = _pairs(p.shape[0])
    d = np.hypot(p[j, 0] - p[i, 0], p[j, 1] - p[i, 1])
    total = d.sum()
    if total <= 0.0:
        return 0.0, 0.0
    f_alpha = float(((-p[i, 1] - p[j, 1]) * d).sum() / total)
    f_beta = float(((-p[i, 0] - p[j, 0]) * d).sum() / total)
    return f_alpha, f_beta


def moments(positions: np.ndarray, scales: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """The moments (f_x, f_y, f_z, f_alpha, f_beta) of one point set (eq. 1-3).

    f_gamma has no meaning for one set alone; see :func:`orientation_error`.
    """
    fx, fy = weighted_centroid(positions, weights)
    fa, fb = line_moments(positions)
    return np.array([fx, fy, mean_scale(scales), fa, fb])


def feature_error(matched: MatchedSet, max_points: int | None = 200) -> np.ndarray:
    """The feature error f(I) = (Df_x, Df_y, Df_z, Df_alpha, Df_beta, Df_gamma) (eq. 1-3).

    Current minus reference moments over the matched subset, with the weights of eq. 2 taken
    from the reference positions. f_alpha/f_beta are O(n^2): sets larger than ``max_points`` are
    subsampled deterministically (evenly along the reference index), so the same features are
    used from one step to the next.
    """
    n = len(matched)
    if n < 3:
        raise ValueError(f"feature_error needs at least 3 matches, got {n}")
    if max_points is not None and n > max_points:
        order = np.argsort(matched.ref_index, kind="stable")
        matched = matched.subset(order[np.linspace(0, n - 1, max_points).astype(int)])
    w = centroid_weights(matched.ref_positions)
    current = moments(matched.positions, matched.scales, w)
    reference = moments(matched.ref_positions, matched.ref_scales, w)
    gamma = orientation_error(matched.angles, matched.ref_angles)
    return np.append(current - reference, gamma)

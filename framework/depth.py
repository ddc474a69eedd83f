"""Depths of a reference view's keypoints, triangulated at teach-in from the probe images.

Model-free in the paper's sense: no object model, only the camera's own known motions (a robot
knows how it moved). At teach-in the camera is moved about the reference pose by the probe
motions (:mod:`framework.interaction`); each probe image is matched against the reference
keypoints, and each match of keypoint ``i`` seen from a probe at the relative pose ``(R, t)``
(probe in the reference camera's frame) constrains its depth ``Z`` along its reference bearing
``b = (x*, y*, 1)``: with ``r_k`` the columns of ``R``, the probe sees

    x_p = r_1 . (Z b - t) / r_3 . (Z b - t),   y_p = r_2 . (Z b - t) / r_3 . (Z b - t),

each linear in ``Z``: ``Z (r_1 . b - x_p r_3 . b) = r_1 . t - x_p r_3 . t`` (and so for
``y``). Every row whose coefficient (the probe's parallax) is large enough gives one estimate;
a keypoint's raw depth is their median, kept when there are at least ``min_rows`` rows and it
lies within ``[min_ratio, max_ratio]`` x the working distance.

The raw depths are then smoothed (:func:`smooth`): each keypoint's depth is a robust plane fit,
in the image, to the raw depths of its nearest triangulated neighbours, which also gives a
depth to the keypoints that could not be triangulated. Why: point-feature IBVS tells an
x-translation from a y-rotation (and y from x) only through the variation of depth across the
image, so per-keypoint noise of 1-2 % in the raw depths doubled the error of the camera offset
the points imply (globe, lat+30_lon+015, 20 displacements of 1 % wd and 0.5 deg: median
relative error 0.42 raw, 0.08 smoothed, 0.08 with the scene's true depths). Against the true
depths the smoothed ones are off by a median 0.4 % on the globe and 0.7-0.9 % on the
semi-cylinder (whose arm probes mix rotation into every translation); with 10 neighbours
instead of 20 the semi-cylinder's was 0.9-1.1 %. Without enough triangulated keypoints every
depth is the working distance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Sighting:
    """The matches of one probe image: ``rel`` (4x4) the probe camera's pose in the reference
    camera's frame, ``ref_index`` the matched reference keypoints, ``positions`` (n, 2) where
    the probe saw them (normalised image coordinates)."""

    rel: np.ndarray
    ref_index: np.ndarray
    positions: np.ndarray


def triangulate(
    ref_positions: np.ndarray,
    sightings: list[Sighting],
    working_distance: float,
    min_coefficient: float = 0.01,
    min_rows: int = 2,
    min_ratio: float = 0.2,
    max_ratio: float = 5.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Depths (n,) of the reference keypoints at normalised ``ref_positions`` (n, 2), and a
    mask of those that were triangulated. Every depth is the smoothed one (:func:`smooth`),
    which also fills the keypoints that were not; with fewer than ``NEIGHBOURS`` triangulated
    keypoints every depth is ``working_distance`` and the mask is empty.

    A row counts when its coefficient, the probe's parallax of that keypoint (normalised image
    units), reaches ``min_coefficient`` (0.01: about 3 pixels at a focal length of 300); the
    rotation probes have none and give no row."""
    n = len(ref_positions)
    bearings = np.column_stack((np.asarray(ref_positions, dtype=float), np.ones(n)))
    estimates: list[list[float]] = [[] for _ in range(n)]
    for s in sightings:
        if len(s.ref_index) == 0:
            continue
        R, t = s.rel[:3, :3], s.rel[:3, 3]
        b = bearings[s.ref_index]
        rb = b @ R  # rows: (r_1 . b, r_2 . b, r_3 . b)
        rt = t @ R  # (r_1 . t, r_2 . t, r_3 . t)
        for k in (0, 1):
            p = s.positions[:, k]
            coef = rb[:, k] - p * rb[:, 2]
            rhs = rt[k] - p * rt[2]
            ok = np.abs(coef) >= min_coefficient
            for i, z in zip(s.ref_index[ok], rhs[ok] / coef[ok], strict=True):
                estimates[int(i)].append(float(z))
    raw = np.full(n, float(working_distance))
    found = np.zeros(n, dtype=bool)
    for i, zs in enumerate(estimates):
        if len(zs) >= min_rows:
            z = float(np.median(zs))
            if min_ratio * working_distance <= z <= max_ratio * working_distance:
                raw[i], found[i] = z, True
    if found.sum() < NEIGHBOURS:
        return np.full(n, float(working_distance)), np.zeros(n, dtype=bool)
    return smooth(np.asarray(ref_positions, dtype=float), raw, found), found


#: triangulated neighbours of each keypoint in its depth's plane fit
NEIGHBOURS = 20


def smooth(positions: np.ndarray, raw: np.ndarray, found: np.ndarray) -> np.ndarray:
    """Each keypoint's depth from a plane ``Z = a + b.(p - p_i)`` fitted by least squares to
    the raw depths of its ``NEIGHBOURS`` nearest triangulated keypoints in the image, refitted
    once without the neighbours whose residual exceeds three times the median residual (a
    wrong match or a depth edge)."""
    from scipy.spatial import cKDTree

    known = positions[found]
    _, idx = cKDTree(known).query(positions, k=NEIGHBOURS)
    offsets = known[idx] - positions[:, None, :]  # (n, k, 2)
    A = np.concatenate((np.ones(idx.shape + (1,)), offsets), axis=2)  # (n, k, 3)
    Z = raw[found][idx]  # (n, k)
    weights = np.ones_like(Z)
    for _ in range(2):
        Aw = A * weights[..., None]
        AtA = np.einsum("nki,nkj->nij", Aw, A) + 1e-12 * np.eye(3)
        coef = np.linalg.solve(AtA, np.einsum("nki,nk->ni", Aw, Z)[..., None])[..., 0]
        residual = np.abs(np.einsum("nki,ni->nk", A, coef) - Z)
        weights = (residual <= 3.0 * np.median(residual, axis=1, keepdims=True) + 1e-12) * 1.0
    return coef[:, 0]

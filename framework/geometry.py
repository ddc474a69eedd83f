"""Rigid-body helpers for camera poses (4x4 ``T_wc``, OpenCV camera frame)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def make_pose(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = translation
    return T


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Camera at ``eye`` looking at ``target``; image "up" (-y) as close to ``up`` as possible."""
    eye, target, up = (np.asarray(a, dtype=float) for a in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("look_at: 'up' is parallel to the viewing direction")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return make_pose(np.column_stack((x, y, z)), eye)


def twist_to_transform(twist: np.ndarray, dt: float = 1.0) -> np.ndarray:
    """The camera motion of a constant twist over ``dt``, as a relative transform ``T_c0c1``.

    Uses the SE(3) exponential's rotation and first-order translation; for the small steps of
    a control period the difference to the exact exponential is negligible.
    """
    twist = np.asarray(twist, dtype=float) * dt
    return make_pose(Rotation.from_rotvec(twist[3:]).as_matrix(), twist[:3])


def apply_twist(pose: np.ndarray, twist: np.ndarray, dt: float = 1.0) -> np.ndarray:
    """Move a camera by a twist expressed in its own frame."""
    return pose @ twist_to_transform(twist, dt)


def pose_error(pose: np.ndarray, goal: np.ndarray) -> tuple[float, float]:
    """Task-space error between two poses: (translation in metres, rotation in degrees)."""
    dt = float(np.linalg.norm(pose[:3, 3] - goal[:3, 3]))
    dR = goal[:3, :3].T @ pose[:3, :3]
    dr = float(np.degrees(np.linalg.norm(Rotation.from_matrix(dR).as_rotvec())))
    return dt, dr


def random_perturbation(
    rng: np.random.Generator, translation: float, rotation_deg: float
) -> np.ndarray:
    """A relative transform with exactly the given translation length and rotation angle,
    in uniformly random directions."""
    t = rng.normal(size=3)
    t *= translation / np.linalg.norm(t)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    return make_pose(Rotation.from_rotvec(axis * np.radians(rotation_deg)).as_matrix(), t)


def transfer(
    ref_positions: np.ndarray, depths: np.ndarray, ref_pose: np.ndarray, pose: np.ndarray
) -> np.ndarray:
    """Where the points at normalised ``ref_positions`` (n, 2) and ``depths`` (n,) of the
    camera at ``ref_pose`` appear in the camera at ``pose`` (normalised, n x 2; NaN behind
    it): the reference view's keypoints carried to another view by the two known poses."""
    Z = np.asarray(depths, dtype=float)
    X = np.column_stack((np.asarray(ref_positions, dtype=float) * Z[:, None], Z))
    world = X @ ref_pose[:3, :3].T + ref_pose[:3, 3]
    local = (world - pose[:3, 3]) @ pose[:3, :3]
    with np.errstate(divide="ignore", invalid="ignore"):
        out = local[:, :2] / local[:, 2:3]
    out[local[:, 2] <= 0] = np.nan
    return out

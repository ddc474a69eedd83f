"""PyBullet's TinyRenderer (CPU, headless) as a pinhole camera: the matrices from a pose and
:class:`~framework.types.Intrinsics`, and an unlit render of one body with its mask.

Shared by the simulators that render with PyBullet (``globe_pybullet``, ``cylinder``), so a
pose shows the same view through any of them and through the analytic ``globe``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from framework.types import Frame, Intrinsics

#: OpenCV camera frame (x right, y down, z forward) -> OpenGL camera frame (y up, -z forward).
_CV_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


def view_matrix(pose: np.ndarray) -> list[float]:
    """PyBullet view matrix (world -> OpenGL camera, column-major) of a pose ``T_wc``."""
    view = _CV_TO_GL @ np.linalg.inv(np.asarray(pose, dtype=float))
    return view.flatten(order="F").tolist()


def projection_matrix(K: Intrinsics, near: float, far: float) -> list[float]:
    """PyBullet projection matrix (column-major) of pinhole intrinsics.

    TinyRenderer maps NDC [-1, 1] onto [0, width] x [0, height] window units (y up) and
    samples image column u at window x = u and image row v at window y = height - 1 - v (the
    rows come back top first). The principal point is placed for that sampling, so the optical
    axis lands exactly on pixel (cx, cy) as in :meth:`Intrinsics.project`.
    """
    w, h = K.width, K.height
    P = np.zeros((4, 4))
    P[0, 0] = 2.0 * K.fx / w
    P[0, 2] = 1.0 - 2.0 * K.cx / w
    P[1, 1] = 2.0 * K.fy / h
    P[1, 2] = 2.0 * (K.cy + 1.0) / h - 1.0
    P[2, 2] = -(far + near) / (far - near)
    P[2, 3] = -2.0 * far * near / (far - near)
    P[3, 2] = -1.0
    return P.flatten(order="F").tolist()


def render_unlit(
    p: Any, client: int, K: Intrinsics, pose: np.ndarray, projection: list[float], body: int
) -> Frame:
    """Render from ``pose`` with TinyRenderer, lighting reduced to pure ambient (pixels show the
    texture's albedo, unshaded); ``mask`` marks the pixels of ``body``, the rest is black."""
    _, _, rgba, _, seg = p.getCameraImage(
        K.width,
        K.height,
        viewMatrix=view_matrix(pose),
        projectionMatrix=projection,
        shadow=0,
        lightAmbientCoeff=1.0,
        lightDiffuseCoeff=0.0,
        lightSpecularCoeff=0.0,
        renderer=p.ER_TINY_RENDERER,
        physicsClientId=client,
    )
    rgba = np.asarray(rgba, dtype=np.uint8).reshape(K.height, K.width, 4)
    mask = np.asarray(seg).reshape(K.height, K.width) == body
    image = np.ascontiguousarray(rgba[..., :3])
    image[~mask] = 0
    return Frame(image, mask)

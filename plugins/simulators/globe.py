"""``globe``: analytic ray-sphere rendering of a textured globe (numpy + OpenCV remap).

Every pixel's ray is intersected with the sphere in closed form; the hit point's longitude and
latitude sample a prefiltered equirectangular texture bilinearly (``cv2.remap``). Fast (a few
ms at 320x240) and free of the aliasing of nearest-neighbour texture lookup.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from framework import hookimpl
from framework.types import Frame
from plugins.simulators import globe_scene
from plugins.simulators.globe_scene import GlobeCamera, GlobeConfig

_PAD = 4  # texture columns wrapped around on each side, for bilinear lookups across lon 180


class GlobeSimulator(GlobeCamera):
    """Free 6-DOF camera around an analytically rendered textured sphere."""

    def __init__(self, cfg: GlobeConfig, cache_dir: Path):
        super().__init__(cfg)
        texture = globe_scene.load_texture(cfg, cache_dir)
        self._texture = np.concatenate((texture[:, -_PAD:], texture, texture[:, :_PAD]), axis=1)
        self._tex_h, self._tex_w = texture.shape[:2]
        K = self._intrinsics
        u, v = np.meshgrid(np.arange(K.width), np.arange(K.height))
        rays = np.stack(((u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u, float)), -1)
        # float32 throughout: half the memory traffic of float64 and its SIMD trigonometry,
        # 1.6x as fast; texture coordinates within 0.02 texel of float64's (tests/test_globe.py)
        rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
        self._rays = rays.reshape(-1, 3).astype(np.float32)
        # texture coordinates from longitude and latitude: x = lon * sx + ox, y = lat * sy + oy
        w, h = self._tex_w, self._tex_h
        self._scale = np.float32(w / (2.0 * np.pi)), np.float32(-h / np.pi)
        self._offset = np.float32(0.5 * w - 0.5 + _PAD), np.float32(0.5 * h - 0.5)

    def content_key(self) -> dict[str, str]:
        """The shared scene's key and this renderer's arithmetic: its images are what every
        view is taught and every network trained on, so a change of it is a new cache."""
        return {**(super().content_key() or {}), "render": "float32"}

    def render(self) -> Frame:
        K, R = self._intrinsics, self.cfg.radius
        o64 = self._pose[:3, 3]
        o = o64.astype(np.float32)
        d = self._rays @ self._pose[:3, :3].T.astype(np.float32)
        b = d @ o
        disc = b * b - np.float32(o64 @ o64 - R * R)
        hit = disc >= 0.0
        t = -b - np.sqrt(np.maximum(disc, np.float32(0.0)))
        hit &= t > 0.0
        # the hit point coordinate by coordinate (no (n, 3) temporaries; the same numbers as
        # o + t d), the background blacked out by a product (boolean indexing costs a remap)
        lon = np.arctan2(o[1] + t * d[:, 1], o[0] + t * d[:, 0])
        lat = np.arcsin(np.clip((o[2] + t * d[:, 2]) * np.float32(1.0 / R), -1.0, 1.0))
        shape = (K.height, K.width)
        (sx, sy), (ox, oy) = self._scale, self._offset
        image = cv2.remap(
            self._texture,
            (lon * sx + ox).reshape(shape),
            (lat * sy + oy).reshape(shape),
            cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_REPLICATE,
        )
        mask = hit.reshape(shape)
        image *= mask[:, :, None]
        return Frame(image, mask)


def create(cfg: GlobeConfig, cache_dir: Path, **_: object) -> GlobeSimulator:
    """Analytic ray-sphere globe with bilinear sampling of a prefiltered texture."""
    return GlobeSimulator(cfg, Path(cache_dir))


@hookimpl
def register_simulators(register):
    register("globe", create, config=GlobeConfig)

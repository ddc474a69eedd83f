"""The analytic globe renders what a float64 ray-sphere intersection of the same texture
gives: its float32 arithmetic (for speed) moves no pixel by more than two grey levels."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from plugins.simulators import globe_scene
from plugins.simulators.globe import _PAD, GlobeSimulator
from plugins.simulators.globe_scene import GlobeConfig

CFG = GlobeConfig()


def reference_render(sim: GlobeSimulator) -> tuple[np.ndarray, np.ndarray]:
    """The textbook ray cast in float64: for each pixel's ray d from the camera centre o, the
    nearest t >= 0 with |o + t d| = R, sampled at the hit point's longitude and latitude."""
    K, R, pose = sim.intrinsics, CFG.radius, sim.get_pose()
    u, v = np.meshgrid(np.arange(K.width), np.arange(K.height))
    rays = np.stack(((u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones(u.shape)), -1).reshape(-1, 3)
    d = rays / np.linalg.norm(rays, axis=1, keepdims=True) @ pose[:3, :3].T
    o = pose[:3, 3]
    b = d @ o
    disc = b * b - (o @ o - R * R)
    t = -b - np.sqrt(np.clip(disc, 0.0, None))
    hit = (disc >= 0) & (t > 0)
    p = o + t[:, None] * d
    lon, lat = np.arctan2(p[:, 1], p[:, 0]), np.arcsin(np.clip(p[:, 2] / R, -1.0, 1.0))
    h, w = sim._tex_h, sim._tex_w
    map_x = ((lon + np.pi) / (2 * np.pi) * w - 0.5 + _PAD).astype(np.float32)
    map_y = ((0.5 * np.pi - lat) / np.pi * h - 0.5).astype(np.float32)
    shape = (K.height, K.width)
    image = cv2.remap(
        sim._texture,
        map_x.reshape(shape),
        map_y.reshape(shape),
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REPLICATE,
    )
    mask = hit.reshape(shape)
    return image * mask[:, :, None], mask


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    return GlobeSimulator(CFG, tmp_path_factory.mktemp("cache"))


@pytest.mark.parametrize(
    "lat, lon, limb",
    [
        (30.0, 60.0, 0.0),
        (90.0, 0.0, 0.0),
        (-10.0, 180.0, 0.0),
        (0.0, -179.9, 0.0),
        (20.0, 40.0, 0.6),
    ],
)
def test_render_matches_float64_ray_cast(sim, lat, lon, limb):
    pose = globe_scene.view_pose(CFG, lat, lon)
    pose[:3, 3] *= 1.0 + limb  # further out: the whole disc and its silhouette in view
    sim.set_pose(pose)
    frame = sim.render()
    image, mask = reference_render(sim)
    assert 0.1 < mask.mean() and (limb == 0 or mask.mean() < 0.9)
    assert np.mean(frame.mask != mask) < 1e-3
    both = frame.mask & mask
    diff = np.abs(frame.image.astype(int) - image.astype(int)).max(axis=-1)[both]
    assert diff.max() <= 2
    assert np.mean(diff > 0) < 1e-2

"""``sift`` and ``orb``: OpenCV keypoint detectors with descriptors.

Both detect on the grey image inside the frame's object mask, eroded so that no keypoint sits
on the object's outline (a sphere's limb moves with the viewpoint and makes false features).
Orientations are converted to radians; both OpenCV detectors report them in the image frame
(from +u towards +v), which ``tests/test_extractors.py`` checks on a rotated image.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from framework import hookimpl
from framework.errors import check_range
from framework.extractor import Extractor
from framework.types import Features, Frame


@dataclass
class SiftConfig:
    """OpenCV SIFT settings (contrast 0.015: OpenCV's 0.04 keeps too few, noisier matches)."""

    n_features: int = 0
    n_octave_layers: int = 3
    contrast_threshold: float = 0.015
    edge_threshold: float = 10.0
    sigma: float = 1.6
    mask_margin_px: int = 6

    def check(self) -> None:
        check_range("extractor.n_features", self.n_features, 0, None)
        check_range("extractor.n_octave_layers", self.n_octave_layers, 1, 10)
        check_range("extractor.contrast_threshold", self.contrast_threshold, 0.0, 1.0)
        check_range("extractor.edge_threshold", self.edge_threshold, 0.0, None, low_open=True)
        check_range("extractor.sigma", self.sigma, 0.0, 10.0, low_open=True)
        check_range("extractor.mask_margin_px", self.mask_margin_px, 0, 100)


@dataclass
class OrbConfig:
    """OpenCV ORB settings."""

    n_features: int = 1500
    scale_factor: float = 1.2
    n_levels: int = 8
    fast_threshold: int = 12
    mask_margin_px: int = 6

    def check(self) -> None:
        check_range("extractor.n_features", self.n_features, 1, None)
        check_range("extractor.scale_factor", self.scale_factor, 1.0, 4.0, low_open=True)
        check_range("extractor.n_levels", self.n_levels, 1, 32)
        check_range("extractor.fast_threshold", self.fast_threshold, 1, 255)
        check_range("extractor.mask_margin_px", self.mask_margin_px, 0, 100)


class OpenCVExtractor(Extractor):
    """An OpenCV ``Feature2D`` used through ``detectAndCompute``."""

    def __init__(self, detector: cv2.Feature2D, norm: int, margin: int):
        self._detector = detector
        self.norm = norm
        self._kernel = np.ones((2 * margin + 1, 2 * margin + 1), np.uint8) if margin > 0 else None

    def detect(self, frame: Frame) -> Features:
        grey = cv2.cvtColor(frame.image, cv2.COLOR_RGB2GRAY)
        mask = None
        if frame.mask is not None:
            mask = frame.mask.astype(np.uint8) * 255
            if self._kernel is not None:
                mask = cv2.erode(mask, self._kernel)
        keypoints, descriptors = self._detector.detectAndCompute(grey, mask)
        if descriptors is None or not keypoints:
            size = self._detector.descriptorSize()
            dtype = np.uint8 if self.norm == cv2.NORM_HAMMING else np.float32
            return Features.empty(size, dtype)
        kp = np.array([(k.pt[0], k.pt[1], k.angle, k.size) for k in keypoints], dtype=float)
        angles = np.radians(kp[:, 2])
        return Features(kp[:, :2], angles, kp[:, 3], descriptors)


def sift_detector(cfg: SiftConfig) -> cv2.SIFT:
    """OpenCV's SIFT with the settings of ``cfg``."""
    return cv2.SIFT_create(
        nfeatures=cfg.n_features,
        nOctaveLayers=cfg.n_octave_layers,
        contrastThreshold=cfg.contrast_threshold,
        edgeThreshold=cfg.edge_threshold,
        sigma=cfg.sigma,
    )


def create_sift(cfg: SiftConfig, **_: object) -> OpenCVExtractor:
    """SIFT (Lowe 2004): scale and orientation invariant keypoints, float descriptors."""
    return OpenCVExtractor(sift_detector(cfg), cv2.NORM_L2, cfg.mask_margin_px)


def create_orb(cfg: OrbConfig, **_: object) -> OpenCVExtractor:
    """ORB: FAST corners with oriented BRIEF binary descriptors (fast, less accurate scale)."""
    orb = cv2.ORB_create(
        nfeatures=cfg.n_features,
        scaleFactor=cfg.scale_factor,
        nlevels=cfg.n_levels,
        fastThreshold=cfg.fast_threshold,
    )
    return OpenCVExtractor(orb, cv2.NORM_HAMMING, cfg.mask_margin_px)


@hookimpl
def register_extractors(register):
    register("sift", create_sift, config=SiftConfig)
    register("orb", create_orb, config=OrbConfig)

"""``sift_klt``: SIFT every few frames, pyramidal Lucas-Kanade tracking in between.

SIFT is most of a control cycle's time (render 4 ms, SIFT 17 ms at 320x240). A camera that
servoes moves little from frame to frame, so the keypoints of one detection can be followed
with OpenCV's pyramidal Lucas-Kanade (``cv2.calcOpticalFlowPyrLK``) for a few frames:

* **Identity.** A followed keypoint keeps its detection's descriptor and says which keypoint
  of which detection it is (:class:`framework.types.Tracks`), so the matcher keeps the match
  it made for that detection instead of matching descriptors again
  (:class:`framework.matching.Matcher`).
* **Scale and orientation** (the moments need them, eq. 1-3) follow the local motion: the
  similarity (rotation and scale) that maps a keypoint's nearest tracked neighbours from the
  last frame to this one, fitted in closed form per keypoint, is applied to its scale and
  orientation. Over a sphere's curved surface or under perspective the change of scale differs
  across the image; one global similarity would smear it.
* **Trust.** A track is kept when it is found forwards and backwards to within
  ``forward_backward_px`` (Kalal et al.'s forward-backward check) and stays inside the object's
  mask. SIFT detects again every ``detect_every`` frames, when fewer than ``min_kept`` of the
  detection's keypoints are still followed, and at every :meth:`restart`.
* **Cost.** Detections every 6th frame and an 11-pixel window run the loop 1.2x as fast as
  every 4th with 15 pixels (paired pole-to-pole runs), and servo the same weak and strong
  edges of four scenes (``docs/design.md``, "Tracking").

:meth:`detect` (teach-in, the view graph) is plain SIFT: a reference view is one image.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace

import cv2
import numpy as np
from scipy.spatial import cKDTree

from framework import hookimpl
from framework.errors import check_range
from framework.types import Features, Frame, Tracks
from plugins.extractors.opencv_features import OpenCVExtractor, SiftConfig, sift_detector

#: detection numbers, unique in the process (a matcher's kept matches are keyed by them)
_GENERATIONS = itertools.count(1)


@dataclass
class SiftKltConfig(SiftConfig):
    """SIFT's settings, and when to detect again and how to track in between."""

    #: SIFT detects on every this many frames at the latest (1: every frame, SIFT alone)
    detect_every: int = 6
    #: ... and as soon as fewer than this share of the detection's keypoints are followed
    min_kept: float = 0.6
    #: Lucas-Kanade window (its side, pixels) and pyramid levels above the image
    window_px: int = 11
    levels: int = 2
    #: a track's forward-backward disagreement above this (pixels) ends it
    forward_backward_px: float = 0.5
    #: neighbours whose motion gives a keypoint's change of scale and orientation
    neighbours: int = 8

    def check(self) -> None:
        super().check()
        check_range("extractor.detect_every", self.detect_every, 1, 1000)
        check_range("extractor.min_kept", self.min_kept, 0.0, 1.0)
        check_range("extractor.window_px", self.window_px, 3, 101)
        check_range("extractor.levels", self.levels, 0, 8)
        check_range(
            "extractor.forward_backward_px", self.forward_backward_px, 0.0, None, low_open=True
        )
        check_range("extractor.neighbours", self.neighbours, 2, 64)


def local_similarity(
    before: np.ndarray, after: np.ndarray, neighbours: int
) -> tuple[np.ndarray, np.ndarray]:
    """Per point, the rotation (radians) and scale factor of the least-squares similarity
    mapping its ``neighbours`` nearest points (itself included) from ``before`` to ``after``
    (both (n, 2)): with p, q the neighbourhood's centred positions as complex numbers,
    a = sum(conj(p) q) / sum(|p|^2), rotation = arg a, scale = |a|."""
    k = min(neighbours, len(before))
    _, near = cKDTree(before).query(before, k=k)
    near = near.reshape(len(before), k)
    p = before[near, 0] + 1j * before[near, 1]
    q = after[near, 0] + 1j * after[near, 1]
    p = p - p.mean(axis=1, keepdims=True)
    q = q - q.mean(axis=1, keepdims=True)
    spread = (np.abs(p) ** 2).sum(axis=1)
    a = (np.conj(p) * q).sum(axis=1) / np.maximum(spread, 1e-12)
    a[spread < 1e-9] = 1.0  # coincident neighbours: no evidence of a change
    return np.angle(a), np.abs(a)


class SiftKltExtractor(OpenCVExtractor):
    """SIFT detections followed by Lucas-Kanade between them (module docstring)."""

    def __init__(self, cfg: SiftKltConfig):
        super().__init__(sift_detector(cfg), cv2.NORM_L2, cfg.mask_margin_px)
        self._cfg = cfg
        self._lk = {
            "winSize": (cfg.window_px, cfg.window_px),
            "maxLevel": cfg.levels,
            "criteria": (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.03),
        }
        self.restart()

    def restart(self) -> None:
        self._grey: np.ndarray | None = None
        self._features: Features | None = None
        self._detected = 0  # keypoints of the last detection
        self._since = 0  # frames followed since it

    def follow(self, frame: Frame) -> Features:
        grey = cv2.cvtColor(frame.image, cv2.COLOR_RGB2GRAY)
        followed = None
        if self._features is not None and self._since + 1 < self._cfg.detect_every:
            followed = self._track(grey, frame.mask)
        if followed is None:
            detected = self.detect(frame)
            followed = replace(
                detected, tracks=Tracks(next(_GENERATIONS), np.arange(len(detected)))
            )
            self._detected, self._since = len(detected), 0
        else:
            self._since += 1
        self._grey, self._features = grey, followed
        return followed

    def _track(self, grey: np.ndarray, mask: np.ndarray | None) -> Features | None:
        """The last frame's keypoints in ``grey``, or ``None``: too few followed, detect."""
        last = self._features
        if len(last) < 3:
            return None
        before = last.positions.astype(np.float32).reshape(-1, 1, 2)
        after, found, _ = cv2.calcOpticalFlowPyrLK(self._grey, grey, before, None, **self._lk)
        back, found_back, _ = cv2.calcOpticalFlowPyrLK(grey, self._grey, after, None, **self._lk)
        after, back = after.reshape(-1, 2), back.reshape(-1, 2)
        keep = (found.ravel() == 1) & (found_back.ravel() == 1)
        keep &= (
            np.linalg.norm(back - before.reshape(-1, 2), axis=1) <= self._cfg.forward_backward_px
        )
        keep &= self._inside(after, grey.shape, mask)
        if keep.sum() < max(3, self._cfg.min_kept * self._detected):
            return None
        rotation, scale = local_similarity(
            before.reshape(-1, 2)[keep].astype(float),
            after[keep].astype(float),
            self._cfg.neighbours,
        )
        return Features(
            after[keep].astype(float),
            last.angles[keep] + rotation,
            last.scales[keep] * scale,
            last.descriptors[keep],
            Tracks(last.tracks.generation, last.tracks.ids[keep]),
        )

    def _inside(self, uv: np.ndarray, shape: tuple[int, ...], mask: np.ndarray | None):
        """Which positions lie in the image and, with a mask, on the eroded object (where
        :meth:`detect` may put a keypoint)."""
        h, w = shape[:2]
        u, v = np.rint(uv[:, 0]).astype(int), np.rint(uv[:, 1]).astype(int)
        inside = (u >= 0) & (u < w) & (v >= 0) & (v < h)
        if mask is None:
            return inside
        allowed = mask.astype(np.uint8)
        if self._kernel is not None:
            allowed = cv2.erode(allowed, self._kernel)
        ok = np.zeros(len(uv), bool)
        ok[inside] = allowed[v[inside], u[inside]] > 0
        return ok


def create_sift_klt(cfg: SiftKltConfig, **_: object) -> SiftKltExtractor:
    """SIFT every few frames, Lucas-Kanade tracking in between (keeps each match)."""
    return SiftKltExtractor(cfg)


@hookimpl
def register_extractors(register):
    register("sift_klt", create_sift_klt, config=SiftKltConfig)

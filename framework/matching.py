"""Descriptor matching: Lowe's ratio test, mutual nearest neighbours (one match per reference
keypoint), agreement on the change of orientation and scale, then geometric outlier rejection
with a RANSAC fundamental matrix (OpenCV)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from framework.types import Features, Intrinsics, MatchedSet


@dataclass
class MatcherSettings:
    """Lowe's ratio test, then a RANSAC fundamental matrix when enough matches remain (the
    config's ``matcher`` group: this class is its schema)."""

    ratio: float = 0.8
    ransac_px: float = 1.0
    ransac_min: int = 15
    #: keep only mutual nearest neighbours
    mutual: bool = True
    #: keep the largest group of matches agreeing on the change of keypoint orientation
    #: (within this many degrees) and of scale (within this factor); 0 disables
    consistency_deg: float = 20.0
    consistency_scale: float = 1.4


def consistent(d_angle: np.ndarray, log_scale: np.ndarray, tol_rad: float, tol_log: float):
    """The largest set of matches whose orientation change and log scale ratio lie within the
    tolerances of one of them: Lowe's pose-consistency vote, reduced to rotation and scale.
    True matches between two views share roughly one rotation and one scale change; chance
    matches scatter, so few of them survive."""
    da = (d_angle[:, None] - d_angle[None, :] + np.pi) % (2 * np.pi) - np.pi
    agree = (np.abs(da) <= tol_rad) & (np.abs(log_scale[:, None] - log_scale[None, :]) <= tol_log)
    return agree[int(np.argmax(agree.sum(axis=1)))]


class Matcher:
    """Matches current features against a reference view's features."""

    def __init__(self, norm: int, intrinsics: Intrinsics, settings: MatcherSettings):
        #: the OpenCV norm of the descriptors (the extractor's)
        self.norm = norm
        self._bf = cv2.BFMatcher(norm)
        self._intrinsics = intrinsics
        self._settings = settings

    def match(self, reference: Features, current: Features) -> MatchedSet:
        s = self._settings
        if len(reference) < 2 or len(current) < 2:
            return _to_set(reference, current, np.zeros(0, int), np.zeros(0, int), self._intrinsics)
        knn = self._bf.knnMatch(current.descriptors, reference.descriptors, k=2)
        cur_idx, ref_idx, dist = [], [], []
        for pair in knn:
            if len(pair) == 2 and pair[0].distance < s.ratio * pair[1].distance:
                cur_idx.append(pair[0].queryIdx)
                ref_idx.append(pair[0].trainIdx)
                dist.append(pair[0].distance)
        cur_idx, ref_idx, dist = np.array(cur_idx, int), np.array(ref_idx, int), np.array(dist)
        # One match per reference keypoint: the closest descriptor.
        order = np.lexsort((dist, ref_idx))
        first = np.ones(len(order), bool)
        first[1:] = ref_idx[order][1:] != ref_idx[order][:-1]
        cur_idx, ref_idx = cur_idx[order[first]], ref_idx[order[first]]
        # Mutual nearest neighbours only: the reference keypoint's best match must be this
        # current keypoint. This removes many chance matches between unrelated views, which
        # the ratio test alone lets through.
        if s.mutual and len(ref_idx):
            back = self._bf.match(reference.descriptors, current.descriptors)
            best_current = np.full(len(reference), -1)
            best_current[[m.queryIdx for m in back]] = [m.trainIdx for m in back]
            mutual = best_current[ref_idx] == cur_idx
            cur_idx, ref_idx = cur_idx[mutual], ref_idx[mutual]
        if s.consistency_deg > 0 and len(cur_idx) >= 2:
            keep = consistent(
                current.angles[cur_idx] - reference.angles[ref_idx],
                np.log(current.scales[cur_idx] / reference.scales[ref_idx]),
                np.radians(s.consistency_deg),
                np.log(s.consistency_scale),
            )
            cur_idx, ref_idx = cur_idx[keep], ref_idx[keep]
        if len(cur_idx) >= s.ransac_min:
            _, inliers = cv2.findFundamentalMat(
                current.positions[cur_idx].astype(np.float32),
                reference.positions[ref_idx].astype(np.float32),
                cv2.FM_RANSAC,
                s.ransac_px,
                0.999,
            )
            if inliers is not None:
                good = inliers.ravel().astype(bool)
                cur_idx, ref_idx = cur_idx[good], ref_idx[good]
        return _to_set(reference, current, cur_idx, ref_idx, self._intrinsics)


def _to_set(
    reference: Features,
    current: Features,
    cur_idx: np.ndarray,
    ref_idx: np.ndarray,
    intrinsics: Intrinsics,
) -> MatchedSet:
    f = intrinsics.fx
    return MatchedSet(
        positions=intrinsics.normalise(current.positions[cur_idx].reshape(-1, 2)),
        angles=current.angles[cur_idx],
        scales=current.scales[cur_idx] / f,
        ref_positions=intrinsics.normalise(reference.positions[ref_idx].reshape(-1, 2)),
        ref_angles=reference.angles[ref_idx],
        ref_scales=reference.scales[ref_idx] / f,
        ref_index=ref_idx,
    )

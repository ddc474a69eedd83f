"""Descriptor matching: Lowe's ratio test, one match per reference keypoint, then geometric
outlier rejection with a RANSAC fundamental matrix (OpenCV)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from framework.types import Features, Intrinsics, MatchedSet


@dataclass(frozen=True)
class MatcherSettings:
    ratio: float = 0.8
    ransac_px: float = 1.0
    ransac_min: int = 15


class Matcher:
    """Matches current features against a reference view's features."""

    def __init__(self, norm: int, intrinsics: Intrinsics, settings: MatcherSettings):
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
        # One match per reference keypoint: keep the closest descriptor.
        order = np.lexsort((dist, ref_idx))
        first = np.ones(len(order), bool)
        first[1:] = ref_idx[order][1:] != ref_idx[order][:-1]
        keep = order[first]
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

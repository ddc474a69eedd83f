"""Descriptor matching: Lowe's ratio test, mutual nearest neighbours (one match per reference
keypoint), agreement on the change of orientation and scale, then geometric outlier rejection
with a RANSAC fundamental matrix (OpenCV).

Keypoints an extractor follows from frame to frame (:class:`framework.types.Tracks`) keep the
descriptor match their detection made with a reference view: the descriptor stages run once per
detection and reference view, the geometric ones on every frame.
"""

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


@dataclass
class Neighbours:
    """The nearest-neighbour table of one matching: for every current keypoint its nearest
    reference keypoint and the distances to its two nearest; for every reference keypoint
    its nearest current keypoint."""

    nearest: np.ndarray
    first: np.ndarray
    second: np.ndarray
    back: np.ndarray

    @classmethod
    def of(cls, distances: np.ndarray) -> Neighbours:
        """From the ``(current, reference)`` distance matrix; ties go to the lower index, as
        in OpenCV's brute-force matcher."""
        rows = np.arange(distances.shape[0])
        nearest = distances.argmin(axis=1)
        first = distances[rows, nearest]
        rest = distances.copy()
        rest[rows, nearest] = np.inf
        second = rest.min(axis=1)
        return cls(nearest, first, second, distances.argmin(axis=0))


def l2_distances(current: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Euclidean distances between descriptor rows, as float32 like OpenCV's: through one
    matrix product (OpenCV's, which keeps to its own threads), which is exact (the same values
    as OpenCV's brute force) for integer-valued descriptors such as SIFT's (0-255: every sum
    stays below 2^24)."""
    a, b = current.astype(np.float32), reference.astype(np.float32)
    squared = cv2.gemm(a, b, -2.0, None, 0.0, flags=cv2.GEMM_2_T)
    squared += (a * a).sum(axis=1)[:, None] + (b * b).sum(axis=1)[None, :]
    return np.sqrt(np.maximum(squared, 0.0), dtype=np.float32)


class Matcher:
    """Matches current features against a reference view's features."""

    def __init__(self, norm: int, intrinsics: Intrinsics, settings: MatcherSettings):
        #: the OpenCV norm of the descriptors (the extractor's)
        self.norm = norm
        self._bf = cv2.BFMatcher(norm)
        self._intrinsics = intrinsics
        self._settings = settings
        #: for the detection followed now, per reference view (by identity): the reference
        #: keypoint each of the detection's keypoints matched (-1: none)
        self._kept: dict[int, tuple[Features, np.ndarray]] = {}
        self._generation: int | None = None

    def match(self, reference: Features, current: Features) -> MatchedSet:
        if len(reference) < 2 or len(current) < 2:
            return _to_set(reference, current, np.zeros(0, int), np.zeros(0, int), self._intrinsics)
        if current.tracks is None:
            return self._select(reference, current, self._neighbours(reference, current))
        return self._geometric(reference, current, *self._followed(reference, current))

    def _followed(self, reference: Features, current: Features) -> tuple[np.ndarray, np.ndarray]:
        """The descriptor matches of followed keypoints: kept from their detection's match
        with ``reference``, or made now (and kept for the next frames)."""
        tracks = current.tracks
        if tracks.generation != self._generation:
            self._kept, self._generation = {}, tracks.generation
        kept = self._kept.get(id(reference))
        if kept is None or kept[0] is not reference:
            cur_idx, ref_idx = self._descriptors(self._neighbours(reference, current))
            to_ref = np.full(int(tracks.ids.max()) + 1, -1)
            to_ref[tracks.ids[cur_idx]] = ref_idx
            self._kept[id(reference)] = (reference, to_ref)
            return cur_idx, ref_idx
        to_ref, ids = kept[1], tracks.ids
        ref_of = np.full(len(ids), -1)
        known = ids < len(to_ref)
        ref_of[known] = to_ref[ids[known]]
        cur_idx = np.flatnonzero(ref_of >= 0)
        return cur_idx, ref_of[cur_idx]

    def match_both(self, a: Features, b: Features, min_matches: int = 0):
        """``(match(a, b), match(b, a))``, the second only when the first has at least
        ``min_matches`` (else None): the view graph's two directions of a pair of views, from
        one distance matrix for float descriptors."""
        if self.norm != cv2.NORM_L2 or min(len(a), len(b)) < 2:
            forward = self.match(a, b)
            return forward, (self.match(b, a) if len(forward) >= min_matches else None)
        distances = l2_distances(b.descriptors, a.descriptors)
        forward = self._select(a, b, Neighbours.of(distances))
        if len(forward) < min_matches:
            return forward, None
        return forward, self._select(b, a, Neighbours.of(distances.T))

    def _neighbours(self, reference: Features, current: Features) -> Neighbours:
        """The neighbour table: float descriptors from their distance matrix (one matrix
        product), binary ones with OpenCV's brute force."""
        if self.norm == cv2.NORM_L2:
            return Neighbours.of(l2_distances(current.descriptors, reference.descriptors))
        knn = self._bf.knnMatch(current.descriptors, reference.descriptors, k=2)
        back = np.full(len(reference), -1)
        if self._settings.mutual:
            pairs = self._bf.match(reference.descriptors, current.descriptors)
            back[[m.queryIdx for m in pairs]] = [m.trainIdx for m in pairs]
        return Neighbours(
            np.array([p[0].trainIdx for p in knn], int),
            np.array([p[0].distance for p in knn], np.float32),
            np.array([p[1].distance for p in knn], np.float32),
            back,
        )

    def _select(self, reference: Features, current: Features, nb: Neighbours) -> MatchedSet:
        """Ratio test, one match per reference keypoint, mutual nearest neighbours, the
        orientation and scale vote, then RANSAC."""
        return self._geometric(reference, current, *self._descriptors(nb))

    def _descriptors(self, nb: Neighbours) -> tuple[np.ndarray, np.ndarray]:
        """(current, reference) indices passing the ratio test, one match per reference
        keypoint and (``mutual``) the mutual nearest-neighbour check."""
        s = self._settings
        # the ratio test in double precision, as on OpenCV's distances before
        good = nb.first.astype(float) < s.ratio * nb.second.astype(float)
        cur_idx = np.nonzero(good)[0]
        ref_idx, dist = nb.nearest[cur_idx], nb.first[cur_idx].astype(float)
        # One match per reference keypoint: the closest descriptor.
        order = np.lexsort((dist, ref_idx))
        first = np.ones(len(order), bool)
        first[1:] = ref_idx[order][1:] != ref_idx[order][:-1]
        cur_idx, ref_idx = cur_idx[order[first]], ref_idx[order[first]]
        # Mutual nearest neighbours only: the reference keypoint's best match must be this
        # current keypoint. This removes many chance matches between unrelated views, which
        # the ratio test alone lets through.
        if s.mutual and len(ref_idx):
            mutual = nb.back[ref_idx] == cur_idx
            cur_idx, ref_idx = cur_idx[mutual], ref_idx[mutual]
        return cur_idx, ref_idx

    def _geometric(
        self, reference: Features, current: Features, cur_idx: np.ndarray, ref_idx: np.ndarray
    ) -> MatchedSet:
        """The orientation and scale vote, then RANSAC, on descriptor matches."""
        s = self._settings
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

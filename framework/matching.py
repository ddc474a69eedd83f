"""Descriptor matching: Lowe's ratio test, mutual nearest neighbours (one match per reference
keypoint), agreement on the change of orientation and scale, then geometric outlier rejection
with a RANSAC fundamental matrix (OpenCV).

Keypoints an extractor follows from frame to frame (:class:`framework.types.Tracks`) keep the
descriptor match their detection made with a reference view: the descriptor stages run once per
detection and reference view, the geometric ones on every frame.

The view graph matches every view against all the others (:meth:`Matcher.match_many`, on a
:class:`FeatureBank`): one matrix product per block of views gives all their squared distances
exactly, and the ratio test, the mutual check and the orientation and scale vote run on the
whole block; only pairs left with enough matches go on, one by one, to RANSAC. The results are
those of :meth:`Matcher.match_both`, pair by pair.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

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


def products(a: np.ndarray, b: np.ndarray, bfloat16: bool = False) -> np.ndarray:
    """``a @ b.T`` in float32: OpenCV's product, or with ``bfloat16`` torch's on bfloat16
    inputs with float32 sums (oneDNN; AMX or AVX-512 where the CPU has them), about three
    times faster on the view graph's large products. That one is exact when every entry is an
    integer of at most 255 in magnitude (a bfloat16 number) and every row's absolute sum of
    products stays below 2^24 (the float32 sums are then exact). oneDNN builds a kernel per
    shape: keep the shapes few."""
    if not bfloat16:
        return cv2.gemm(a, b, 1.0, None, 0.0, flags=cv2.GEMM_2_T)
    import torch

    backend = torch.backends.mkldnn.matmul
    saved = backend.fp32_precision
    backend.fp32_precision = "bf16"
    try:
        return (torch.from_numpy(a) @ torch.from_numpy(b).T).numpy()
    finally:
        backend.fp32_precision = saved


def _digits(values: np.ndarray) -> np.ndarray:
    """Integers below 2^24 as three base-256 digits (..., 3), most significant first."""
    v = np.asarray(values).astype(np.int64)
    return np.stack((v >> 16, (v >> 8) & 255, v & 255), axis=-1).astype(np.float32)


#: the digits' place values
_PLACES = np.array([65536.0, 256.0, 1.0], np.float32)


@dataclass
class FeatureBank:
    """The keypoints of many views in arrays padded to the longest (``n, width, ...``), for
    matching one view against many with one matrix product (:meth:`Matcher.match_many`)."""

    counts: np.ndarray  # (n,)
    positions: np.ndarray  # (n, width, 2)
    angles: np.ndarray  # (n, width)
    scales: np.ndarray  # (n, width)
    descriptors: np.ndarray  # (n, width, d), 0 at padding
    #: (n, width, d + 6) float32, the product's right-hand factor (:func:`_block_distances`):
    #: [-2 b, place values, the digits of |b|^2] for each descriptor b
    right: np.ndarray
    #: (n, width) float32: the descriptors' squared norms, 1e30 at padding
    squared: np.ndarray
    #: (n,) each view's :attr:`framework.types.Features.small_integer_descriptors`
    small: np.ndarray

    FIELDS = ("counts", "positions", "angles", "scales", "descriptors", "right", "squared", "small")

    @classmethod
    def of(cls, features: Sequence[Features]) -> FeatureBank:
        n, width = len(features), max([len(f) for f in features] + [1])
        size = features[0].descriptors.shape[1] if features else 0
        dtype = features[0].descriptors.dtype if features else np.float32
        bank = cls(
            np.array([len(f) for f in features], int),
            np.zeros((n, width, 2)),
            np.zeros((n, width)),
            np.ones((n, width)),
            np.zeros((n, width, size), dtype),
            np.zeros((n, width, size + 6), np.float32),
            np.full((n, width), _PADDING, np.float32),
            np.array([f.small_integer_descriptors for f in features], bool),
        )
        bank.right[:, :, size : size + 3] = _PLACES
        bank.right[:, :, size + 3] = 2.0**30  # padding: 2^46 from the digits, far from all
        for k, f in enumerate(features):
            m = len(f)
            bank.positions[k, :m], bank.angles[k, :m], bank.scales[k, :m] = (
                f.positions,
                f.angles,
                f.scales,
            )
            bank.descriptors[k, :m] = f.descriptors
            d = f.descriptors.astype(np.float32)
            bank.squared[k, :m] = (d * d).sum(axis=1)
            bank.right[k, :m, :size] = -2.0 * d
            bank.right[k, :m, size + 3 :] = _digits(bank.squared[k, :m]) if bank.small[k] else 0.0
        return bank

    def __len__(self) -> int:
        return len(self.counts)

    def features(self, k: int) -> Features:
        m = int(self.counts[k])
        return Features(
            np.array(self.positions[k, :m]),
            np.array(self.angles[k, :m]),
            np.array(self.scales[k, :m]),
            np.array(self.descriptors[k, :m]),
        )

    def save(self, folder: Path) -> None:
        """One ``.npy`` per array, so that worker processes can map them instead of copying."""
        for name in self.FIELDS:
            np.save(folder / f"{name}.npy", getattr(self, name))

    @classmethod
    def load(cls, folder: Path) -> FeatureBank:
        """Mapped copy-on-write: the product reads them as writable arrays, none is written."""
        return cls(*(np.load(folder / f"{name}.npy", mmap_mode="c") for name in cls.FIELDS))


def _left(current: Features) -> np.ndarray:
    """The product's left-hand factor for the current descriptors a: [a, the digits of
    |a|^2, place values] (rows padded to a multiple of 64, so that the product's shapes are few),
    whose product with the bank's right-hand factor is the squared distances
    -2 a.b + |a|^2 + |b|^2, exactly for small integers (:func:`products`)."""
    a = np.asarray(current.descriptors, np.float32)
    left = np.zeros((-(-len(a) // 64) * 64, a.shape[1] + 6), np.float32)
    left[: len(a), : a.shape[1]] = a
    if current.small_integer_descriptors:
        left[: len(a), a.shape[1] : a.shape[1] + 3] = _digits((a * a).sum(axis=1))
    left[:, a.shape[1] + 3 :] = _PLACES
    return left


def _block_distances(
    current: Features,
    left: np.ndarray,
    bank: FeatureBank,
    rows: slice | np.ndarray,
    block: int,
    bfloat16: bool,
) -> np.ndarray:
    """Squared Euclidean distances ``(n_current, k, width)`` of the current descriptors to
    those of the bank's views ``rows`` (huge at padding): for small integers (SIFT's) one
    exact product (:func:`_left`, in bfloat16 if asked), else a float32 product and the
    norms, as :func:`l2_distances`."""
    n = len(current)
    right = np.asarray(bank.right[rows])
    k, width, size = right.shape
    if current.small_integer_descriptors and np.all(bank.small[rows]):
        if bfloat16 and k < block:  # a short block as a whole one: one shape, one kernel
            right = np.concatenate((right, np.zeros((block - k, width, size), np.float32)))
        squared = products(left, right.reshape(-1, size), bfloat16)[:n, : k * width]
    else:
        a = left[:n, : size - 6]
        squared = products(a, right[..., : size - 6].reshape(-1, size - 6))
        squared += (a * a).sum(axis=1)[:, None] + np.asarray(bank.squared[rows]).reshape(1, -1)
        np.maximum(squared, 0.0, out=squared)  # rounding, never below 0
    return squared.reshape(n, k, width)


#: pairs with at most this many descriptor matches are voted on together (:meth:`Matcher.
#: match_many`); views that share nothing have fewer chance matches
_VOTE_WIDTH = 40
#: the squared norm given to padding: no distance comes near it (finite, so that no
#: arithmetic on it makes a NaN)
_PADDING = np.float32(1e30)


@dataclass
class _RowNeighbours:
    nearest: np.ndarray  # (n, k) the nearest reference keypoint of each current keypoint
    first: np.ndarray  # (n, k) its squared distance
    second: np.ndarray  # (n, k) the second nearest's


def _row_neighbours(squared: np.ndarray) -> _RowNeighbours:
    """Each current keypoint's nearest and second nearest in each reference (ties to the
    lower index, as :meth:`Neighbours.of`); ``squared`` is left as it was."""
    nearest = squared.argmin(axis=2)
    at = nearest[:, :, None]
    first = np.take_along_axis(squared, at, 2)[:, :, 0]
    np.put_along_axis(squared, at, np.inf, 2)
    second = squared.min(axis=2)
    np.put_along_axis(squared, at, first[:, :, None], 2)
    return _RowNeighbours(nearest, first, second)


def _column_neighbours(
    squared: np.ndarray, q: int, near: _RowNeighbours, reference: Features
) -> Neighbours:
    """The neighbour table of the other direction of pair ``q`` (the reference's keypoints
    against the current ones): :meth:`Neighbours.of` on the transposed distances, whose
    ``back`` is the rows' nearest already found."""
    columns = np.ascontiguousarray(squared[:, q, : len(reference)].T)
    rows = np.arange(columns.shape[0])
    nearest = columns.argmin(axis=1)
    first = columns[rows, nearest]
    columns[rows, nearest] = np.inf
    return Neighbours(nearest, np.sqrt(first), np.sqrt(columns.min(axis=1)), near.nearest[:, q])


def _mutual(
    squared: np.ndarray, nearest: np.ndarray, first: np.ndarray, among: np.ndarray
) -> np.ndarray:
    """(n, k): whether each current keypoint ``among`` those asked is its nearest reference
    keypoint's nearest (the lowest index among equally near ones, as an argmin): by value,
    and by index where that minimum is shared."""
    column_min = squared.min(axis=0)  # (k, width)
    q = np.arange(squared.shape[1])[None, :]
    mutual = among & (first == column_min[q, nearest])
    rows, pairs = np.nonzero(mutual)
    columns = nearest[rows, pairs]
    tied = (squared[:, pairs, columns] == first[rows, pairs][None, :]).sum(axis=0) > 1
    for r, p, c in zip(rows[tied], pairs[tied], columns[tied], strict=True):
        mutual[r, p] = int(squared[:, p, c].argmin()) == r
    return mutual


def _group_sizes(
    d_angle: np.ndarray, log_scale: np.ndarray, valid: np.ndarray, tol_rad: float, tol_log: float
) -> np.ndarray:
    """:func:`consistent`'s group size for each row of padded (pairs, width) matches."""
    da = (d_angle[:, :, None] - d_angle[:, None, :] + np.pi) % (2 * np.pi) - np.pi
    agree = (
        valid[:, :, None]
        & valid[:, None, :]
        & (np.abs(da) <= tol_rad)
        & (np.abs(log_scale[:, :, None] - log_scale[:, None, :]) <= tol_log)
    )
    return agree.sum(axis=2).max(axis=1, initial=0)


def _blocks(targets: np.ndarray, block: int):
    """``targets`` in chunks of ``block``, each with the bank rows to read: a slice when the
    chunk's views are consecutive (a view of the bank, not a copy)."""
    for s in range(0, len(targets), block):
        chunk = targets[s : s + block]
        contiguous = chunk[-1] - chunk[0] == len(chunk) - 1 and np.all(np.diff(chunk) == 1)
        yield chunk, slice(int(chunk[0]), int(chunk[-1]) + 1) if contiguous else chunk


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

    @property
    def settings(self) -> MatcherSettings:
        return self._settings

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

    def match_many(
        self,
        current: Features,
        bank: FeatureBank,
        targets: Sequence[int],
        min_matches: int,
        block: int = 16,
        bfloat16: bool = False,
    ) -> list[tuple[int, MatchedSet | None, MatchedSet | None]]:
        """For each of the bank's views ``targets``: how many matches :meth:`match_both`
        ``(view, current, min_matches)`` makes, and, when at least ``min_matches``, its two
        matched sets (else None, None). The same results (tested) from one matrix product per
        ``block`` views for float descriptors, with the descriptor stages and the orientation
        and scale vote of all of them at once: the view graph matches hundreds of thousands of
        pairs, most of which share only chance matches. ``bfloat16``: SIFT's products on
        bfloat16 (:func:`products`, as exact; worth it for many views, after torch's import
        and its kernels' first builds). Binary descriptors, and matching without the mutual
        check, go pair by pair."""
        targets = np.asarray(targets, int)
        if self.norm != cv2.NORM_L2 or len(current) < 2 or not self._settings.mutual:
            out = []
            for k in targets:
                forward, back = self.match_both(bank.features(int(k)), current, min_matches)
                out.append((len(forward), forward if back is not None else None, back))
            return out
        out, left = [], _left(current)
        for chunk, rows in _blocks(targets, block):
            out += self._match_block(current, left, bank, rows, chunk, min_matches, block, bfloat16)
        return out

    def vote_many(
        self,
        current: Features,
        bank: FeatureBank,
        targets: Sequence[int],
        block: int = 16,
        bfloat16: bool = False,
    ) -> np.ndarray:
        """For each of the bank's views ``targets``: the matches of ``current`` against it
        that pass the descriptor stages and the orientation and scale vote, before RANSAC
        (:meth:`match_many`'s first stages, as cheap): at least as many as :meth:`match_many`
        keeps, and a view sharing nothing has few. Binary descriptors, and matching without
        the mutual check, give :meth:`match_many`'s counts."""
        targets = np.asarray(targets, int)
        if self.norm != cv2.NORM_L2 or len(current) < 2 or not self._settings.mutual:
            return np.array([c for c, _, _ in self.match_many(current, bank, targets, 0)], int)
        left, sizes = _left(current), []
        for _, rows in _blocks(targets, block):
            sizes.append(self._block_votes(current, left, bank, rows, block, bfloat16)[3])
        return np.concatenate(sizes).astype(int) if sizes else np.zeros(0, int)

    def _block_votes(
        self,
        current: Features,
        left: np.ndarray,
        bank: FeatureBank,
        rows: slice | np.ndarray,
        block: int,
        bfloat16: bool,
    ) -> tuple[np.ndarray, _RowNeighbours, np.ndarray, np.ndarray]:
        """The block's squared distances, row neighbours, the matches kept by the ratio test
        and the mutual check, and each pair's vote size (the kept count for pairs of more
        than ``_VOTE_WIDTH``, which the per-pair stages vote on)."""
        s = self._settings
        squared = _block_distances(current, left, bank, rows, block, bfloat16)
        near = _row_neighbours(squared)
        counts = np.asarray(bank.counts[rows])
        # the ratio test in double precision on float32 distances, as in _descriptors
        keep = np.sqrt(near.first).astype(float) < s.ratio * np.sqrt(near.second).astype(float)
        if s.mutual:
            keep = _mutual(squared, near.nearest, near.first, keep)
        keep &= (counts >= 2)[None, :]  # a view with fewer keypoints matches nothing
        sizes = keep.sum(axis=0)
        angles, scales = np.asarray(bank.angles[rows]), np.asarray(bank.scales[rows])
        # the vote's group for all pairs of few matches at once (padded to the most of them);
        # a pair of more goes through the per-pair stages
        few = np.flatnonzero(sizes <= _VOTE_WIDTH)
        if s.consistency_deg > 0 and sizes[few].max(initial=0) >= 2:
            kept = keep[:, few]
            order = np.argsort(~kept, axis=0, kind="stable")[: sizes[few].max()]  # kept first
            ref = np.take_along_axis(near.nearest[:, few], order, 0).T
            q = few[:, None]
            sizes[few] = _group_sizes(
                current.angles[order.T] - angles[q, ref],
                np.log(current.scales[order.T] / scales[q, ref]),
                np.take_along_axis(kept, order, 0).T,
                np.radians(s.consistency_deg),
                np.log(s.consistency_scale),
            )
        return squared, near, keep, sizes

    def _match_block(
        self,
        current: Features,
        left: np.ndarray,
        bank: FeatureBank,
        rows: slice | np.ndarray,
        views: np.ndarray,
        min_matches: int,
        block: int,
        bfloat16: bool,
    ) -> list[tuple[int, MatchedSet | None, MatchedSet | None]]:
        s = self._settings
        squared, near, keep, sizes = self._block_votes(current, left, bank, rows, block, bfloat16)
        out: list[tuple[int, MatchedSet | None, MatchedSet | None]] = []
        for q, k in enumerate(views.tolist()):
            # the vote alone decides a pair too small for RANSAC (and below min_matches)
            if sizes[q] < min(min_matches, s.ransac_min):
                out.append((int(sizes[q]), None, None))
                continue
            reference = bank.features(k)
            cur_idx = np.flatnonzero(keep[:, q])
            ref_idx = near.nearest[cur_idx, q]
            order = np.argsort(ref_idx, kind="stable")  # _descriptors' order: by reference
            forward = self._geometric(reference, current, cur_idx[order], ref_idx[order])
            if len(forward) < min_matches:
                out.append((len(forward), None, None))
                continue
            back = self._select(current, reference, _column_neighbours(squared, q, near, reference))
            out.append((len(forward), forward, back))
        return out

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

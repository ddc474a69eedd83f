"""Which pairs of reference views may overlap: votes from one descriptor index over all views.

Matching every pair of views (:class:`framework.matching.Matcher`) costs O(n^2) matchings.
Instead every view's descriptors go into one approximate nearest-neighbour index (OpenCV
FLANN: randomised KD-trees for float descriptors such as SIFT, locality-sensitive hashing for
binary ones such as ORB, as the extractor's ``norm`` says), every descriptor queries it for its
``neighbours`` nearest descriptors, and each hit in another view is one vote for that pair of
views (a descriptor votes for a view at most once). A feature two views share is a mutual
nearest neighbour between them (the matcher's test), so it is among the nearest descriptors of
the whole index unless more than ``neighbours`` descriptors of other views lie closer: the
votes of a pair are then about twice its shared features (one from each side). The view graph
votes exactly only on each view's ``graph.shortlist`` partners of most index votes
(:func:`shortlist`), or, with no shortlist, on the pairs with at least ``graph.min_shared``
votes (:func:`framework.graph.overlaps`).

Two limits, both measured on the globe (``benchmarks/view_graph_scaling.py``): every
descriptor votes for some view, so a pair that shares nothing still gets about
``2 x features x neighbours / views`` chance votes, and the index leaves out pairs only when
that is below ``min_shared``; and where one feature is seen by more views than ``neighbours``
(a dense grid), the nearest views' descriptors crowd out the farther views', whose edges (few
shared features) then get fewer votes. Few neighbours leave out more pairs and risk more edges.
A shortlist ranks instead of thresholding: chance votes are about even over the pairs, so a
view's partners of most votes are those it shares most with (on the 10-degree globe each
view's 64 of most index votes hold 99% of the pairs the exact vote of every pair ranks among
each view's 32 strongest), and the crowding costs the farther views' weak edges, which a
dense grid does not need.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import cv2
import numpy as np

from framework.types import Features

#: FLANN's KD-tree index and how many leaves a query visits (per neighbour asked for)
KDTREE = {"algorithm": 1, "trees": 4}
CHECKS_PER_NEIGHBOUR = 4
#: FLANN's LSH index for binary descriptors
LSH = {"algorithm": 6, "table_number": 8, "key_size": 16, "multi_probe_level": 2}


def votes(
    features: Sequence[Features],
    norm: int,
    neighbours: int,
    search: Search | None = None,
) -> np.ndarray:
    """``(n, n)`` symmetric votes between the views of ``features``: descriptors of view i
    whose ``neighbours`` nearest descriptors in the index include one of view j, plus those of
    view j with one of view i among theirs; the diagonal is 0.

    ``search(k, m)``, when given, returns what :meth:`Index.nearest` does for all ``m``
    descriptors (worker processes each querying slices of the same seeded index: the votes
    of one process)."""
    n = len(features)
    owner = np.concatenate([np.full(len(f), v) for v, f in enumerate(features)]).astype(int)
    if n < 2 or len(owner) < 2:
        return np.zeros((n, n), dtype=int)
    k = min(neighbours + 1, len(owner))  # the descriptor itself is its own nearest
    if search is not None:
        hits = search(k, len(owner))
    else:
        hits = Index(np.concatenate([f.descriptors for f in features]), norm).nearest(k)
    return tally(owner, hits, n)


#: ``search(k, descriptors)``: the ``k`` nearest of every descriptor (:meth:`Index.nearest`), found
#: by whoever holds them (the view graph's worker processes)
Search = Callable[[int, int], np.ndarray]


class Index:
    """An approximate nearest-neighbour index over ``descriptors`` (FLANN). It is seeded:
    every process builds the same one from the same descriptors."""

    def __init__(self, descriptors: np.ndarray, norm: int):
        # FLANN's trees and hashes are random (OpenCV's global generator): seeded, the same
        # views give the same votes in every process
        cv2.setRNGSeed(0)
        self.norm = norm
        if norm == cv2.NORM_L2:
            self.data = np.ascontiguousarray(descriptors, dtype=np.float32)
            self.index = cv2.flann_Index(self.data, KDTREE)
        else:
            self.data = np.ascontiguousarray(descriptors, dtype=np.uint8)
            self.index = cv2.flann_Index(self.data, LSH)

    def nearest(self, k: int, rows: tuple[int, int] | None = None) -> np.ndarray:
        """``(m, k)`` indices of the ``k`` nearest descriptors of each of the index's own
        descriptors ``rows[0]:rows[1]`` (all: ``rows`` None); -1 where it found fewer."""
        query = self.data if rows is None else self.data[rows[0] : rows[1]]
        if len(query) == 0:
            return np.zeros((0, k), dtype=np.int32)
        checks = max(32, CHECKS_PER_NEIGHBOUR * k) if self.norm == cv2.NORM_L2 else 0  # LSH: unused
        hits, _ = self.index.knnSearch(query, k, params={"checks": checks})
        return hits


def tally(owner: np.ndarray, hits: np.ndarray, n: int) -> np.ndarray:
    """The symmetric ``(n, n)`` votes of the descriptors (their views ``owner``) whose nearest
    descriptors are ``hits`` (:meth:`Index.nearest`); one vote per descriptor and view."""
    if hits.size == 0:
        return np.zeros((n, n), dtype=int)
    views = np.where(hits >= 0, owner[np.maximum(hits, 0)], -1)  # LSH may find fewer than k
    views.sort(axis=1)
    # one vote per (descriptor, view): a descriptor with two hits in one view votes once
    first = np.ones(views.shape, dtype=bool)
    first[:, 1:] = views[:, 1:] != views[:, :-1]
    query = np.broadcast_to(owner[:, None], views.shape)
    keep = first & (views >= 0) & (views != query)
    count = np.bincount(query[keep] * n + views[keep], minlength=n * n).reshape(n, n)
    return count + count.T


def shortlist(count: np.ndarray, length: int, floor: int) -> np.ndarray:
    """``(n, n)`` symmetric mask of the pairs with at least ``floor`` votes that are among
    the ``length`` of most votes of either view (ties to the lower index), as image retrieval
    shortlists the images that go on to be verified."""
    n = len(count)
    order = np.lexsort((np.broadcast_to(np.arange(n), (n, n)), -count), axis=1)
    rank = np.empty_like(order)
    np.put_along_axis(rank, order, np.arange(n)[None, :].repeat(n, 0), 1)
    return (count >= max(floor, 1)) & ((rank < length) | (rank < length).T)

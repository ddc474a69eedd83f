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
matches only the pairs with at least ``graph.min_shared`` votes (:func:`framework.graph.overlaps`).

Two limits, both measured on the globe (``benchmarks/view_graph_scaling.py``): every
descriptor votes for some view, so a pair that shares nothing still gets about
``2 x features x neighbours / views`` chance votes, and the index leaves out pairs only when
that is below ``min_shared``; and where one feature is seen by more views than ``neighbours``
(a dense grid), the nearest views' descriptors crowd out the farther views', whose edges (few
shared features) then get fewer votes. Few neighbours leave out more pairs and risk more edges.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from framework.types import Features

#: FLANN's KD-tree index and how many leaves a query visits (per neighbour asked for)
KDTREE = {"algorithm": 1, "trees": 4}
CHECKS_PER_NEIGHBOUR = 4
#: FLANN's LSH index for binary descriptors
LSH = {"algorithm": 6, "table_number": 8, "key_size": 16, "multi_probe_level": 2}


def votes(features: Sequence[Features], norm: int, neighbours: int) -> np.ndarray:
    """``(n, n)`` symmetric votes between the views of ``features``: descriptors of view i
    whose ``neighbours`` nearest descriptors in the index include one of view j, plus those of
    view j with one of view i among theirs; the diagonal is 0."""
    n = len(features)
    owner = np.concatenate([np.full(len(f), v) for v, f in enumerate(features)]).astype(int)
    if n < 2 or len(owner) < 2:
        return np.zeros((n, n), dtype=int)
    descriptors = np.concatenate([f.descriptors for f in features])
    k = min(neighbours + 1, len(owner))  # the descriptor itself is its own nearest
    # FLANN's trees and hashes are random (OpenCV's global generator): seeded, the same views
    # give the same votes in every process
    cv2.setRNGSeed(0)
    if norm == cv2.NORM_L2:
        index = cv2.flann_Index(descriptors.astype(np.float32), KDTREE)
        checks = max(32, CHECKS_PER_NEIGHBOUR * k)
    else:
        index = cv2.flann_Index(np.ascontiguousarray(descriptors, dtype=np.uint8), LSH)
        checks = 0  # LSH: unused
    hits, _ = index.knnSearch(descriptors, k, params={"checks": checks})
    query = np.repeat(np.arange(len(owner)), k)
    found = hits.reshape(-1) >= 0  # LSH may find fewer than k
    query, hit_view = query[found], owner[hits.reshape(-1)[found]]
    other = owner[query] != hit_view
    # one vote per (descriptor, view): a descriptor with two hits in one view votes once
    code = np.unique(query[other] * n + hit_view[other])
    count = np.bincount(owner[code // n] * n + code % n, minlength=n * n).reshape(n, n)
    return count + count.T

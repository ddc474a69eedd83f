"""The descriptor index that chooses which pairs of views the view graph matches, and the
matcher's distance-matrix path it verifies them with."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from conftest import compose_config

from framework.cache import Cache
from framework.graph import candidate_pairs, overlaps
from framework.matching import Matcher, MatcherSettings, Neighbours, l2_distances
from framework.rig import Rig
from framework.schema import validate
from framework.teach_in import teach
from framework.types import Features, Intrinsics
from framework.view_index import votes


def features(descriptors: np.ndarray) -> Features:
    n = len(descriptors)
    rng = np.random.default_rng(n)
    return Features(rng.random((n, 2)) * 100, np.zeros(n), np.ones(n), descriptors)


@pytest.mark.parametrize("binary", [False, True])
def test_views_sharing_descriptors_get_two_votes_per_shared_one(binary):
    rng = np.random.default_rng(0)
    if binary:
        make, norm = (lambda k: rng.integers(0, 256, (k, 32)).astype(np.uint8)), cv2.NORM_HAMMING
    else:
        make, norm = (lambda k: rng.integers(0, 256, (k, 128)).astype(np.float32)), cv2.NORM_L2
    common = make(20)
    views = [features(np.vstack([common, make(40)])), features(np.vstack([make(40), common]))]
    views.append(features(make(60)))  # shares nothing
    count = votes(views, norm, neighbours=1)
    # each shared descriptor's nearest is its twin in the other view: 2 x 20 votes; every
    # other descriptor votes for the view of its nearest, whichever that is
    assert count[0, 1] == count[1, 0] >= 40
    assert count[0, 1] > max(count[0, 2], count[1, 2])
    assert np.all(np.diag(count) == 0) and count.sum() <= 2 * 160  # one vote per descriptor


def test_neighbour_table_is_opencvs_brute_force_ties_included():
    rng = np.random.default_rng(1)
    current = rng.integers(0, 3, (60, 128)).astype(np.float32)  # few values: many ties
    reference = np.vstack([current[:10], rng.integers(0, 3, (50, 128))]).astype(np.float32)
    reference[11] = reference[10]  # an exact duplicate in the reference
    table = Neighbours.of(l2_distances(current, reference))
    bf = cv2.BFMatcher(cv2.NORM_L2)
    knn = bf.knnMatch(current, reference, k=2)
    back = bf.match(reference, current)
    assert table.nearest.tolist() == [p[0].trainIdx for p in knn]
    assert table.first.tolist() == [p[0].distance for p in knn]
    assert table.second.tolist() == [p[1].distance for p in knn]
    assert table.back.tolist() == [m.trainIdx for m in back]


def test_match_both_is_match_in_both_directions():
    rng = np.random.default_rng(2)
    common = rng.integers(0, 256, (30, 128)).astype(np.float32)
    a = features(np.vstack([common, rng.integers(0, 256, (30, 128))]).astype(np.float32))
    b = features(np.vstack([rng.integers(0, 256, (20, 128)), common]).astype(np.float32))
    intrinsics = Intrinsics.from_fov(100, 100, 60.0)
    matcher = Matcher(cv2.NORM_L2, intrinsics, MatcherSettings(ransac_min=1000))
    forward, back = matcher.match_both(a, b, min_matches=5)
    assert len(forward) == 30
    assert forward.ref_index.tolist() == matcher.match(a, b).ref_index.tolist()
    assert back.ref_index.tolist() == matcher.match(b, a).ref_index.tolist()
    assert matcher.match_both(a, b, min_matches=31)[1] is None


@pytest.fixture(scope="module")
def small_globe(cache_dir):
    cfg = validate(
        compose_config(
            [
                "+experiment=sphere",
                "simulator.lat_step_deg=45",
                "simulator.lon_step_deg=45",
                "extractor.n_features=60",
                f"cache_dir={cache_dir}",
            ]
        )
    )
    with Rig.build(cfg) as rig:
        views = teach(rig, list(rig.sim.reference_grid()), Cache(cache_dir), 2)
        yield cfg, rig, views


def test_the_indexed_graph_has_the_edges_of_all_pairs(small_globe):
    cfg, rig, views = small_globe
    # 60 features a view, one neighbour per descriptor: the index leaves out most pairs (those
    # on opposite sides of the globe), yet no edge
    settings = (rig.matcher, rig.sim.intrinsics, cfg.criteria, cfg.graph.min_shared, 200)
    every = overlaps(views, *settings, method="all_pairs", neighbours=1)
    indexed = overlaps(views, *settings, method="flann", neighbours=1)
    n = len(views)
    assert len(candidate_pairs(views, cv2.NORM_L2, "flann", 5, 1)) < n * (n - 1) // 2 // 2
    assert len(every.edges) >= n
    assert np.array_equal(indexed.edges, every.edges)
    assert np.array_equal(indexed.f, every.f) and np.array_equal(indexed.c, every.c)
    i, j = every.edges.T
    assert np.array_equal(indexed.shared[i, j], every.shared[i, j])

"""The descriptor index that chooses which pairs of views the view graph matches, and the
matcher's distance-matrix path it verifies them with."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from conftest import compose_config

from framework import graph as graph_module
from framework.cache import Cache
from framework.graph import candidate_pairs, overlaps
from framework.matching import (
    FeatureBank,
    Matcher,
    MatcherSettings,
    Neighbours,
    _block_distances,
    _left,
    l2_distances,
    products,
)
from framework.rig import Rig
from framework.schema import validate
from framework.teach_in import teach
from framework.types import Features, Intrinsics
from framework.view_index import Index, shortlist, tally, votes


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


def _match_both_rows(matcher, feats, i, targets, min_matches):
    out = []
    for j in targets:
        forward, back = matcher.match_both(feats[j], feats[i], min_matches)
        out.append((len(forward), None if back is None else (forward, back)))
    return out


def _same_sets(a, b) -> bool:
    return all(
        np.array_equal(getattr(a, k), getattr(b, k))
        for k in ("positions", "angles", "scales", "ref_positions", "ref_index")
    )


@pytest.mark.parametrize(
    "case", ["sift", "sift_bfloat16", "halved", "min_shared_10", "no_vote", "not_mutual"]
)
def test_a_view_against_many_at_once_matches_as_pair_by_pair(small_globe, case):
    cfg, rig, views = small_globe
    feats = [v.features for v in views.values()]
    settings = MatcherSettings()
    min_matches = 10 if case == "min_shared_10" else 5
    if case == "halved":  # not integers: the float32 product, not the exact one
        feats = [Features(f.positions, f.angles, f.scales, f.descriptors * 0.5) for f in feats]
    if case == "no_vote":
        settings = MatcherSettings(consistency_deg=0.0)
    if case == "not_mutual":
        settings = MatcherSettings(mutual=False)
    # a view with one keypoint and one with none match nothing
    feats += [
        Features(
            *(
                x[:1]
                for x in (
                    feats[0].positions,
                    feats[0].angles,
                    feats[0].scales,
                    feats[0].descriptors,
                )
            )
        ),
        Features.empty(),
    ]
    matcher = Matcher(cv2.NORM_L2, rig.sim.intrinsics, settings)
    bank = FeatureBank.of(feats)
    n = len(feats)
    edges = 0
    rows = [(i, range(i + 1, n)) for i in range(n - 1)] + [(5, [0, 2, 7, 9, n - 1])]
    for i, targets in rows:
        expected = _match_both_rows(matcher, feats, i, targets, min_matches)
        got = matcher.match_many(
            feats[i], bank, targets, min_matches, block=4, bfloat16=case == "sift_bfloat16"
        )
        assert [c for c, *_ in got] == [c for c, _ in expected]
        for (_, forward, back), (_, sets) in zip(got, expected, strict=True):
            assert (forward is None) == (sets is None)
            if sets is not None:
                edges += 1
                assert _same_sets(forward, sets[0]) and _same_sets(back, sets[1])
    # the comparison covered edges, not only pairs that share nothing
    assert edges >= (1 if case == "min_shared_10" else 10)


def test_sift_distances_from_the_bfloat16_product_are_exact():
    rng = np.random.default_rng(3)
    a = rng.integers(0, 256, (70, 128)).astype(np.float32)
    b = rng.integers(0, 256, (90, 128)).astype(np.float32)
    assert np.array_equal(products(a, b, bfloat16=True), products(a, b))
    feats = [features(a), features(b)]
    bank = FeatureBank.of(feats)
    squared = l2_distances(a, b).astype(np.float64) ** 2
    for bfloat16 in (False, True):
        left = _left(feats[0])
        blocked = _block_distances(feats[0], left, bank, slice(1, 2), 4, bfloat16)[:, 0, :90]
        assert np.allclose(blocked, squared, rtol=1e-6)
        assert np.array_equal(np.sqrt(blocked), l2_distances(a, b))


def test_the_graph_matched_in_workers_is_the_graph_matched_here(small_globe, monkeypatch):
    cfg, rig, views = small_globe
    settings = (rig.matcher, rig.sim.intrinsics, cfg.criteria, cfg.graph.min_shared, 200)
    here = overlaps(views, *settings, method="all_pairs", neighbours=1)
    monkeypatch.setattr(graph_module, "SPREAD_PAIRS", 0)
    jobs = []

    def spread(fn, items):  # what parallel_map does with each item, in this process
        jobs.extend(items)
        return [fn(rig, item) for item in items]

    spread_out = overlaps(views, *settings, method="all_pairs", neighbours=1, spread=spread)
    assert len(jobs) > 1
    for name in ("shared", "edges", "f", "c"):
        assert np.array_equal(getattr(here, name), getattr(spread_out, name))
    # the vote, then the strongest partners' verification, in workers too
    strong = overlaps(views, *settings, "all_pairs", 1, strongest=3)
    strong_out = overlaps(views, *settings, "all_pairs", 1, spread=spread, strongest=3)
    assert {job[0].__name__ for job in jobs} == {"_match_rows", "_vote_rows"}
    for name in ("shared", "edges", "f", "c"):
        assert np.array_equal(getattr(strong, name), getattr(strong_out, name))


def test_the_vote_counts_at_least_the_matches_and_decides_the_pairs_below_the_floor(small_globe):
    _, rig, views = small_globe
    bank = FeatureBank.of([v.features for v in views.values()])
    floor = min(5, rig.matcher.settings.ransac_min)
    for i in range(0, len(views), 5):
        targets = [j for j in range(len(views)) if j != i]
        voted = rig.matcher.vote_many(bank.features(i), bank, targets)
        counts = [c for c, _, _ in rig.matcher.match_many(bank.features(i), bank, targets, 5)]
        assert np.all(voted >= counts)
        below = voted < floor
        assert np.array_equal(voted[below], np.asarray(counts)[below])


def test_the_graph_verifies_only_each_views_strongest_partners(small_globe):
    cfg, rig, views = small_globe
    settings = (rig.matcher, rig.sim.intrinsics, cfg.criteria, cfg.graph.min_shared, 200)
    every = overlaps(views, *settings, method="all_pairs", neighbours=1)
    n = len(views)
    # a bound no view reaches: the graph of every pair
    loose = overlaps(views, *settings, "all_pairs", 1, strongest=n)
    for name in ("shared", "edges", "f", "c"):
        assert np.array_equal(getattr(every, name), getattr(loose, name))
    k = 1
    strong = overlaps(views, *settings, "all_pairs", 1, strongest=k)
    assert 0 < len(strong.edges) < len(every.edges)
    # its edges are edges of every pair's graph, with their f and c
    index = {tuple(e): m for m, e in enumerate(every.edges.tolist())}
    for m, e in enumerate(strong.edges.tolist()):
        assert tuple(e) in index
        assert np.array_equal(strong.f[m], every.f[index[tuple(e)]])
        assert np.array_equal(strong.c[m], every.c[index[tuple(e)]])
    bank = FeatureBank.of([v.features for v in views.values()])
    voted = np.zeros((n, n), int)
    for i in range(n - 1):  # a pair's votes, counted from its lower view
        voted[i, i + 1 :] = rig.matcher.vote_many(bank.features(i), bank, range(i + 1, n))
    voted += voted.T
    for i in range(n):  # each view keeps the edges to its k partners of most votes
        top = sorted(range(n), key=lambda j: (-voted[i, j], j))[:k]
        for j in top:
            if every.shared[i, j] >= cfg.graph.min_shared:
                assert strong.shared[i, j] == every.shared[i, j]
    for i, j in strong.edges.tolist():  # ... and no others
        rank = [
            sorted(range(n), key=lambda q, a=a: (-voted[a, q], q)).index(b)
            for a, b in ((i, j), (j, i))
        ]
        assert min(rank) < k


def test_each_descriptor_votes_once_for_each_other_view_among_its_nearest():
    rng = np.random.default_rng(4)
    owner = np.repeat(np.arange(4), [5, 3, 0, 6])  # a view without keypoints too
    hits = rng.integers(-1, len(owner), (len(owner), 5))  # -1: the index found fewer
    expected = np.zeros((4, 4), int)
    for q, row in enumerate(hits):
        for view in {owner[h] for h in row if h >= 0} - {owner[q]}:
            expected[owner[q], view] += 1
    assert np.array_equal(tally(owner, hits, 4), expected + expected.T)


def test_the_index_is_the_same_in_every_process():
    rng = np.random.default_rng(5)
    descriptors = rng.integers(0, 256, (400, 128)).astype(np.float32)
    first = Index(descriptors, cv2.NORM_L2).nearest(6)
    cv2.randu(np.zeros((50, 50)), 0, 1)  # OpenCV's generator moved on, as in another process
    cv2.setRNGSeed(123)
    again = Index(descriptors, cv2.NORM_L2)
    assert np.array_equal(again.nearest(6), first)
    # a slice of the queries finds what the whole query found for it
    assert np.array_equal(again.nearest(6, (100, 250)), first[100:250])


def test_a_shortlist_keeps_each_views_partners_of_most_votes():
    count = np.array(
        [
            [0, 9, 7, 2, 0],
            [9, 0, 1, 6, 5],
            [7, 1, 0, 3, 3],
            [2, 6, 3, 0, 8],
            [0, 5, 3, 8, 0],
        ]
    )
    chosen = shortlist(count, 1, 1)
    # each view's top partner: 0-1, 1-0, 2-0, 3-4, 4-3
    assert {tuple(p) for p in np.argwhere(np.triu(chosen))} == {(0, 1), (0, 2), (3, 4)}
    assert np.array_equal(chosen, chosen.T)
    # the floor: pairs with fewer votes are out however few partners a view has
    assert not shortlist(count, 4, 4)[1, 2] and not shortlist(count, 4, 4)[0, 3]
    assert np.array_equal(shortlist(count, 4, 1), count >= 1)


def test_the_shortlisted_graph_in_workers_is_the_one_matched_here(small_globe, monkeypatch):
    cfg, rig, views = small_globe
    settings = (rig.matcher, rig.sim.intrinsics, cfg.criteria, cfg.graph.min_shared, 200)
    n = len(views)
    every = overlaps(views, *settings, method="all_pairs", neighbours=4)
    short = overlaps(views, *settings, "flann", 4, length=2)
    pairs = candidate_pairs(views, cv2.NORM_L2, "flann", 5, 4, length=2)
    assert n - 1 <= len(pairs) < n * (n - 1) // 2 // 2
    # it matched fewer pairs, and its edges are every pair's, with the same f and c
    assert np.count_nonzero(short.shared) < np.count_nonzero(every.shared)
    index = {tuple(e): m for m, e in enumerate(every.edges.tolist())}
    assert 0 < len(short.edges) <= len(every.edges)
    for m, e in enumerate(short.edges.tolist()):
        assert np.array_equal(short.f[m], every.f[index[tuple(e)]])
    monkeypatch.setattr(graph_module, "SPREAD_PAIRS", 0)
    jobs = []

    def spread(fn, items):  # what parallel_map does with each item, in this process
        jobs.extend(items)
        return [fn(rig, item) for item in items]

    out = overlaps(views, *settings, "flann", 4, spread=spread, length=2)
    assert "_nearest_rows" in {job[0].__name__ for job in jobs}
    for name in ("shared", "edges", "f", "c"):
        assert np.array_equal(getattr(short, name), getattr(out, name))


def test_auto_votes_on_every_pair_of_a_small_grid_and_shortlists_a_large_one(
    small_globe, monkeypatch
):
    cfg, rig, views = small_globe
    settings = (rig.matcher, rig.sim.intrinsics, cfg.criteria, cfg.graph.min_shared, 200)
    every = overlaps(views, *settings, method="all_pairs", neighbours=4)
    auto = overlaps(views, *settings, method="auto", neighbours=4, length=2)
    assert np.array_equal(auto.edges, every.edges)
    monkeypatch.setattr(graph_module, "INDEX_PAIRS", 10)  # the grid is large now
    short = overlaps(views, *settings, "flann", 4, length=2)
    auto = overlaps(views, *settings, method="auto", neighbours=4, length=2)
    assert np.array_equal(auto.shared, short.shared) and np.array_equal(auto.edges, short.edges)
    assert np.count_nonzero(short.shared) < np.count_nonzero(every.shared)  # fewer pairs matched


def test_the_graph_of_confirmed_matches_keeps_the_edges_the_taught_depths_confirm(small_globe):
    cfg, rig, views = small_globe
    settings = (rig.matcher, rig.sim.intrinsics, cfg.criteria, cfg.graph.min_shared, 200)
    every = overlaps(views, *settings, method="all_pairs", neighbours=1)

    def edges(o) -> set:
        return {tuple(e) for e in o.edges.tolist()}

    # any tolerance: only the matches whose point would lie behind the other camera go
    loose = overlaps(views, *settings, "all_pairs", 1, reprojection_px=1e6)
    assert edges(loose) <= edges(every) and len(loose.edges) >= 0.85 * len(every.edges)
    # the depths triangulated at teach-in confirm most of the globe's matches within 20 px
    checked = overlaps(views, *settings, "all_pairs", 1, reprojection_px=20.0)
    assert edges(checked) <= edges(loose) and len(checked.edges) >= 0.85 * len(every.edges)
    index = {tuple(e): m for m, e in enumerate(every.edges.tolist())}
    changed = sum(
        not np.array_equal(checked.f[m], every.f[index[tuple(e)]])
        for m, e in enumerate(checked.edges.tolist())
    )
    assert changed < len(checked.edges)  # edges whose matches all hold keep their f(I)
    # a tolerance below the depths' precision leaves out edges
    tight = overlaps(views, *settings, "all_pairs", 1, reprojection_px=0.05)
    assert len(tight.edges) < len(checked.edges)


def test_each_edge_says_where_the_taught_geometry_puts_its_matches(small_globe):
    cfg, rig, views = small_globe
    settings = (rig.matcher, rig.sim.intrinsics, cfg.criteria, cfg.graph.min_shared, 200)
    every = overlaps(views, *settings, method="all_pairs", neighbours=1)
    px = every.reprojection
    assert px.shape == (len(every.edges),) and np.all(px >= 0)
    # a true overlap's matches land within a few pixels; the graph's edges are mostly true
    assert np.median(px) < 3.0
    # the edges a tolerance of 20 px keeps lose their far matches, so their medians drop
    checked = overlaps(views, *settings, "all_pairs", 1, reprojection_px=20.0)
    assert np.all(checked.reprojection <= 20.0)

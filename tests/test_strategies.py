"""The switching strategies on constructed graphs, match counts and costs."""

from __future__ import annotations

import pytest
from strategy_fixtures import Scene, chain_graph, matched

from framework.errors import ConfigError
from plugins.strategies.cost_optimal import CostOptimalConfig, CostOptimalStrategy, score
from plugins.strategies.distance import DistanceConfig, DistanceStrategy
from plugins.strategies.fixed import FixedStrategy
from plugins.strategies.static import StaticStrategy

IDS = ["s", "a", "b", "g"]
# s - a - g and s - b - g: two routes of equal length
POSITIONS = [(0, 0, 0), (1, 1, 0), (1, -1, 0), (2, 0, 0)]


def diamond(cost_a=10.0, cost_b=10.0) -> Scene:
    graph = chain_graph(
        IDS, {("s", "a"): cost_a, ("s", "b"): cost_b, ("a", "g"): cost_a, ("b", "g"): cost_b}, "g"
    )
    return Scene(IDS, POSITIONS, graph, "g")


def test_hysteresis_stops_a_two_view_flip_flop():
    scene = diamond(cost_b=9.0)  # b a little nearer the goal: a switch there is progress
    scene.counts.update(s=40, a=30, b=30)
    scene.estimator.costs.update(s=50.0, a=5.0, b=6.0)
    strategy = CostOptimalStrategy(CostOptimalConfig(every=5, confirmations=2, neighbourhood=0))
    current = strategy.start(scene.nav)
    assert current == "a"
    # a and b take turns at being best, evaluation after evaluation: no switch ever happens
    for k, it in enumerate(range(5, 60, 5)):
        scene.estimator.costs.update(a=9.0, b=4.0) if k % 2 == 0 else scene.estimator.costs.update(
            a=4.0, b=9.0
        )
        assert strategy.select(scene.observe(it, current)) == current
    scene.estimator.costs.update(a=4.0, b=9.0)
    assert strategy.select(scene.observe(60, current)) == "a"
    # b better twice in a row: switch on the second
    scene.estimator.costs.update(a=9.0, b=4.0)
    assert strategy.select(scene.observe(65, current)) == "a"
    assert strategy.select(scene.observe(70, current)) == "b"


def test_cost_optimal_leaves_a_settled_view_whose_plan_is_out_of_sight():
    """The cheapest path from a goes on to g, but g is not visible from a (below
    min_matches); b, visible, scores worse than staying. Unsettled the strategy waits at a;
    settled there, it moves on to b in that very cycle instead of waiting for ever."""
    scene = diamond(cost_a=5.0, cost_b=30.0)
    scene.counts.update(s=0, a=200, b=30, g=3)
    scene.estimator.costs.update(a=0.5, b=20.0)
    strategy = CostOptimalStrategy(CostOptimalConfig(every=5, confirmations=2, neighbourhood=0))
    assert strategy.start(scene.nav) == "a"
    for it in (5, 10, 15):
        assert strategy.select(scene.observe(it, "a", settled=False)) == "a"
    assert strategy.select(scene.observe(17, "a", settled=True)) == "b"


def test_cost_optimal_settled_takes_the_planned_edge_the_online_estimate_filters_out():
    """Settled at a, whose planned next view g shares enough features but whose online
    estimate says it will not converge (noise of a five-match set), the strategy takes the
    teach-in's edge a -> g: not the way back to s, the only other candidate, which on the
    globe began a limit cycle s -> a -> s -> a."""
    graph = chain_graph(["s", "a", "g"], {("s", "a"): 10.0, ("a", "g"): 10.0}, "g")
    scene = Scene(["s", "a", "g"], [(0, 0, 0), (1, 0, 0), (2, 0, 0)], graph, "g")
    scene.counts.update(s=40, a=200, g=5)
    scene.estimator.costs.update(s=10.0, a=0.5, g=float("inf"))
    strategy = CostOptimalStrategy(CostOptimalConfig(neighbourhood=0))
    assert strategy.start(scene.nav) == "a"
    assert strategy.select(scene.observe(10, "a", settled=False)) == "a"
    assert strategy.select(scene.observe(12, "a", settled=True)) == "g"
    # with the image sharing fewer than the candidate threshold, the plan's view is no option
    again = CostOptimalStrategy(CostOptimalConfig(neighbourhood=0))
    assert again.start(scene.nav) == "a"
    scene.counts.update(g=4)
    assert again.select(scene.observe(12, "a", settled=True)) == "s"
    # nor is a transition that failed in this run
    scene.counts.update(g=5)
    scene.nav.failed.add(("a", "g"))
    assert again.select(scene.observe(13, "a", settled=True)) == "s"


def test_cost_optimal_settled_replans_round_an_edge_its_own_image_cannot_start():
    """Settled at a, whose plan goes on to g over an edge the image shares too few features
    with (4): the best of the rest would be s, further from the goal, and from s the plan
    leads back to a (on the relief-map globe such a cycle took 1099 cycles). The edge a -> g
    leaves the run's graph instead, the plan goes round through b, and b is taken."""
    ids = ["s", "a", "b", "g"]
    costs = {("s", "a"): 10.0, ("a", "g"): 10.0, ("a", "b"): 15.0, ("b", "g"): 15.0}
    graph = chain_graph(ids, costs, "g")
    scene = Scene(ids, [(0, 0, 0), (1, 0, 0), (1, 1, 0), (2, 0, 0)], graph, "g")
    scene.counts.update(s=40, a=200, b=30, g=4)
    scene.estimator.costs.update(s=10.0, a=0.5, b=60.0, g=10.0)  # online, s scores better
    strategy = CostOptimalStrategy(CostOptimalConfig(neighbourhood=0))
    assert strategy.start(scene.nav) == "a"
    assert graph.path("a") == ["a", "g"]
    assert strategy.select(scene.observe(12, "a", settled=True)) == "b"
    assert ("a", "g") in scene.nav.failed and graph.path("a") == ["a", "b", "g"]


def test_cost_optimal_never_switches_back_to_more_cost_to_go():
    """Just after the switch s -> a the camera is still near s: online, s looks cheap and a
    dear, more than the edge s -> a the plan costed. Scored, s wins (even with its cost-to-go
    doubled for its extra node); it is not taken, as a switch must lower the cost-to-go: the
    online and the teach-in estimates of one transition disagreeing drove a limit cycle
    lat-60_lon+000 <-> lat-60_lon-060 on the globe, a switch every ten cycles."""
    graph = chain_graph(["s", "a", "g"], {("s", "a"): 10.0, ("a", "g"): 10.0}, "g")
    scene = Scene(["s", "a", "g"], [(0, 0, 0), (1, 0, 0), (2, 0, 0)], graph, "g")
    scene.counts.update(s=100, a=20, g=0)
    scene.estimator.costs.update(s=1.0, a=40.0)
    strategy = CostOptimalStrategy(CostOptimalConfig(neighbourhood=0))
    strategy.start(scene.nav)
    assert [strategy.select(scene.observe(it, "a")) for it in (5, 10, 15, 20)] == ["a"] * 4
    # the paper's rule alone (no progress test) would have gone back
    cands = {c.view: c for c in scene.nav.candidates(None, ["s", "a"])}
    assert score(scene.nav, cands["s"], "relative", "a") < score(
        scene.nav, cands["a"], "relative", "a"
    )
    paper = CostOptimalStrategy(CostOptimalConfig(neighbourhood=0, progress=False))
    paper.start(scene.nav)
    assert [paper.select(scene.observe(it, "a")) for it in (5, 10)] == ["a", "s"]


def test_cost_optimal_evaluates_only_every_fifth_cycle():
    scene = diamond()
    scene.counts.update(s=40, a=30, b=30, g=10)
    scene.estimator.costs.update(s=50.0, a=5.0, b=6.0, g=3.0)
    strategy = CostOptimalStrategy(CostOptimalConfig(every=5, neighbourhood=0))
    current = strategy.start(scene.nav)
    assert current == "g"  # the goal itself is visible and cheapest
    scene.estimator.costs.update(g=500.0)
    for it in (1, 2, 3, 4, 6, 7):
        assert strategy.select(scene.observe(it, current)) == current


def test_cost_to_go_weighted_by_hops_prefers_views_nearer_the_goal():
    # s: 2 hops to the goal; a: 1 hop. Same estimated cost to reach either.
    scene = diamond(cost_a=10.0, cost_b=10.0)
    scene.counts.update(s=40, a=40, b=0)
    scene.estimator.costs.update(s=1.0, a=12.0)
    hops = CostOptimalStrategy(CostOptimalConfig(weighting="hops", neighbourhood=0))
    relative = CostOptimalStrategy(CostOptimalConfig(weighting="relative", neighbourhood=0))
    flat = CostOptimalStrategy(CostOptimalConfig(weighting="none", neighbourhood=0))
    # s: 1 + 2 x 20 = 41 against a: 12 + 1 x 10 = 22 (hops); s: 1 + 20 = 21 < 22 (none);
    # relative to s, where the camera is: s: 1 + 20 = 21 against a: 12 + 10 / 2 = 17
    assert hops.start(scene.nav) == "a"
    assert relative.start(scene.nav) == "a"
    assert flat.start(scene.nav) == "s"


def test_relative_weighting_does_not_trade_a_poor_transition_for_a_node():
    # from s (2 nodes to the goal), a is one node nearer but its transition is dear (25):
    # hops takes it anyway (25 + 1 x 10 < 1 + 2 x 20), relative stays (25 + 5 > 1 + 20)
    scene = diamond(cost_a=10.0, cost_b=10.0)
    scene.counts.update(s=40, a=40, b=0)
    scene.estimator.costs.update(s=1.0, a=25.0)
    hops = CostOptimalStrategy(CostOptimalConfig(weighting="hops", neighbourhood=0))
    relative = CostOptimalStrategy(CostOptimalConfig(weighting="relative", neighbourhood=0))
    assert hops.start(scene.nav) == "a"
    assert relative.start(scene.nav) == "s"


def test_cost_optimal_stays_on_the_goal_once_there():
    scene = diamond()
    scene.counts.update(s=40, a=30, b=30, g=30)
    scene.estimator.costs.update(s=50.0, a=5.0, b=6.0, g=3.0)
    strategy = CostOptimalStrategy(CostOptimalConfig(every=5, neighbourhood=0))
    assert strategy.start(scene.nav) == "g"
    # the goal's estimate turns bad (a noisy settled image), a looks cheaper twice: stay
    scene.estimator.costs.update(g=500.0, a=1.0)
    assert [strategy.select(scene.observe(it, "g")) for it in (5, 10, 15)] == ["g"] * 3


def test_views_with_fewer_than_n_min_matches_are_not_candidates():
    scene = diamond()
    scene.counts.update(s=40, a=4, b=30, g=4)
    scene.estimator.costs.update(s=50.0, a=0.0, b=6.0, g=0.0)
    strategy = CostOptimalStrategy(CostOptimalConfig(neighbourhood=0))
    assert strategy.start(scene.nav) == "b"


def test_cost_optimal_needs_the_minimal_number_of_matches():
    # a is the cheapest candidate but seen with 12 matches: with min_matches 20 b is taken,
    # with none (n_min, 5 here) a is
    scene = diamond(cost_a=9.0)
    scene.counts.update(s=40, a=12, b=30, g=4)
    scene.estimator.costs.update(s=50.0, a=1.0, b=6.0)
    strict = CostOptimalStrategy(CostOptimalConfig(neighbourhood=0, min_matches=20))
    assert strict.start(scene.nav) == "b"
    assert CostOptimalStrategy(CostOptimalConfig(neighbourhood=0)).start(scene.nav) == "a"
    # seen with 20 from b, a becomes a candidate again and wins twice
    scene.counts.update(a=20)
    assert [strict.select(scene.observe(it, "b")) for it in (5, 10)] == ["b", "a"]


def test_views_predicted_not_to_converge_are_not_candidates():
    scene = diamond()
    scene.counts.update(s=40, a=30, b=30)
    scene.estimator.costs.update(s=50.0, a=float("inf"), b=float("inf"))
    strategy = CostOptimalStrategy(CostOptimalConfig(neighbourhood=0))
    current = strategy.start(scene.nav)
    assert current == "s"
    # a and b are nearer the goal but their transitions are predicted to fail: no switch
    for it in range(5, 40, 5):
        assert strategy.select(scene.observe(it, current)) == "s"
    scene.estimator.costs.update(b=6.0)
    assert [strategy.select(scene.observe(it, current)) for it in (40, 45)] == ["s", "b"]


def test_static_follows_its_path_and_waits_for_convergence():
    scene = diamond(cost_a=5.0, cost_b=10.0)
    scene.counts.update(s=40, a=10, b=40)
    scene.estimator.costs.update(s=1.0, a=30.0, b=2.0)
    strategy = StaticStrategy()
    assert strategy.start(scene.nav) == "s"
    assert strategy.path == ["s", "a", "g"]  # Dijkstra: 5 + 5 < 10 + 10
    for it in range(1, 30):
        assert strategy.select(scene.observe(it, "s", settled=False)) == "s"
    assert strategy.select(scene.observe(30, "s", settled=True)) == "a"
    assert strategy.select(scene.observe(31, "a", settled=False)) == "a"
    assert strategy.select(scene.observe(40, "a", settled=True)) == "g"
    assert strategy.select(scene.observe(50, "g", settled=True)) == "g"


def test_distance_ignores_feature_quality():
    scene = diamond()
    scene.nav.estimator = None  # it needs none
    scene.counts.update(s=200, a=5, b=150, g=0)
    # b is much better supported, a is nearer the goal by a hair: distance takes a
    scene.nav.views["a"].pose[:3, 3] = (1.0, 0.99, 0.0)
    strategy = DistanceStrategy(DistanceConfig(every=5, neighbourhood=0))
    assert strategy.start(scene.nav) == "a"
    scene.counts.update(g=5)
    assert strategy.select(scene.observe(3, "a")) == "a"  # not an evaluation cycle
    assert strategy.select(scene.observe(5, "a")) == "g"


def test_distance_never_moves_away_from_the_goal():
    scene = diamond()
    scene.nav.estimator = None
    scene.counts.update(s=200, a=50, b=50, g=0)
    strategy = DistanceStrategy(DistanceConfig(every=1, neighbourhood=0))
    current = strategy.start(scene.nav)
    assert current in ("a", "b")
    scene.counts.update(a=0, b=0, s=300)
    assert strategy.select(scene.observe(1, current)) == current


def dead_end() -> Scene:
    """s - a - b - g along the top, and d below s and nearer the goal in a straight line, but
    joined only to s (the bottom of the cylinder's feature-poor stretch)."""
    ids = ["s", "a", "b", "g", "d"]
    positions = [(0, 1, 0), (1, 1, 0), (2, 1, 0), (3, 0, 0), (1.5, 0, 0)]
    pairs = {("s", "a"): 1.0, ("a", "b"): 1.0, ("b", "g"): 1.0, ("s", "d"): 1.0}
    return Scene(ids, positions, chain_graph(ids, pairs, "g"), "g")


@pytest.mark.parametrize("metric, first", [("path", "a"), ("straight", "d")])
def test_distance_along_the_view_graph_avoids_a_dead_end(metric, first):
    scene = dead_end()
    scene.nav.estimator = None
    scene.counts.update(s=200, a=50, d=50)
    strategy = DistanceStrategy(DistanceConfig(every=1, neighbourhood=1, metric=metric))
    assert strategy.start(scene.nav) == first
    if metric == "straight":  # at d nothing nearer the goal is in sight: stuck for good
        scene.counts.update(s=50, a=0, b=0, d=200)
        assert strategy.select(scene.observe(1, "d", settled=True)) == "d"


def test_distance_needs_the_minimal_number_of_matches():
    scene = diamond()
    scene.nav.estimator = None
    scene.counts.update(s=200, a=12, b=30, g=0)
    # a is nearer the goal but seen with 12 matches: below min_matches, b is taken
    scene.nav.views["a"].pose[:3, 3] = (1.0, 0.99, 0.0)
    strategy = DistanceStrategy(DistanceConfig(every=1, neighbourhood=0, min_matches=20))
    assert strategy.start(scene.nav) == "b"


def test_distance_settled_short_of_the_goal_takes_the_view_the_graph_floor_sees():
    """Settled at b with the goal seen by fewer than min_matches (but the graph's n_min)
    features: unsettled it waits, settled it moves on to the goal instead of staying until
    the stall rule fires (a globe pair timed out so, 1500 cycles)."""
    scene = diamond()
    scene.nav.estimator = None
    scene.counts.update(s=200, a=0, b=60, g=8)
    strategy = DistanceStrategy(DistanceConfig(every=1, neighbourhood=0, min_matches=15))
    assert strategy.start(scene.nav) == "b"
    assert strategy.select(scene.observe(5, "b", settled=False)) == "b"
    assert strategy.select(scene.observe(7, "b", settled=True)) == "g"
    # below n_min (5) even the settled camera does not go
    scene.counts.update(g=4)
    assert strategy.select(scene.observe(9, "b", settled=True)) == "b"


def test_distance_starts_on_the_graph_floor_where_no_view_shows_min_matches():
    """A start image sharing fewer than min_matches features with every view (sky above a
    strip of scenery) starts at the view nearest the goal it shares n_min with; below n_min
    everywhere, the run has no start view."""
    scene = diamond()
    scene.nav.estimator = None
    scene.counts.update(s=8, a=0, b=6, g=0)
    strategy = DistanceStrategy(DistanceConfig(every=1, neighbourhood=0, min_matches=15))
    assert strategy.start(scene.nav) == "b"
    scene.counts.update(s=4, b=4)
    with pytest.raises(RuntimeError, match="shares 5 features"):
        strategy.start(scene.nav)


def test_distance_rejects_an_unknown_metric():
    with pytest.raises(ConfigError, match="strategy.metric: 'euclid'; allowed: path, straight"):
        DistanceStrategy(DistanceConfig(metric="euclid"))


def test_fixed_servoes_to_the_goal_only():
    scene = diamond()
    strategy = FixedStrategy()
    assert strategy.views_needed("g", IDS) == ["g"]
    assert strategy.start(scene.nav) == "g"
    assert strategy.select(scene.observe(5, "g", settled=True)) == "g"


def test_no_visible_view_is_reported():
    scene = diamond()
    with pytest.raises(RuntimeError, match="no reference view"):
        CostOptimalStrategy(CostOptimalConfig()).start(scene.nav)


def test_a_start_below_the_candidate_threshold_says_the_threshold():
    # (distance starts on the graph's floor instead: the test above)
    strategy = CostOptimalStrategy(CostOptimalConfig(neighbourhood=0, min_matches=20))
    scene = diamond()
    scene.counts.update(s=19, a=12, b=15, g=0)
    with pytest.raises(RuntimeError, match="shares 20 features with the start image"):
        strategy.start(scene.nav)


def test_a_cycle_matches_a_bounded_number_of_views_those_sharing_most():
    # a hub with 40 neighbours (a dense grid): only the 8 sharing the most features with it
    # are matched, whatever the density, and the hub itself
    ids = ["hub"] + [f"v{k:02d}" for k in range(40)]
    graph = chain_graph(ids, {("hub", v): 10.0 for v in ids[1:]}, "v00")
    for k in range(40):
        graph.shared[0, k + 1] = graph.shared[k + 1, 0] = 5 + (k * 7) % 40  # all different
    scene = Scene(ids, [(k, 0, 0) for k in range(len(ids))], graph, "v00")
    matched_views: list[str] = []
    scene.nav.match = lambda features, vid: matched_views.append(vid) or matched(20)
    scene.estimator.costs = {v: 5.0 for v in ids}
    assert len(scene.nav.around("hub", 1)) == 41  # no bound
    scene.nav.most = 9
    around = scene.nav.around("hub", 1)
    best = sorted(ids[1:], key=lambda v: -graph.shared[0, ids.index(v)])[:8]
    assert set(around) == {"hub", *best}
    strategy = CostOptimalStrategy(CostOptimalConfig(progress=False))
    strategy.start(scene.nav)
    matched_views.clear()
    strategy.select(scene.observe(5, "hub"))
    assert 0 < len(matched_views) <= 9 and set(matched_views) <= set(around)

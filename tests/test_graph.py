"""The view graph: edges, costs, Dijkstra on a small grid."""

from __future__ import annotations

import numpy as np
import pytest
from strategy_fixtures import chain_graph

from framework.geometry import make_pose, transfer
from framework.graph import Overlaps, TaughtGeometry, ViewGraph
from framework.types import Features, MatchedSet, ReferenceView


def grid_graph(rows: int, cols: int, cost=lambda a, b: 10.0, goal=None) -> ViewGraph:
    ids = [f"r{r}c{c}" for r in range(rows) for c in range(cols)]
    pairs = {}
    for r in range(rows):
        for c in range(cols):
            if c + 1 < cols:
                pairs[(f"r{r}c{c}", f"r{r}c{c + 1}")] = cost((r, c), (r, c + 1))
            if r + 1 < rows:
                pairs[(f"r{r}c{c}", f"r{r + 1}c{c}")] = cost((r, c), (r + 1, c))
    return chain_graph(ids, pairs, goal or ids[-1])


def test_dijkstra_cost_to_go_hops_and_path_on_a_grid():
    g = grid_graph(3, 4)
    assert g.cost_to_go["r2c3"] == 0.0
    assert g.cost_to_go["r0c0"] == pytest.approx(50.0)  # 5 edges of 10
    assert g.hops("r0c0") == 5
    path = g.path("r0c0")
    assert path[0] == "r0c0" and path[-1] == "r2c3" and len(path) == 6


def test_dijkstra_takes_the_cheap_detour():
    # the middle row is expensive to cross (a feature-poor region): the path goes around it
    def cost(a, b):
        return 100.0 if 1 in (a[0], b[0]) and a[1] in (1, 2) and b[1] in (1, 2) else 10.0

    g = grid_graph(3, 4, cost, goal="r1c3")
    path = g.path("r1c0")
    assert not {"r1c1", "r1c2"} & set(path)


def test_edges_need_min_shared_features_and_unreached_views_are_known():
    ids = ["a", "b", "c", "d"]
    shared = np.array([[0, 30, 0, 0], [30, 0, 4, 0], [0, 4, 0, 50], [0, 0, 50, 0]])
    # as overlaps() would keep them: only pairs with >= 5 shared features become edges
    edges = np.array([[0, 1], [1, 0], [2, 3], [3, 2]])
    o = Overlaps(ids, shared, edges, np.zeros((4, 6)), np.zeros((4, 7)))
    g = ViewGraph(o, np.array([5.0, 6.0, 7.0, 8.0]), goal="d")
    assert g.reachable("c") and not g.reachable("a") and not g.reachable("b")
    assert g.neighbours("b") == ["a"]
    assert g.edge_cost("a", "b") == 5.0 and g.edge_cost("b", "a") == 6.0
    with pytest.raises(KeyError, match="no path from a"):
        g.path("a")


def _aliased(alias_px: float, through_b: bool = True) -> ViewGraph:
    """a, b, c in a row (goal c) and a cheap a -> c whose matches the taught geometry puts
    300 px off: repeated texture, two views apart."""
    ids = ["a", "b", "c"]
    shared = np.array([[0, 40, 12], [40, 0, 40], [12, 40, 0]]) * (1 if through_b else 0)
    if not through_b:
        shared[0, 2] = shared[2, 0] = 12
    edges = np.array([[0, 1], [1, 2], [0, 2]] if through_b else [[0, 2]])
    px = np.array([1.0, 1.5, 300.0] if through_b else [300.0])
    o = Overlaps(ids, shared, edges, np.zeros((len(edges), 6)), np.zeros((len(edges), 7)), px)
    costs = np.array([20.0, 20.0, 10.0] if through_b else [10.0])
    return ViewGraph(o, costs, goal="c", alias_px=alias_px)


def test_repeated_texture_is_no_edge():
    assert _aliased(0.0).path("a") == ["a", "c"]  # the paper's count: the false shortcut
    g = _aliased(50.0)
    assert g.path("a") == ["a", "b", "c"] and g.aliases == {("a", "c")}
    from framework.scene import unreachable

    assert not g.g.has_edge("a", "c") and g.estimates[("a", "c")][0] == 12  # still shown
    # joined by repeated texture alone: not connected, and the message says why
    lone = _aliased(50.0, through_b=False)
    why, connected = unreachable(lone, ["a"], 5)
    assert not connected and "(repeated texture left out)" in why


def test_directed_costs_are_used_towards_the_goal():
    ids = ["a", "b"]
    o = Overlaps(
        ids,
        np.array([[0, 9], [9, 0]]),
        np.array([[0, 1], [1, 0]]),
        np.zeros((2, 6)),
        np.zeros((2, 7)),
    )
    g = ViewGraph(o, np.array([3.0, 30.0]), goal="b")
    assert g.cost_to_go["a"] == 3.0  # a -> b, not b -> a


def test_neighbourhood_radius():
    g = grid_graph(3, 3)
    assert set(g.neighbourhood("r1c1", 1)) == {"r1c1", "r0c1", "r2c1", "r1c0", "r1c2"}
    assert len(g.neighbourhood("r0c0", 0)) == 9


def test_a_direction_predicted_not_to_converge_has_no_edge():
    ids = ["a", "b", "c"]
    shared = np.array([[0, 30, 30], [30, 0, 30], [30, 30, 0]])
    edges = np.array([[0, 2], [0, 1], [1, 2]])
    o = Overlaps(ids, shared, edges, np.zeros((3, 6)), np.zeros((3, 7)))
    # a -> c is short but the estimator says it does not converge: the route goes through b
    g = ViewGraph(o, np.array([np.inf, 10.0, 10.0]), goal="c")
    assert not g.g.has_edge("a", "c")
    assert g.path("a") == ["a", "b", "c"] and g.cost_to_go["a"] == 20.0


# ----------------------------------------------------------------------- the one edge rule


def scene_graph(shared_pairs, estimates, goal, min_shared=5):
    """A constructed scene: the shared counts of some pairs; every pair sharing >= min_shared
    is a candidate edge (both ways), costed from ``estimates[(a, b)] = (time, success)``
    through the planner's expected cost (failures waste the 80-iteration budget)."""
    from framework.estimator import Estimate

    ids = sorted({v for pair in shared_pairs for v in pair})
    index = {v: i for i, v in enumerate(ids)}
    n = len(ids)
    shared = np.zeros((n, n), dtype=int)
    for (a, b), s in shared_pairs.items():
        shared[index[a], index[b]] = shared[index[b], index[a]] = s
    edges = [(i, j) for i in range(n) for j in range(n) if i != j and shared[i, j] >= min_shared]
    m = len(edges)
    overlaps = Overlaps(
        ids, shared, np.array(edges).reshape(-1, 2), np.zeros((m, 6)), np.zeros((m, 7))
    )
    time, success = zip(*(estimates[ids[i], ids[j]] for i, j in edges), strict=True)
    est = Estimate(np.array(time, float), np.array(success, float), failure_cost=80.0)
    return ViewGraph(overlaps, est.expected, goal, est.success)


def both_ways(table):
    return {**table, **{(b, a): v for (a, b), v in table.items()}}


def test_an_unreliable_shortcut_costs_more_than_a_reliable_detour():
    # s -> g directly shares 6 features (20 iterations, 20 % success); through m, 60 each way
    graph = scene_graph(
        {("s", "g"): 6, ("s", "m"): 60, ("m", "g"): 60},
        both_ways({("s", "g"): (20.0, 0.2), ("s", "m"): (30.0, 0.95), ("m", "g"): (30.0, 0.95)}),
        goal="g",
    )
    # the shortcut is an edge (>= 5 shared: the paper's floor) at its expected cost ...
    assert graph.edge_cost("s", "g") == pytest.approx(20.0 + 80.0 * 0.8 / 0.2)
    # ... but the plan takes the detour, and the shortcut stays for when nothing else is left
    assert graph.path("s") == ["s", "m", "g"]
    graph.forbid("s", "m")
    assert graph.path("s") == ["s", "g"]


def test_a_chain_of_five_shared_features_is_reachable():
    graph = scene_graph(
        {("s", "m"): 5, ("m", "g"): 5},
        both_ways({("s", "m"): (40.0, 0.3), ("m", "g"): (40.0, 0.3)}),
        goal="g",
    )
    assert graph.reachable("s")
    assert graph.estimates["s", "m"][:2] == (5, pytest.approx(0.3))


def test_the_unreachable_error_names_the_break_in_the_chain():
    from framework.scene import unreachable

    graph = scene_graph(
        {("a", "b"): 30, ("b", "c"): 3, ("c", "d"): 40, ("a", "d"): 1},
        both_ways({("a", "b"): (10.0, 0.9), ("c", "d"): (10.0, 0.9)}),
        goal="d",
    )
    assert not graph.reachable("a")
    msg, connected = unreachable(graph, ["a"], 5)
    assert not connected
    assert "no chain of views sharing >= 5 features joins the start's 2 views" in msg
    assert "the best pair across the break, b and c, shares 3" in msg


def test_the_unreachable_error_names_the_edges_the_estimator_rules_out():
    from framework.scene import unreachable

    graph = scene_graph(
        {("a", "b"): 30, ("b", "c"): 9},
        both_ways({("a", "b"): (10.0, 0.9), ("b", "c"): (10.0, 0.0)}),
        goal="c",
    )
    assert not graph.reachable("a")
    msg, connected = unreachable(graph, ["a"], 5)
    assert connected
    assert "the estimator rules out b -> c (9 shared, estimated success 0.00)" in msg


def test_candidates_need_the_estimated_success():
    from strategy_fixtures import Scene

    from framework.estimator import Estimate, Estimator

    class Table(Estimator):
        def estimate(self, f, c, starts=None):
            p = {"a": 0.9, "b": 0.3}
            return Estimate(np.full(len(starts), 10.0), np.array([p[s.target] for s in starts]))

    graph = chain_graph(["a", "b"], {("a", "b"): 10.0}, "b")
    scene = Scene(["a", "b"], [(0, 0, 0), (1, 0, 0)], graph, "b")
    scene.counts.update(a=30, b=30)
    scene.nav.estimator = Table()
    assert {c.view for c in scene.nav.candidates(None, ["a", "b"])} == {"a", "b"}
    scene.nav.min_success = 0.5
    assert [c.view for c in scene.nav.candidates(None, ["a", "b"])] == ["a"]


def _view(vid: str, pose: np.ndarray, positions: np.ndarray, depths) -> ReferenceView:
    n = len(positions)
    features = Features(positions, np.zeros(n), np.ones(n), np.zeros((n, 128), np.float32))
    return ReferenceView(vid, pose, np.zeros((2, 2, 3), np.uint8), features, depths=depths)


def test_the_taught_geometry_keeps_matches_the_depths_confirm_and_drops_repeated_texture():
    rng = np.random.default_rng(0)
    # two cameras 0.3 apart along x, both looking along +z at a wall at depth 2
    ref_pose, pose = np.eye(4), make_pose(np.eye(3), [0.3, 0.0, 0.0])
    ref_positions = rng.uniform(-0.3, 0.3, (12, 2))
    depths = np.full(12, 2.0)
    seen = transfer(ref_positions, depths, ref_pose, pose)
    assert np.allclose(seen, ref_positions - [0.15, 0.0])  # x shifts by t / Z
    # 8 true matches, and 4 of a pattern repeated 0.2 further along the epipolar line (x)
    positions = seen.copy()
    positions[8:, 0] += 0.2
    views = [_view("a", pose, positions, None), _view("b", ref_pose, ref_positions, depths)]
    zeros, ones = np.zeros(12), np.ones(12)
    m = MatchedSet(positions, zeros, ones, ref_positions, zeros, ones, np.arange(12))
    geometry = TaughtGeometry.of(views, tolerance=0.01)
    kept = geometry.consistent(m, current=0, reference=1)
    assert kept.ref_index.tolist() == list(range(8))
    # a reference view without depths cannot be checked: everything stays
    assert len(geometry.consistent(m, current=1, reference=0)) == 12
    # a point behind the other camera is no match
    behind = TaughtGeometry.of(
        [_view("a", make_pose(np.diag([1.0, -1.0, -1.0]), [0, 0, 0]), positions, None), views[1]],
        tolerance=10.0,
    )
    assert len(behind.consistent(m, 0, 1)) == 0

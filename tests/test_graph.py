"""The view graph: edges, costs, Dijkstra on a small grid."""

from __future__ import annotations

import numpy as np
import pytest
from strategy_fixtures import chain_graph

from framework.graph import Overlaps, ViewGraph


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

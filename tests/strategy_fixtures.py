"""Constructed navigation cases: a small view graph, match counts and costs set by the test."""

from __future__ import annotations

import numpy as np

from framework.criteria import CriteriaSettings
from framework.estimator import Estimate, Estimator
from framework.geometry import make_pose
from framework.graph import Overlaps, ViewGraph
from framework.strategy import Navigation, Observation
from framework.types import Features, Intrinsics, MatchedSet, ReferenceView

K = Intrinsics(320, 240, 290.0, 290.0, 159.5, 119.5)


def matched(n: int, seed: int = 0) -> MatchedSet:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-0.4, 0.4, (n, 2))
    z = np.zeros(n)
    return MatchedSet(xy + 0.01, z, z + 0.02, xy, z, z + 0.02, np.arange(n))


def chain_graph(ids: list[str], costs: dict[tuple[str, str], float], goal: str) -> ViewGraph:
    """Edges (both directions) between the given pairs with the given cost each way."""
    index = {v: i for i, v in enumerate(ids)}
    n = len(ids)
    shared = np.zeros((n, n), dtype=int)
    edges, values = [], []
    for (a, b), cost in costs.items():
        shared[index[a], index[b]] = shared[index[b], index[a]] = 20
        edges += [(index[a], index[b]), (index[b], index[a])]
        values += [cost, cost]
    m = len(edges)
    overlaps = Overlaps(ids, shared, np.array(edges), np.zeros((m, 6)), np.zeros((m, 7)))
    return ViewGraph(overlaps, np.array(values), goal)


class TableEstimator(Estimator):
    """Costs per target view, set by the test (``inf``: predicted not to converge)."""

    def __init__(self):
        self.costs: dict[str, float] = {}

    def estimate(self, f, c, starts=None):
        costs = np.array([self.costs[s.target] for s in starts], dtype=float)
        return Estimate(np.where(np.isfinite(costs), costs, 0.0), np.isfinite(costs) * 1.0)


class Scene:
    """A navigation whose match counts (per view) and estimated costs the test controls."""

    def __init__(self, ids, positions, graph, goal):
        self.counts = {v: 0 for v in ids}
        self.estimator = TableEstimator()
        views = {
            v: ReferenceView(v, make_pose(np.eye(3), np.asarray(p, float)), None, Features.empty())
            for v, p in zip(ids, positions, strict=True)
        }
        self.nav = Navigation(
            views,
            goal,
            Features.empty(),
            lambda features, vid: matched(self.counts[vid]),
            K,
            CriteriaSettings(n_min=5),
            graph,
            self.estimator,
        )

    def observe(self, iteration: int, current: str, settled: bool = False) -> Observation:
        return Observation(iteration, current, matched(20), np.zeros(6), settled, Features.empty())

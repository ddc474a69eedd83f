"""A run's plan: the estimator and the view graph a strategy navigates with (section III-C.1).

Built only for strategies that need them. The estimator comes from the registry with what it
may need: the training data (learned estimators; collected or loaded from the cache), or the
rig, the views and the training data's transition rule (the oracle, which simulates). The
graph's edge costs come from that estimator, the cost-to-go from Dijkstra.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from framework.cache import Cache
from framework.errors import UnreachableGoal
from framework.estimator import Estimate, Estimator
from framework.graph import Overlaps, ViewGraph, cached_overlaps, edge_estimates
from framework.registry import Registry
from framework.rig import Rig
from framework.scene import unreachable
from framework.schema import Config
from framework.shards import collect_edge_shard, edges_key, stored_edge_shards
from framework.training import Training
from framework.transition import TransitionSettings
from framework.types import Features, ReferenceView
from framework.workers import parallel_map


def build_estimator(
    cfg: Config, registry: Registry, rig: Rig, views: Mapping[str, ReferenceView], cache: Cache
) -> Estimator:
    return costing(cfg, registry, rig, views, cache)[0]


def costing(
    cfg: Config, registry: Registry, rig: Rig, views: Mapping[str, ReferenceView], cache: Cache
) -> tuple[Estimator, TransitionSettings]:
    """The estimator, and the convergence rule its costs count to (section III-B): the
    training runs' fixed thresholds when it learned from them or servoes as they do, else
    10% of a transition's own first error (:func:`framework.transition.convergence_threshold`)."""
    spec, _ = registry.settings("estimator", cfg.estimator)
    # an estimator that servoes transitions itself does so as the training runs do
    training = Training(cfg, rig, cache)  # derived once: the oracle's rule and the data
    transition = training.transition() if "transition" in spec.requires else None
    estimator = registry.create(
        "estimator",
        cfg.estimator,
        training=lambda: training.data,
        cache=cache,
        rig=rig,
        views=views,
        transition=transition,
    )
    if transition is None:
        transition = training.labelled() if training.loaded else training.design.transition
    return estimator, transition


def scene_overlaps(
    cfg: Config, rig: Rig, views: Mapping[str, ReferenceView], cache: Cache
) -> Overlaps:
    """The views' pairwise shared features and the graph's edges (``graph.min_shared``,
    the pairs matched as ``graph.index`` says (``auto``: every pair on small grids, the
    index's ``graph.shortlist`` on large ones), each view's ``graph.strongest`` verified),
    cached."""
    return cached_overlaps(
        views,
        rig.matcher,
        rig.sim.intrinsics,
        cfg.criteria,
        cfg.graph.min_shared,
        rig.max_points,
        cache,
        rig.view_key(),
        cfg.graph.index,
        cfg.graph.neighbours,
        lambda fn, items: parallel_map(cfg, fn, items, cfg.workers, "view graph", rig=rig),
        cfg.graph.strongest,
        cfg.graph.shortlist,
        cfg.graph.reprojection_px,
    )


def build_graph(
    cfg: Config,
    rig: Rig,
    views: Mapping[str, ReferenceView],
    estimator: Estimator,
    goal: str,
    cache: Cache,
) -> ViewGraph:
    overlaps = scene_overlaps(cfg, rig, views, cache)
    estimate = stored_edge_shards(cache, rig, estimator, overlaps)
    if estimate is None and edges_key(rig, estimator, overlaps) is not None:
        # an estimator that simulates (the oracle: minutes): estimated here as the one shard
        # of one, which the cache keeps for every later run of the same scene and controller
        estimate = collect_edge_shard(rig, views, estimator, overlaps, cache, 0, 1)
    if estimate is None:  # a learned estimator: estimated here, in a moment
        estimate = edge_costs(rig, views, estimator, overlaps)
    return ViewGraph(
        overlaps,
        estimate.expected,
        goal,
        np.asarray(estimate.success, float),
        alias_px=cfg.graph.alias_px,
    )


def edge_costs(
    rig: Rig,
    views: Mapping[str, ReferenceView],
    estimator: Estimator,
    overlaps: Overlaps,
    block: range | None = None,
) -> Estimate:
    """The estimate of every directed edge of ``overlaps`` (or of those numbered ``block``);
    an estimator that simulates starts each at its source view's pose. The simulator is put
    back as it was."""
    saved = rig.sim.save_state()

    def state_at(view: ReferenceView):
        rig.sim.set_pose(view.pose)
        return rig.sim.save_state()

    estimate = edge_estimates(overlaps, estimator, views, state_at, block)
    rig.sim.restore_state(saved)
    return estimate


def check_reachable(
    graph: ViewGraph, start_features: Features, rig: Rig, views, n_min: int, min_shared: int
):
    """Fail before the run when no view the start image shares features with leads to the
    goal, saying which part of the scene breaks the chain (:func:`framework.scene.unreachable`)."""
    seen = [
        vid
        for vid in graph.ids
        if len(rig.matcher.match(views[vid].features, start_features)) >= max(n_min, 3)
    ]
    if not any(graph.reachable(v) for v in seen):
        why, connected = unreachable(graph, seen, min_shared)
        raise UnreachableGoal(
            f"task.goal: '{graph.goal}' cannot be reached from the start: {why} (views.json "
            "and views.png in the run directory show every view's features and every edge)",
            connected,
        )

"""Scene diagnostics: what a scene's reference views offer a navigation, before any run.

``views.json`` lists every reference view (pose, feature count, neighbours, cost-to-go) and
every candidate edge of the view graph (two views sharing at least ``graph.min_shared``
features, section III-C.1) with its shared count, the estimator's probability that the
transition converges and its cost (``null`` where the estimator rules it out), and the median
distance in pixels at which the taught depths and the two views' known poses put its matched
reference keypoints from the keypoints they matched (``reprojection_px``: about a pixel for a
true overlap, hundreds where repeated texture made the matches; ``graph.reprojection_px``
leaves those matches out). ``views.png``
draws the same: views coloured by their feature count, edges by their estimated success, so a
feature-poor region (the globe's Pacific, the semi-cylinder's sky) is visible at a glance.
Every servo run writes both; ``job=scene`` writes only them.

:func:`unreachable` says why a goal cannot be reached: which views the chain of shared features
breaks between and how many features the best pair across the break shares, or which edges the
estimator ruled out on a chain that exists.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import networkx as nx
import numpy as np

from framework.cache import atomic_write_json
from framework.graph import ViewGraph
from framework.types import ReferenceView


def diagnostics(
    views: Mapping[str, ReferenceView], graph: ViewGraph | None, min_shared: int
) -> dict[str, Any]:
    """The content of ``views.json``."""
    out: dict[str, Any] = {
        "min_shared": int(min_shared),
        "views": [
            {
                "id": v.id,
                "pose": np.round(v.pose, 9).tolist(),
                "features": len(v.features),
                "neighbours": graph.neighbours(v.id) if graph is not None else [],
                **(
                    {
                        "cost_to_go": graph.cost_to_go.get(v.id),
                        "shared": {
                            n: int(graph.g.edges[v.id, n]["shared"])
                            for n in graph.g.successors(v.id)
                        },
                    }
                    if graph is not None
                    else {}
                ),
            }
            for v in views.values()
        ],
    }
    if graph is not None:
        out["goal"] = graph.goal
        out["edges"] = [
            {
                "from": a,
                "to": b,
                "shared": shared,
                "success": round(success, 4),
                "cost": round(cost, 3) if np.isfinite(cost) else None,
                "reprojection_px": _px(graph.reprojection.get((a, b), float("nan"))),
                "alias": (a, b) in graph.aliases,
            }
            for (a, b), (shared, success, cost) in graph.estimates.items()
        ]
    return out


def _px(value: float) -> float | None:
    """A median reprojection for JSON: pixels to 0.1, ``None`` when unknown, and a match
    behind the other camera (infinite) as ``1e9``."""
    if np.isnan(value):
        return None
    return round(float(value), 1) if np.isfinite(value) else 1e9


def write_diagnostics(
    out_dir: Path,
    views: Mapping[str, ReferenceView],
    graph: ViewGraph | None,
    min_shared: int,
    figure: bool = True,
) -> list[Path]:
    """``views.json`` and (with a graph and ``figure``) ``views.png`` in ``out_dir``."""
    data = diagnostics(views, graph, min_shared)
    atomic_write_json(out_dir / "views.json", data)
    written = [out_dir / "views.json"]
    if graph is not None and figure:
        from framework.plots import plot_views

        if plot_views(data, out_dir / "views.png"):
            written.append(out_dir / "views.png")
    return written


def unreachable(graph: ViewGraph, seen: Sequence[str], min_shared: int) -> tuple[str, bool]:
    """Why no view in ``seen`` (those the start image shares features with) leads to the goal,
    and whether a chain of views sharing ``min_shared`` joins them (the estimator broke it).

    Either the views sharing >= ``min_shared`` features form no chain from ``seen`` to the goal
    (then: the two sides of the break, and the best pair across it with its shared count), or
    such a chain exists and the estimator ruled out edges on it (then: those edges). Views
    whose shared features are repeated texture (``graph.alias_px``) are no link of a chain."""
    ids, shared, goal = graph.ids, graph.shared, graph.goal
    chain = nx.Graph()
    chain.add_nodes_from(ids)
    n = len(ids)
    for i in range(n):
        for j in range(i + 1, n):
            a, b = ids[i], ids[j]
            if shared[i, j] >= min_shared and not {(a, b), (b, a)} & graph.aliases:
                chain.add_edge(a, b, shared=int(shared[i, j]))
    if not seen:
        return "the start image shares too few features with every reference view", False
    goal_side = nx.node_connected_component(chain, goal)
    starts = [v for v in seen if v in goal_side]
    if not starts:
        start_side = set().union(*(nx.node_connected_component(chain, v) for v in seen))
        index = {v: k for k, v in enumerate(ids)}
        best, pair = -1, ("", "")
        for a in start_side:
            for b in goal_side:
                s = int(shared[index[a], index[b]])
                if s > best:
                    best, pair = s, (a, b)
        texture = " (repeated texture left out)" if graph.aliases else ""
        return (
            f"no chain of views sharing >= {min_shared} features{texture} joins the start's "
            f"{len(start_side)} views (e.g. {', '.join(sorted(start_side)[:3])}) to the goal's "
            f"{len(goal_side)}; the best pair across the break, {pair[0]} and {pair[1]}, "
            f"shares {best}"
        ), False
    path = nx.shortest_path(chain, starts[0], goal)
    ruled = [
        f"{a} -> {b} ({graph.estimates.get((a, b), (0, 0.0, 0.0))[0]} shared, estimated "
        f"success {graph.estimates.get((a, b), (0, 0.0, 0.0))[1]:.2f})"
        for a, b in zip(path, path[1:], strict=False)
        if not graph.g.has_edge(a, b)
    ]
    return (
        f"views sharing >= {min_shared} features join the start to the goal "
        f"({' -> '.join(path)}), but the estimator rules out "
        + ("; ".join(ruled) if ruled else "a transition on every such chain")
    ), True

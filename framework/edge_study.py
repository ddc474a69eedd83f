"""The edge study (``job=edge_study``): how often one transition between neighbouring reference
views arrives, with the configured controller.

A navigation is a chain of transitions along view-graph edges; a strategy can only be as good
as one of them. The study draws ``edge_study.edges`` directed edges of the view graph (views
sharing at least ``graph.min_shared`` features, section III-C.1) with ``edge_study.seed``,
places the camera at each edge's source view and servoes to its target through the one control
cycle (:mod:`framework.loop`) under the stop rule (:mod:`framework.stop`) within
``edge_study.budget`` iterations. ``edge_report.json`` holds the rate of arrival with its
Wilson 95 % interval, the median iterations of the arrivals and one row per edge.
"""

from __future__ import annotations

import zlib
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import binomtest

from framework.cache import Cache, atomic_write_json
from framework.dataset import worker_views
from framework.errors import ConfigError
from framework.geometry import pose_error
from framework.loop import servo_to
from framework.planning import scene_overlaps
from framework.registry import Registry
from framework.rig import Rig
from framework.schema import Config
from framework.teach_in import teach_paths
from framework.workers import parallel_map


def servo_edge(rig: Rig, job: tuple[str, str, dict[str, str], int]) -> dict[str, Any]:
    """Servo from view ``source``'s pose to view ``target`` within ``budget`` iterations."""
    source, target, paths, budget = job
    views = worker_views(paths)
    view = views[target]
    rig.sim.set_pose(views[source].pose)
    # the live camera's loop (perturbed when the config says so), seeded by the edge
    seed = zlib.crc32(f"{source}>{target}".encode())
    arrival = servo_to(rig.live or rig.loop, view, rig.stop, budget, seed)
    translation, rotation = pose_error(rig.sim.get_pose(), view.pose)
    return {
        "from": source,
        "to": target,
        "status": arrival.status,
        "iterations": arrival.iterations,
        "min_matches": int(min(arrival.matches)),
        "final_error": {
            "translation_rel": translation / rig.sim.working_distance,
            "rotation_deg": rotation,
        },
    }


def sample_edges(
    edges: np.ndarray, count: int, seed: int, keep: np.ndarray | None = None
) -> np.ndarray:
    """``count`` of the directed ``edges`` (m, 2), drawn without replacement with ``seed``
    (all of them, in that random order, when there are fewer); with ``keep`` (m,) only those
    it marks, the others passed over in the same order (a draw without them is the same
    draw wherever none of them came up)."""
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(edges))
    if keep is not None:
        order = order[np.asarray(keep, dtype=bool)[order]]
    return edges[order[: min(count, len(order))]]


def wilson(k: int, n: int) -> list[float]:
    """The Wilson score 95 % interval of a rate of ``k`` in ``n``."""
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    return [float(ci.low), float(ci.high)]


def summarise(rows: list[dict[str, Any]], budget: int, controller: str) -> dict[str, Any]:
    n = len(rows)
    done = [r for r in rows if r["status"] == "converged"]
    return {
        "edges": n,
        "converged": len(done),
        "rate": len(done) / n,
        "rate_ci": wilson(len(done), n),
        "median_iterations": float(np.median([r["iterations"] for r in done])) if done else None,
        "budget": budget,
        "controller": controller,
        "statuses": dict(sorted(Counter(r["status"] for r in rows).items())),
        "rows": rows,
    }


def run_edge_study(cfg: Config, registry: Registry, output_dir: Path) -> dict[str, Any]:
    s = cfg.edge_study  # its values are checked with the config (framework.schema)
    cache = Cache(cfg.cache_dir)
    with Rig.build(cfg, registry) as rig:
        paths = teach_paths(rig, rig.sim.reference_grid(), cache, cfg.workers)
        str_paths = {vid: str(p) for vid, p in paths.items()}
        views = worker_views(str_paths)
        overlaps = scene_overlaps(cfg, rig, views, cache)
        least = max(s.min_shared, cfg.graph.min_shared)
        strong = np.array([overlaps.shared[i, j] >= least for i, j in overlaps.edges], bool)
        edges = np.asarray(overlaps.edges, dtype=int).reshape(-1, 2)[strong]
        # repeated texture is no edge of the view graph (graph.alias_px): passed over
        keep = ~overlaps.repeated_texture(cfg.graph.alias_px)[strong]
        if not keep.any():
            raise ConfigError(
                f"edge_study: no edge of the view graph joins views sharing >= {least} "
                "features (edge_study.min_shared, graph.min_shared)"
            )
        chosen = sample_edges(edges, s.edges, s.seed, keep)
        ids = overlaps.ids
        jobs = [(ids[i], ids[j], str_paths, s.budget) for i, j in chosen]
        rows = parallel_map(cfg, servo_edge, jobs, cfg.workers, "edge study", rig=rig)
    for row, (i, j) in zip(rows, chosen, strict=True):
        row["shared"] = int(overlaps.shared[i, j])
    report = summarise(rows, s.budget, str(cfg.controller["name"]))
    atomic_write_json(output_dir / "edge_report.json", report)
    lo, hi = report["rate_ci"]
    median = report["median_iterations"]
    return {
        "status": "completed",
        "reason": (
            f"{report['converged']} of {report['edges']} edges converged within {s.budget} "
            f"iterations with controller {report['controller']} (rate {report['rate']:.2f}, "
            f"95% CI {lo:.2f}-{hi:.2f}; median "
            f"{'-' if median is None else f'{median:.0f}'} iterations)"
        ),
        "report": "edge_report.json",
        "rate": report["rate"],
        "rate_ci": report["rate_ci"],
    }

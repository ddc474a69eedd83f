"""Shards: the slow part of a job split over the jobs of a Hydra multirun, joined in the cache.

The slow parts are the training runs of the estimators' dataset (the study, a navigation with
a learned estimator) and the view graph's edge costs of an estimator that simulates them (the
oracle: one servoed transition per edge). A job with ``shard.count`` K > 0 and
``shard.index`` k does only the k-th of K contiguous blocks of that work (items ``k * n // K``
up to ``(k + 1) * n // K``) and exits. Its part goes to the shared cache under the key of the
whole plus the shard, ``datasets/KEY.shard-k-of-K.npz`` (KEY: the dataset's key,
:func:`framework.dataset.dataset_key`) or ``edge_shards/KEY.shard-k-of-K.npz`` (:func:`edges_key`).
A later job of the same settings without shards finds the K files and joins them in order:
the training runs into exactly the dataset one process collects (then cached under KEY, so
every later job reads it as before), the edges into the estimates the planner would have
made. When some of the K are missing it fails with one line naming them; without any shard
files everything is done in the job, as before.

Sharding cannot change a run: a training run's start and target are drawn from the seed and
its run id alone (:func:`framework.dataset.draw_starts`, cached: drawn once, by whichever
shard comes first while the others wait on the cache's lock), and it servoes from that start
with the convergence thresholds of all the starts; an edge's transition starts at its source
view's pose. So what is joined, and everything learned or planned from it, equals the
one-process run's. Locally (joblib) and on Slurm (submitit)::

    python -m framework run -m +experiment=sphere_cost shard.count=4 'shard.index=range(4)' \\
        hydra/launcher=joblib workers=1
    python -m framework run -m +experiment=sphere_cost shard.count=4 'shard.index=range(4)' \\
        hydra/launcher=slurm hydra.launcher.partition=PART
    python -m framework run +experiment=sphere_cost      # joins the 4 shards, then the study
    python -m framework run -m +experiment=sphere estimator=oracle shard.count=8 \\
        'shard.index=range(8)'                          # the oracle's edges, 8 shards
    python -m framework run +experiment=sphere estimator=oracle

The cache directory must be one every job sees. Each shard job uses ``workers`` processes
for its training runs (0: the cores it was given, e.g. the Slurm task's ``cpus_per_task``;
under the local joblib launcher, whose processes are already the parallelism, ``workers=1``);
the oracle servoes its edges in the job's own process.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from framework.cache import Cache, digest, load_checked
from framework.dataset import Dataset, dataset_key, labelled_transition, run_all
from framework.errors import ConfigError, UserError
from framework.estimator import Estimate, Estimator
from framework.graph import Overlaps
from framework.registry import Registry
from framework.rig import Rig
from framework.schema import Config
from framework.training import Training
from framework.types import ReferenceView

T = TypeVar("T")
#: the cache's kind of the shards of the view graph's edge estimates
EDGES = "edge_shards"


def share(items: int, index: int, count: int) -> range:
    """The items (run ids, edge numbers) of shard ``index`` of ``count``: a contiguous block,
    the blocks in order (so the shards, joined in shard order, are in the items' order)."""
    return range(index * items // count, (index + 1) * items // count)


def shard_key(key: str, index: int, count: int) -> str:
    """The cache key of shard ``index`` of ``count`` of the artefact ``key``."""
    return f"{key}.shard-{index}-of-{count}"


def collect_shard(training: Training, index: int, count: int) -> Dataset:
    """The samples of shard ``index`` of ``count`` of ``training``'s runs (cached)."""
    rig, design = training.rig, training.design
    starts = training.starts
    transition = labelled_transition(starts, design)
    key = dataset_key(rig, training.paths, design)
    ids = share(design.runs, index, count)

    def build(tmp: Path) -> None:
        mine = starts[ids.start : ids.stop]
        run_all(rig, training.paths, mine, transition, training.cfg.workers).save(tmp)

    return training.cache.get_or_build(
        "datasets", shard_key(key, index, count), ".npz", build, Dataset.load
    )


def _stored(
    cache: Cache, kind: str, key: str, what: str, load: Callable[[Path], T]
) -> list[T] | None:
    """The parts of the artefact ``key`` from its shards in the cache, in shard order;
    ``None`` when there are none. With shards of several counts, a complete set is used (the
    largest count); :class:`UserError` naming the missing ones when no set is complete."""
    pattern = re.compile(re.escape(key) + r"\.shard-(\d+)-of-(\d+)\.npz")
    found: dict[int, set[int]] = {}
    for path in cache.path(kind, key, ".npz").parent.glob(f"{key}.shard-*-of-*.npz"):
        match = pattern.fullmatch(path.name)
        if match and int(match[1]) < int(match[2]):
            found.setdefault(int(match[2]), set()).add(int(match[1]))
    if not found:
        return None
    complete = [count for count, have in found.items() if len(have) == count]
    count = max(complete) if complete else max(found, key=lambda n: (len(found[n]), n))
    parts = [
        load_checked(cache.path(kind, shard_key(key, k, count), ".npz"), load) for k in range(count)
    ]
    missing = [str(k) for k, part in enumerate(parts) if part is None]
    if missing:
        raise UserError(
            f"{what}: shard.index {', '.join(missing)} of shard.count {count} missing from "
            f"{cache.root / kind} ({key}); allowed: run those shards (shard.count="
            f"{count} shard.index={','.join(missing)}), or delete {key}.shard-* there to do "
            "all the work in one job"
        )
    return parts  # type: ignore[return-value]


def _foreign(cache: Cache, kind: str, key: str, what: str, count: int) -> UserError:
    return UserError(
        f"{what}: the {count} shards of {key} in {cache.root / kind} do not add up to "
        f"the whole; allowed: delete {key}.shard-* there and run the shards again"
    )


def stored_shards(cache: Cache, key: str, runs: int) -> Dataset | None:
    """The dataset ``key`` of ``runs`` runs joined from its shards in the cache (``None``
    without any)."""
    parts = _stored(cache, "datasets", key, "training runs", Dataset.load)
    if parts is None:
        return None
    dataset = Dataset.join(parts)
    if [r["run"] for r in dataset.runs] != list(range(runs)):
        raise _foreign(cache, "datasets", key, "training runs", len(parts))
    return dataset


def edges_key(rig: Rig, estimator: Estimator, overlaps: Overlaps) -> str | None:
    """The cache key of the estimates of ``overlaps``' edges by ``estimator``, if it is one
    that simulates (:meth:`Estimator.shard_key`); else ``None``."""
    settings = estimator.shard_key()
    if settings is None:
        return None
    used = rig.stop.transition_key()  # as in the training runs
    edges = overlaps.edges.tolist()
    return digest(
        "edges", rig.view_key(), rig.controller_key(), used, settings, overlaps.ids, edges
    )


def collect_edge_shard(
    rig: Rig,
    views: Mapping[str, ReferenceView],
    estimator: Estimator,
    overlaps: Overlaps,
    cache: Cache,
    index: int,
    count: int,
) -> Estimate:
    """The estimates of shard ``index`` of ``count`` of the view graph's edges (cached)."""
    from framework.planning import edge_costs  # the planner reads the shards: built after it

    key = edges_key(rig, estimator, overlaps)
    block = share(len(overlaps.edges), index, count)

    def build(tmp: Path) -> None:
        _save_estimate(edge_costs(rig, views, estimator, overlaps, block), tmp)

    return cache.get_or_build(EDGES, shard_key(key, index, count), ".npz", build, _load_estimate)


def stored_edge_shards(
    cache: Cache, rig: Rig, estimator: Estimator, overlaps: Overlaps
) -> Estimate | None:
    """The estimates of every edge of ``overlaps`` joined from their shards in the cache;
    ``None`` without any (or for an estimator that does not simulate)."""
    key = edges_key(rig, estimator, overlaps)
    parts = None if key is None else _stored(cache, EDGES, key, "view-graph edges", _load_estimate)
    if parts is None:
        return None
    time = np.concatenate([p.time for p in parts])
    if len(time) != len(overlaps.edges):
        raise _foreign(cache, EDGES, key, "view-graph edges", len(parts))
    success = np.concatenate([p.success for p in parts])
    return Estimate(time, success, max(p.failure_cost for p in parts))


def _save_estimate(estimate: Estimate, path: Path) -> None:
    with open(path, "wb") as fh:
        np.savez(
            fh,
            time=np.asarray(estimate.time, dtype=float),
            success=np.asarray(estimate.success, dtype=float),
            failure_cost=float(estimate.failure_cost),
        )


def _load_estimate(path: Path) -> Estimate:
    with np.load(path) as z:
        return Estimate(z["time"], z["success"], float(z["failure_cost"]))


def check_shardable(cfg: Config, registry: Registry | None = None) -> None:
    """Shards are of training runs or of view-graph edges: a job that has them (with
    ``registry``, a navigation only when its strategy plans on the view graph), else one
    :class:`ConfigError` line."""
    if cfg.job not in ("cost_study", "servo", "scene"):
        raise ConfigError(
            f"shard.count: {cfg.shard.count}; allowed: 0 with job={cfg.job} (shards are of "
            "training runs or view-graph edges: job=cost_study, servo or scene)"
        )
    if cfg.job == "servo" and registry is not None:
        if not registry.create("strategy", cfg.strategy).needs_graph:
            name = cfg.strategy["name"]
            raise ConfigError(
                f"shard.count: {cfg.shard.count}; allowed: 0 with strategy={name}, which plans "
                "on no view graph and so trains nothing (shards are of the training runs or "
                "edges of a planning strategy's navigation, a study or job=scene)"
            )


def run_shard(cfg: Config, registry: Registry, header: dict) -> dict[str, Any]:
    """``shard.count`` > 0: only shard ``shard.index`` of the job's slow part into the cache:
    the view graph's edges when the estimator simulates them, else the training runs."""
    check_shardable(cfg, registry)
    cache = Cache(cfg.cache_dir)
    simulates = "rig" in registry.get("estimator", cfg.estimator["name"]).requires
    with Rig.build(cfg, registry) as rig:
        if cfg.job != "cost_study" and simulates:
            done, total, info = _edge_shard(cfg, registry, rig, cache, header)
            what = "view-graph edges"
        else:
            done, total, info = _training_shard(cfg, rig, cache)
            what = "training runs"
    index, count = cfg.shard.index, cfg.shard.count
    ids = share(total, index, count)
    return {
        "status": "completed",
        "reason": (
            f"shard {index} of {count}: {what} {ids.start} to {ids.stop - 1} of {total}, "
            f"{done} converged"
        ),
        "shard": {
            "index": index,
            "count": count,
            "of": what,
            "items": [ids.start, ids.stop],
            "converged": done,
            **info,
        },
    }


def _training_shard(cfg: Config, rig: Rig, cache: Cache) -> tuple[int, int, dict]:
    """The job's share of the training runs: (runs converged, runs in all, details)."""
    data = collect_shard(Training(cfg, rig, cache), cfg.shard.index, cfg.shard.count)
    converged = sum(r.get("iterations") is not None for r in data.runs)
    return converged, cfg.training.runs, {"samples": len(data)}


def _edge_shard(
    cfg: Config, registry: Registry, rig: Rig, cache: Cache, header: dict
) -> tuple[int, int, dict]:
    """The job's share of the view graph's edges, estimated by the simulating estimator on the
    views the navigation would use: (edges converged, edges in all, details)."""
    from framework.navigate import task_views
    from framework.planning import build_estimator, scene_overlaps

    views, _ = task_views(cfg, registry.create("strategy", cfg.strategy), rig, cache, header)
    estimator = build_estimator(cfg, registry, rig, views, cache)
    overlaps = scene_overlaps(cfg, rig, views, cache)
    index, count = cfg.shard.index, cfg.shard.count
    estimate = collect_edge_shard(rig, views, estimator, overlaps, cache, index, count)
    return int(np.sum(estimate.success > 0)), len(overlaps.edges), {}

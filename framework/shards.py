"""Shards: the training runs of one dataset split over the jobs of a Hydra multirun.

A job with ``shard.count`` K > 0 and ``shard.index`` k runs only the k-th of K contiguous
blocks of the training runs (run ids ``k * runs // K`` up to ``(k + 1) * runs // K``) and
exits. Its samples go to the shared cache beside the dataset they belong to, as
``datasets/KEY.shard-k-of-K.npz`` (KEY: the full dataset's key, :func:`framework.dataset.
dataset_key`). A later job of the same settings without shards (the study, a navigation with
a learned estimator) finds the K files, joins them in run-id order into exactly the dataset
one process would have collected, and caches that under KEY; when some of the K are missing
it fails with one line naming them.

Sharding cannot change a run: its start and target are drawn from the seed and its run id
alone (:func:`framework.dataset.draw_starts`, cached, drawn once by whichever shard comes
first while the others wait on the cache's lock), and it servoes from that start with the
convergence thresholds of all the starts. So the joined dataset, and everything learned from
it, equals the one-process run's. Locally (joblib) and on Slurm (submitit)::

    python -m framework run -m +experiment=sphere_cost shard.count=4 'shard.index=range(4)' \\
        hydra/launcher=joblib
    python -m framework run -m +experiment=sphere_cost shard.count=4 'shard.index=range(4)' \\
        hydra/launcher=slurm hydra.launcher.partition=PART
    python -m framework run +experiment=sphere_cost      # joins the 4 shards, then the study

The cache directory must be one every job sees. Each shard job uses ``workers`` processes
(0: the cores it was given).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from framework.cache import Cache, load_checked
from framework.dataset import Dataset, dataset_key, labelled_transition, run_all
from framework.errors import ConfigError, UserError
from framework.registry import Registry
from framework.rig import Rig
from framework.schema import Config
from framework.training import Training


def share(runs: int, index: int, count: int) -> range:
    """The run ids of shard ``index`` of ``count``: a contiguous block, the blocks in order
    (so their samples, joined in shard order, are in run-id order)."""
    return range(index * runs // count, (index + 1) * runs // count)


def shard_key(key: str, index: int, count: int) -> str:
    """The cache key of a shard of the dataset ``key``."""
    return f"{key}.shard-{index}-of-{count}"


def collect_shard(training: Training, index: int, count: int) -> Dataset:
    """The samples of shard ``index`` of ``count`` of ``training``'s runs (cached)."""
    rig, plan = training.rig, training.plan
    starts = training.starts
    transition = labelled_transition(starts, plan)
    key = dataset_key(rig, training.paths, plan)
    ids = share(plan.runs, index, count)

    def build(tmp: Path) -> None:
        mine = starts[ids.start : ids.stop]
        run_all(rig, training.paths, mine, transition, training.cfg.workers).save(tmp)

    return training.cache.get_or_build(
        "datasets", shard_key(key, index, count), ".npz", build, Dataset.load
    )


def stored_shards(cache: Cache, key: str, runs: int) -> Dataset | None:
    """The dataset ``key`` of ``runs`` runs joined from its shards in the cache; ``None``
    when there are none. With shards of several counts, a complete set is used (the largest
    count); :class:`UserError` naming the missing ones when no set is complete."""
    pattern = re.compile(re.escape(key) + r"\.shard-(\d+)-of-(\d+)\.npz")
    found: dict[int, set[int]] = {}
    for path in cache.path("datasets", key, ".npz").parent.glob(f"{key}.shard-*-of-*.npz"):
        match = pattern.fullmatch(path.name)
        if match and int(match[1]) < int(match[2]):
            found.setdefault(int(match[2]), set()).add(int(match[1]))
    if not found:
        return None
    complete = [count for count, have in found.items() if len(have) == count]
    count = max(complete) if complete else max(found, key=lambda n: (len(found[n]), n))
    parts = [
        load_checked(cache.path("datasets", shard_key(key, k, count), ".npz"), Dataset.load)
        for k in range(count)
    ]
    missing = [str(k) for k, part in enumerate(parts) if part is None]
    if missing:
        raise UserError(
            f"training runs: shard.index {', '.join(missing)} of shard.count {count} missing "
            f"from {cache.root / 'datasets'} (dataset {key}); allowed: run those shards "
            f"(shard.count={count} shard.index={','.join(missing)}), or delete "
            f"{key}.shard-* there to collect every run in one job"
        )
    dataset = Dataset.join(parts)  # type: ignore[arg-type]
    if [r["run"] for r in dataset.runs] != list(range(runs)):
        raise UserError(
            f"training runs: the {count} shards of dataset {key} in {cache.root / 'datasets'} "
            f"do not hold runs 0 to {runs - 1}; allowed: delete {key}.shard-* there and run "
            "the shards again"
        )
    return dataset


def check_shardable(cfg: Config, registry: Registry) -> None:
    """Shards are of training runs: a job that uses them (the study, or a navigation with an
    estimator that learns from them), else one :class:`ConfigError` line."""
    estimator = registry.get("estimator", cfg.estimator["name"])
    navigates = cfg.job in ("servo", "scene")
    if cfg.job == "cost_study" or (navigates and "rig" not in estimator.requires):
        return
    what = f"estimator={estimator.name}" if navigates else f"job={cfg.job}"
    raise ConfigError(
        f"shard.count: {cfg.shard.count}; allowed: 0 with {what} (shards are of training "
        "runs: job=cost_study, or a navigation with a learned estimator)"
    )


def run_shard(cfg: Config, registry: Registry) -> dict[str, Any]:
    """``shard.count`` > 0: collect shard ``shard.index``'s training runs into the cache, and
    nothing else."""
    check_shardable(cfg, registry)
    index, count = cfg.shard.index, cfg.shard.count
    with Rig.build(cfg, registry) as rig:
        data = collect_shard(Training(cfg, rig, Cache(cfg.cache_dir)), index, count)
    ids = share(cfg.training.runs, index, count)
    converged = sum(r.get("iterations") is not None for r in data.runs)
    return {
        "status": "completed",
        "reason": (
            f"shard {index} of {count}: training runs {ids.start} to {ids.stop - 1}, "
            f"{converged} converged, {len(data)} samples"
        ),
        "shard": {
            "index": index,
            "count": count,
            "runs": [ids.start, ids.stop],
            "converged": converged,
            "samples": len(data),
        },
    }

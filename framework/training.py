"""From a config to the estimators' training data, and to the transition rule they share."""

from __future__ import annotations

import math
from dataclasses import asdict, replace

from framework.cache import Cache
from framework.dataset import (
    Dataset,
    TrainingData,
    TrainingPlan,
    draw_starts,
    thresholds,
    training_data,
)
from framework.errors import ConfigError
from framework.noise_ceiling import CeilingSettings, noise_ceiling, probe_labels
from framework.rig import Rig
from framework.schema import Config
from framework.teach_in import teach_paths
from framework.transition import TransitionSettings


def training_plan(cfg: Config) -> TrainingPlan:
    t = cfg.training
    criteria = cfg.criteria
    transition = TransitionSettings(t.convergence_ratio, t.max_iterations, criteria)
    return TrainingPlan(
        runs=t.runs,
        seed=t.seed,
        candidates=t.candidates,
        starts=t.starts,
        spread_translation=t.spread_translation,
        spread_rotation_deg=t.spread_rotation_deg,
        transition=transition,
    )


def load_training(cfg: Config, rig: Rig, cache: Cache) -> TrainingData:
    """Teach every view of the scene's grid and collect (or reuse) the training runs."""
    paths = teach_paths(rig, rig.sim.reference_grid(), cache, cfg.workers)
    split = (cfg.training.validation_fraction, cfg.training.test_fraction)
    return training_data(rig, paths, training_plan(cfg), split, cache, cfg.workers)


def trained_transition(cfg: Config, rig: Rig, cache: Cache) -> TransitionSettings:
    """The transition rule with the training data's convergence thresholds (what the labels
    mean): what the oracle must use to agree with the learned estimators."""
    plan = training_plan(cfg)
    paths = teach_paths(rig, rig.sim.reference_grid(), cache, cfg.workers)
    starts = draw_starts(rig, paths, plan, cache, cfg.workers)
    tau = thresholds(starts, plan.transition.ratio)
    t = plan.transition
    return TransitionSettings(t.ratio, t.max_iterations, t.criteria, tuple(tau.tolist()))


def ceiling_settings(cfg: Config) -> CeilingSettings:
    c = cfg.study.ceiling
    allowed = {
        "probes": "0 (no ceiling) or more",
        "runs": "0 (every converged run) or more",
        "translation": "a finite number >= 0",
        "rotation_deg": "a finite number >= 0",
    }
    for name, what in allowed.items():
        value = getattr(c, name)
        if not (math.isfinite(value) and value >= 0):
            raise ConfigError(f"study.ceiling.{name}: {value:g}; allowed: {what}")
    return CeilingSettings(c.probes, c.translation, c.rotation_deg, c.runs, cfg.training.seed)


def label_ceiling(
    cfg: Config, rig: Rig, cache: Cache, data: TrainingData, settings: CeilingSettings
) -> dict | None:
    """The label-noise ceiling of r over the training runs of ``data``
    (:mod:`framework.noise_ceiling`), or ``None`` when ``settings.probes`` is 0. The replays
    use the convergence thresholds the labels of ``data`` were computed with."""
    if not settings.probes:
        return None
    plan = training_plan(cfg)
    paths = teach_paths(rig, rig.sim.reference_grid(), cache, cfg.workers)
    starts = draw_starts(rig, paths, plan, cache, cfg.workers)
    transition = replace(plan.transition, thresholds=tuple(data.thresholds.tolist()))
    every = Dataset.concat([data.train, data.validation, data.test])
    probes = probe_labels(
        rig, paths, starts, transition, every, data.key, settings, cache, cfg.workers
    )
    return {**noise_ceiling(probes, every), "settings": asdict(settings)}

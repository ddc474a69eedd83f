"""From a config to the estimators' training data, and to the transition rule they share."""

from __future__ import annotations

import math
from dataclasses import asdict, replace
from functools import cached_property

from framework.cache import Cache
from framework.dataset import (
    Dataset,
    TrainingData,
    TrainingDesign,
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


def training_design(cfg: Config) -> TrainingDesign:
    t = cfg.training
    criteria = cfg.criteria
    transition = TransitionSettings(t.convergence_ratio, t.max_iterations, criteria)
    return TrainingDesign(
        runs=t.runs,
        seed=t.seed,
        candidates=t.candidates,
        starts=t.starts,
        spread_translation=t.spread_translation,
        spread_rotation_deg=t.spread_rotation_deg,
        transition=transition,
    )


class Training:
    """The estimators' training in one job, derived once from its config: the design of the runs,
    the views they go to, their starts, the data; each built (or read from the cache) when
    first asked for."""

    def __init__(self, cfg: Config, rig: Rig, cache: Cache):
        self.cfg, self.rig, self.cache = cfg, rig, cache
        self.design = training_design(cfg)

    @cached_property
    def paths(self) -> dict:
        """The taught views of the scene's whole grid (cache files)."""
        return teach_paths(self.rig, self.rig.sim.reference_grid(), self.cache, self.cfg.workers)

    @cached_property
    def starts(self) -> list[dict]:
        return draw_starts(self.rig, self.paths, self.design, self.cache, self.cfg.workers)

    @cached_property
    def data(self) -> TrainingData:
        """The training runs, split by run (collected, or read from the cache)."""
        t = self.cfg.training
        split = (t.validation_fraction, t.test_fraction)
        return training_data(self.rig, self.paths, self.design, split, self.cache, self.cfg.workers)

    def transition(self) -> TransitionSettings:
        """The transition rule with the training data's convergence thresholds (what the
        labels mean): what the oracle must use to agree with the learned estimators."""
        tau = thresholds(self.starts, self.design.transition.ratio)
        t = self.design.transition
        return TransitionSettings(t.ratio, t.max_iterations, t.criteria, tuple(tau.tolist()))

    @property
    def loaded(self) -> bool:
        """Whether the data has been asked for (collected, or read from the cache)."""
        return "data" in self.__dict__

    def labelled(self) -> TransitionSettings:
        """The transition rule the data's labels were computed with (its thresholds)."""
        return replace(self.design.transition, thresholds=tuple(self.data.thresholds.tolist()))

    def ceiling(self, settings: CeilingSettings) -> dict | None:
        """The label-noise ceiling of r over the training runs (:mod:`framework.noise_ceiling`),
        or ``None`` when ``settings.probes`` is 0. The replays use the convergence thresholds
        the labels were computed with."""
        if not settings.probes:
            return None
        data, transition = self.data, self.labelled()
        every = Dataset.concat([data.train, data.validation, data.test])
        probes = probe_labels(
            self.rig,
            self.paths,
            self.starts,
            transition,
            every,
            data.key,
            settings,
            self.cache,
            self.cfg.workers,
        )
        return {**noise_ceiling(probes, every), "settings": asdict(settings)}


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

"""Image perturbations: what a real camera does to the images a servo loop sees.

A perturbation plugin changes each rendered frame before the features are extracted
(:meth:`framework.loop.Loop.observe`): occlusion, noise, blur, lighting, dropped frames. It acts
on the live camera only, in navigation runs and the edge study; the reference views are taught
and the estimator is trained on clean images, as they would be offline. Seeded: the same run
sees the same perturbations. ``perturbation=none`` (the default) leaves every frame as it is.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from framework.types import Frame


class Perturbation(ABC):
    """Base class of every perturbation plugin."""

    @abstractmethod
    def reset(self, seed: int) -> None:
        """Start a new run (or transition) whose perturbations are drawn from ``seed``."""

    @abstractmethod
    def apply(self, frame: Frame) -> Frame | None:
        """The frame the camera delivers; ``None`` when it delivers none (a dropped frame:
        the loop uses the last one again)."""


def run_seed(*parts: int) -> int:
    """A seed for one run from its parts (the perturbation's seed, the run's seed, an index)."""
    return int(np.random.SeedSequence([int(p) & 0xFFFFFFFF for p in parts]).generate_state(1)[0])

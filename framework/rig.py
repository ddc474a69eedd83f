"""The rig: everything that turns a camera pose into a twist, built from a config.

A rig is the simulator, the feature extractor, the matcher, the controller (a plugin), the stop
rule and the control cycle they make (:class:`framework.loop.Loop`) of one run. The servo loop,
teach-in, the training runs, the oracle estimator and the edge study all drive the same rig, so
what is measured in one is what happens in the others. Worker processes build their own rig
from the same (picklable) config.
"""

from __future__ import annotations

import inspect
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from framework.cache import checksum
from framework.controller import Controller
from framework.extractor import Extractor
from framework.loop import Loop
from framework.matching import Matcher
from framework.moments import DEFINITION
from framework.registry import Registry, build, load_registry
from framework.schema import Config
from framework.simulator import Simulator
from framework.stop import StopRule


@dataclass
class Rig:
    cfg: Config
    sim: Simulator
    extractor: Extractor
    matcher: Matcher
    controller: Controller
    stop: StopRule
    #: the one control cycle every servo loop steps through, on clean images (teach-in,
    #: training runs, the oracle)
    loop: Loop
    #: the controller's name and validated settings (:meth:`controller_key`)
    controller_settings: dict[str, Any] = field(default_factory=dict)
    #: the same cycle on the live camera's images, perturbed as ``cfg.perturbation`` says
    #: (navigation runs, the edge study)
    live: Loop | None = None

    @classmethod
    def build(cls, cfg: Config, registry: Registry | None = None) -> Rig:
        registry = registry or load_registry(cfg.plugins)
        extractor = registry.create("extractor", cfg.extractor)
        sim = registry.create("simulator", cfg.simulator, cache_dir=Path(cfg.cache_dir))
        try:
            matcher = Matcher(extractor.norm, sim.intrinsics, cfg.matcher)
            spec, settings = registry.settings("controller", cfg.controller)
            controller = build(
                spec, settings, working_distance=sim.working_distance, intrinsics=sim.intrinsics
            )
            perturbation = registry.create("perturbation", cfg.perturbation)
        except BaseException:
            sim.close()
            raise
        stop = cfg.stop
        loop = Loop(
            sim, extractor, matcher, controller, cfg.moments.max_points, stop.least_matches,
            coast=stop.coast, coast_motion=stop.coast_motion,
        )  # fmt: skip
        live = Loop(
            sim, extractor, matcher, controller, cfg.moments.max_points, stop.least_matches,
            perturbation, stop.coast, stop.coast_motion,
        )  # fmt: skip
        # the validated settings, defaults filled in: the same law has the same key however
        # its config was written; and the code of the law, so an edited controller learns anew
        key = {"name": spec.name, **(asdict(settings) if settings is not None else {})}
        code = source_digest(spec.factory)
        if code is not None:
            key["code"] = code
        return cls(cfg, sim, extractor, matcher, controller, stop, loop, key, live)

    @property
    def max_points(self) -> int:
        return self.cfg.moments.max_points

    def controller_key(self) -> dict[str, Any]:
        """The controller's name, settings and code (:func:`source_digest` of its module), and
        the definition of the feature error it acts on (:data:`framework.moments.DEFINITION`):
        part of the key of everything learned from servoing (training runs, networks, edge
        costs), so that each controller, and each version of one, has its own."""
        return {**self.controller_settings, "feature_error": DEFINITION}

    def view_key(self) -> dict[str, Any]:
        """Every setting that changes a taught reference view."""
        t = self.cfg.teach
        key = {
            "simulator": self.cfg.simulator,
            "extractor": self.cfg.extractor,
            "matcher": asdict(self.cfg.matcher),
            "probe": [t.probe_translation, t.probe_rotation_deg, self.max_points],
        }
        content = self.sim.content_key()
        if content is not None:  # (absent otherwise: the keys of existing caches stay valid)
            key["content"] = content
        return key

    def close(self) -> None:
        self.sim.close()

    def __enter__(self) -> Rig:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def source_digest(obj: Any) -> str | None:
    """A digest of the source file that defines ``obj`` (a plugin's factory), or ``None``
    where there is none (compiled code): part of the key of what a plugin's behaviour makes,
    so that editing the plugin's module is a new cache, not a stale one."""
    try:
        path = inspect.getsourcefile(inspect.unwrap(obj))
    except TypeError:
        return None
    if path is None or not Path(path).is_file():
        return None
    return checksum(Path(path))[:16]

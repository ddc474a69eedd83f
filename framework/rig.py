"""The rig: everything that turns a camera pose into a twist, built from a config.

A rig is the simulator, the feature extractor, the matcher, the controller and the stop rule of
one run. The servo loop, teach-in, the training runs and the oracle estimator all drive the
same rig, so what is measured in one is what happens in the others. Worker processes build their
own rig from the same (picklable) config.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from framework.control import Controller, ControlSettings
from framework.errors import ConfigError
from framework.extractor import Extractor
from framework.matching import Matcher, MatcherSettings
from framework.registry import Registry, load_registry
from framework.runner import StopRule
from framework.schema import Config
from framework.simulator import Simulator


def _fields_of(target: type, source: object):
    """``target`` built from the attributes of ``source`` that it has fields for."""
    return target(**{f.name: getattr(source, f.name) for f in fields(target)})


def control_settings(cfg: Config) -> ControlSettings:
    c = cfg.controller
    if c.interaction not in ("full", "diagonal"):
        raise ConfigError(f"controller.interaction: '{c.interaction}'; allowed: full, diagonal")
    return _fields_of(ControlSettings, c)


def stop_rule(cfg: Config) -> StopRule:
    return _fields_of(StopRule, cfg.controller)


@dataclass
class Rig:
    cfg: Config
    sim: Simulator
    extractor: Extractor
    matcher: Matcher
    control: ControlSettings
    controller: Controller
    stop: StopRule

    @classmethod
    def build(cls, cfg: Config, registry: Registry | None = None) -> Rig:
        registry = registry or load_registry(cfg.plugins)
        control = control_settings(cfg)
        extractor = registry.create("extractor", cfg.extractor)
        sim = registry.create("simulator", cfg.simulator, cache_dir=Path(cfg.cache_dir))
        matcher = Matcher(extractor.norm, sim.intrinsics, MatcherSettings(**asdict(cfg.matcher)))
        controller = Controller(
            control, sim.working_distance, sim.controllable, basis=sim.twist_basis
        )
        return cls(cfg, sim, extractor, matcher, control, controller, stop_rule(cfg))

    @property
    def max_points(self) -> int:
        return self.cfg.controller.max_points

    def view_key(self) -> dict[str, Any]:
        """Every setting that changes a taught reference view."""
        c = self.cfg.controller
        key = {
            "simulator": self.cfg.simulator,
            "extractor": self.cfg.extractor,
            "matcher": asdict(self.cfg.matcher),
            "probe": [c.probe_translation, c.probe_rotation_deg, c.max_points],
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

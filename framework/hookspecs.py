"""Every hook a plugin can implement, in one place.

A plugin is any module or object with functions marked ``@framework.hookimpl``. Two families:

* **Registration hooks** add interchangeable parts. Each receives a ``register`` callable:
  ``register(name, factory, config=SchemaDataclass)``. ``factory(config, **context)`` builds
  the part; ``config`` is the plugin's structured-config dataclass, used to validate the
  config group before anything runs (unknown keys and wrong types fail with one line);
  ``requires`` names what the factory cannot do without besides its settings (an estimator
  that simulates: ``("rig", "views", "transition")``), so the core asks the part, not its name.
* **Lifecycle hooks** watch a run without the loop knowing the watcher (the Rerun recorder and
  any metrics plugin use them). They receive the run's :class:`framework.runner.RunInfo` and
  must not change what they are given.

Third-party packages expose a plugin module through the ``large_view_servoing`` entry-point
group; the built-in plugins are registered directly (:data:`framework.registry.BUILTINS`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import pluggy

PROJECT = "large_view_servoing"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)

if TYPE_CHECKING:
    from collections.abc import Callable

    from framework.runner import RunInfo, StepRecord

    Register = Callable[..., None]


@hookspec
def register_simulators(register: Register) -> None:
    """Register :class:`framework.simulator.Simulator` factories."""


@hookspec
def register_extractors(register: Register) -> None:
    """Register :class:`framework.extractor.Extractor` factories."""


@hookspec
def register_controllers(register: Register) -> None:
    """Register :class:`framework.controller.Controller` factories (the control law);
    factories receive ``working_distance`` and ``intrinsics``."""


@hookspec
def register_estimators(register: Register) -> None:
    """Register :class:`framework.estimator.Estimator` factories (time-to-convergence)."""


@hookspec
def register_strategies(register: Register) -> None:
    """Register :class:`framework.strategy.Strategy` factories (reference-view switching)."""


@hookspec
def register_perturbations(register: Register) -> None:
    """Register :class:`framework.perturbation.Perturbation` factories (what the live camera
    does to its images)."""


@hookspec
def on_run_start(run: RunInfo) -> None:
    """A run has its reference views taught and is about to take its first step."""


@hookspec
def on_step(run: RunInfo, step: StepRecord) -> None:
    """One control cycle finished (the twist is computed, not yet applied)."""


@hookspec
def on_switch(run: RunInfo, step: StepRecord, previous: str, chosen: str) -> None:
    """The strategy switched the servo target from view ``previous`` to ``chosen``."""


@hookspec
def on_recovery(run: RunInfo, iteration: int, event: dict[str, Any]) -> None:
    """The transition to view ``event["failed"]`` failed (``event["cause"]``) and the run went
    back to ``event["to"]`` (:class:`framework.recovery.Event` as a dict)."""


@hookspec
def on_run_end(run: RunInfo, result: dict[str, Any]) -> None:
    """The run ended (any status); ``result`` is what ``result.json`` holds."""

"""The plugin manager: one registry per kind of part, filled through the hooks.

As pytest and tox do: the built-in plugins (:data:`BUILTINS`, the modules under ``plugins/``)
are registered directly, so a source checkout works whether it is installed or not; third-party
packages add theirs through the ``large_view_servoing`` entry-point group; a config's
``plugins`` list adds modules by name.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.metadata
import inspect
import logging
import re
import typing
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import pluggy
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from framework import hookspecs
from framework.errors import ConfigError, PluginError, PluginNotFound, UserError, check_bools

log = logging.getLogger(__name__)
#: the built-in plugin modules, registered directly (in this order) before any entry point
BUILTINS = (
    "plugins.simulators.globe",
    "plugins.simulators.globe_pybullet",
    "plugins.simulators.cylinder",
    "plugins.extractors.opencv_features",
    "plugins.extractors.sift_klt",
    "plugins.controllers.moments",
    "plugins.controllers.epipolar",
    "plugins.strategies.fixed",
    "plugins.strategies.cost_optimal",
    "plugins.strategies.distance",
    "plugins.strategies.static",
    "plugins.estimators.mlp",
    "plugins.estimators.linear",
    "plugins.estimators.oracle",
    "plugins.perturbations.image",
)
KINDS = ("simulator", "extractor", "controller", "estimator", "strategy", "perturbation")
#: what a factory of each kind may name in ``requires``: the parts the core builds for it
#: only when asked (an estimator that servoes transitions itself: rig, views, transition)
REQUIRABLE = {kind: () for kind in KINDS} | {"estimator": ("rig", "views", "transition")}
PLURAL = {
    "simulator": "simulators",
    "extractor": "extractors",
    "controller": "controllers",
    "estimator": "estimators",
    "strategy": "strategies",
    "perturbation": "perturbations",
}
_HOOKS = {
    "simulator": "register_simulators",
    "extractor": "register_extractors",
    "controller": "register_controllers",
    "estimator": "register_estimators",
    "strategy": "register_strategies",
    "perturbation": "register_perturbations",
}


@dataclass(frozen=True)
class PluginSpec:
    """One registered part."""

    kind: str
    name: str
    factory: Callable[..., Any]
    config: type | None
    source: str
    description: str = ""
    #: what the factory must be given besides its settings (:data:`REQUIRABLE`: an
    #: estimator that simulates, ``("rig", "views", "transition")``), so the core asks the
    #: part, never its name
    requires: tuple[str, ...] = ()


class Registry:
    """Registered parts by kind and name, built from a pluggy plugin manager."""

    def __init__(self, pm: pluggy.PluginManager, broken: dict[str, str] | None = None):
        self.pm = pm
        #: installed plugins that failed to import: name -> why (they are left out; a config
        #: that names what they would have registered says so)
        self.broken = dict(broken or {})
        self._specs: dict[str, dict[str, PluginSpec]] = {k: {} for k in KINDS}
        for kind, hook_name in _HOOKS.items():
            for impl in getattr(pm.hook, hook_name).get_hookimpls():
                source = _source(impl.plugin, _DISTS.get(id(impl.plugin)))
                try:
                    impl.function(register=self._registrar(kind, source))
                except UserError:
                    raise
                except Exception as exc:  # a plugin's bug, named as one line
                    raise PluginError(
                        f"plugin {source}: its {hook_name} hook failed "
                        f"({type(exc).__name__}: {exc})"
                    ) from None

    def _registrar(self, kind: str, source: str) -> Callable[..., None]:
        def register(
            name: str,
            factory: Callable[..., Any],
            config: type | None = None,
            description: str = "",
            requires: tuple[str, ...] = (),
        ) -> None:
            if not isinstance(name, str) or not re.fullmatch(r"[\w.\-]+", name):
                raise PluginError(
                    f"plugin {source}: registers the {kind} name {name!r}; allowed: a string "
                    "of letters, digits, '_', '-' and '.' (what an override can name)"
                )
            if name in self._specs[kind]:
                other = self._specs[kind][name].source
                raise PluginNotFound(f"{kind} '{name}' is registered twice ({other}; {source})")
            if config is not None and not (
                isinstance(config, type) and dataclasses.is_dataclass(config)
            ):
                raise PluginError(
                    f"plugin {source}: {kind} '{name}' registers a config that is not a "
                    "dataclass type"
                )
            if config is not None:
                try:  # a field type OmegaConf cannot hold is the plugin's, not a user's key
                    OmegaConf.structured(config)
                except OmegaConfBaseException as exc:
                    raise PluginError(
                        f"plugin {source}: {kind} '{name}' registers a config OmegaConf "
                        f"cannot hold ({str(exc).splitlines()[0]}); allowed: fields of "
                        "int, float, bool, str, enums, lists and dicts of them, dataclasses"
                    ) from None
            if isinstance(requires, str):  # ("rig") for ("rig",)
                requires = (requires,)
            unknown = [r for r in requires if r not in REQUIRABLE[kind]]
            if unknown:
                allowed = ", ".join(REQUIRABLE[kind]) or (
                    f"no requires (a {kind} is built from its settings alone)"
                )
                raise PluginError(
                    f"plugin {source}: {kind} '{name}' requires {unknown[0]!r}; allowed: {allowed}"
                )
            doc = description or ((factory.__doc__ or "").strip().splitlines() or [""])[0]
            self._specs[kind][name] = PluginSpec(
                kind, name, factory, config, source, doc, tuple(requires)
            )

        return register

    def names(self, kind: str) -> list[str]:
        return sorted(self._specs[kind])

    def specs(self) -> list[PluginSpec]:
        return [s for kind in KINDS for s in sorted(self._specs[kind].values(), key=_name)]

    def get(self, kind: str, name: str) -> PluginSpec:
        try:
            return self._specs[kind][name]
        except KeyError:
            available = ", ".join(self.names(kind)) or "(none registered)"
            broken = "".join(
                f"; plugin '{b}' failed to import ({why})" for b, why in self.broken.items()
            )
            raise PluginNotFound(
                f"unknown {kind} '{name}'; available {PLURAL[kind]}: {available}{broken}"
            ) from None

    def settings(self, kind: str, group: DictConfig | dict) -> tuple[PluginSpec, Any]:
        """Validate a config group (``name`` plus the plugin's own keys) against the plugin's
        schema; returns the spec and the typed settings object."""
        group = OmegaConf.create(group) if isinstance(group, dict) else group
        name = group.get("name")
        if not name:
            raise ConfigError(
                f"{kind}.name is missing; available {PLURAL[kind]}: "
                f"{', '.join(self.names(kind)) or '(none registered)'}"
            )
        spec = self.get(kind, str(name))
        params = {
            k: v for k, v in OmegaConf.to_container(group, resolve=True).items() if k != "name"
        }
        if spec.config is None:
            if params:
                raise ConfigError(f"{kind} '{name}' takes no settings, got: {', '.join(params)}")
            return spec, None
        check_bools(spec.config, params, f"{kind}.")
        try:
            merged = OmegaConf.merge(OmegaConf.structured(spec.config), params)
            settings = OmegaConf.to_object(merged)
        except OmegaConfBaseException as exc:
            unknown = [k for k in params if k not in _fields(spec.config)]
            if unknown:  # e.g. name=mine on a group whose YAML is another plugin's
                raise ConfigError(_foreign_keys(kind, str(name), unknown, spec.config)) from None
            raise ConfigError(_omegaconf_message(kind, exc, spec.config)) from None
        # values of the right type may still be out of range: a settings class with a
        # ``check()`` method raises ConfigError for those
        check = getattr(settings, "check", None)
        if callable(check):
            try:
                check()
            except UserError:
                raise
            except ValueError as exc:  # a plugin's check that says so with a ValueError
                raise ConfigError(f"{kind} '{name}': {exc}") from None
        return spec, settings

    def create(self, kind: str, group: DictConfig | dict, **context: Any) -> Any:
        """Build the part a config group names, passing ``context`` to its factory."""
        spec, settings = self.settings(kind, group)
        return build(spec, settings, **context)


def build(spec: PluginSpec, settings: Any, **context: Any) -> Any:
    """``spec.factory(settings, ...)`` with those of ``context`` (what the core gives a part
    of this kind: a controller the working distance and the intrinsics, say) that the factory
    takes: all of them when it takes ``**kwargs``, else the ones it names, so a plain class
    ``__init__(self, cfg)`` is a factory of any kind."""
    try:
        params = inspect.signature(spec.factory).parameters.values()
    except (TypeError, ValueError):  # no signature to read (a builtin): give it everything
        return spec.factory(settings, **context)
    if not any(p.kind is p.VAR_KEYWORD for p in params):
        named = {p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
        context = {k: v for k, v in context.items() if k in named}
    return spec.factory(settings, **context)


def _name(spec: PluginSpec) -> str:
    return spec.name


def _source(plugin: object, dist: str | None) -> str:
    module = getattr(plugin, "__name__", type(plugin).__name__)
    if module.startswith("plugins."):
        return f"in-tree ({module})"
    if dist is not None:
        return f"package {dist} ({module})"
    return f"registered at run time ({module})"


def _fields(schema: type) -> list[str]:
    return [f.name for f in dataclasses.fields(schema)]


def _foreign_keys(kind: str, name: str, unknown: list[str], schema: type) -> str:
    """Keys the plugin does not have: a mistyped setting, or the group's YAML was written for
    another plugin (``strategy.name=mine`` with an experiment that selects cost_optimal)."""
    keys = ", ".join(f"{kind}.{k}" for k in unknown)
    return (
        f"{keys}: not a setting of {kind} '{name}' (allowed keys: "
        f"{', '.join(_fields(schema)) or 'none'}); where the group's YAML is another "
        f"{kind}'s ({kind}.name={name} over it), drop its keys (~{kind}.{unknown[0]}) or "
        f"select a YAML of '{name}' on hydra.searchpath"
    )


#: what a value of a setting's type is, for the one line a wrong value gets
VALUE_KINDS = {float: "a number", int: "an integer", bool: "true or false", str: "a string"}


def _omegaconf_message(kind: str, exc: OmegaConfBaseException, schema: type) -> str:
    """One line for a value the plugin's settings refuse: a known key says what its values
    are (a number, an integer, ...), an unknown one which keys there are."""
    key = str(getattr(exc, "full_key", None) or getattr(exc, "key", None) or "?")
    msg = str(exc).splitlines()[0]
    try:
        hints = typing.get_type_hints(schema)
    except Exception:  # a schema whose annotations do not resolve: the keys at least
        hints = {}
    if key in hints:
        wanted = VALUE_KINDS.get(hints[key], getattr(hints[key], "__name__", str(hints[key])))
        return f"{kind}.{key}: {msg}; allowed: {wanted}"
    return f"{kind}.{key}: {msg} (allowed keys: {', '.join(_fields(schema))})"


def plugin_manager(
    extra: list[object] | None = None, broken: dict[str, str] | None = None
) -> pluggy.PluginManager:
    """A plugin manager with the hook specs, the :data:`BUILTINS`, every entry-point plugin of
    an installed package, and ``extra`` plugin objects (for tests and embedding).

    An installed plugin that fails to import is left out with one warning, and recorded in
    ``broken`` (name -> why): one broken package must not stop the runs that never use it.
    """
    pm = pluggy.PluginManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    for name in BUILTINS:
        pm.register(importlib.import_module(name), name=name)
    for ep in importlib.metadata.entry_points(group=hookspecs.PROJECT):
        if ep.value in BUILTINS or pm.get_plugin(ep.name) is not None or pm.is_blocked(ep.name):
            continue  # a built-in (an older install of this package still lists its own)
        try:
            plugin = ep.load()
        except (Exception, SystemExit) as exc:  # SystemExit: a module that exits on import
            dist = ep.dist.name if ep.dist else "unknown package"
            why = f"{ep.value}, from {dist}: {type(exc).__name__}: {exc}"
            log.warning("plugin '%s' failed to import and is left out (%s)", ep.name, why)
            if broken is not None:
                broken[ep.name] = why
            continue
        pm.register(plugin, name=ep.name)
        if ep.dist is not None:
            _DISTS[id(plugin)] = f"{ep.dist.name} {ep.dist.version}"
    for plugin in extra or []:
        if not pm.is_registered(plugin):  # a module listed twice, or a built-in listed again
            pm.register(plugin)
    pm.check_pending()  # a misspelt hook (e.g. register_strategy) is an error, not ignored
    return pm


_DISTS: dict[int, str] = {}
_EXTRA: list[object] = []


def add_plugin(plugin: object) -> None:
    """Register a plugin object for every registry built afterwards in this process (used by
    tests and by scripts that embed the framework)."""
    _EXTRA.append(plugin)


def remove_plugin(plugin: object) -> None:
    _EXTRA.remove(plugin)


def load_registry(modules: list[str] | tuple[str, ...] = ()) -> Registry:
    """The registry of every installed plugin, the in-tree ones, those added with
    :func:`add_plugin`, and the importable modules named in ``modules`` (config ``plugins``)."""
    extra = list(_EXTRA)
    named = []
    for name in modules:
        try:
            module = importlib.import_module(name)
        except SystemExit as exc:  # a module that ends the process as it is imported
            raise ConfigError(
                f"plugins: cannot import plugin module '{name}' (it called sys.exit({exc.code}))"
            ) from None
        except ModuleNotFoundError as exc:
            raise ConfigError(
                f"plugins: cannot import plugin module '{name}' ({type(exc).__name__}: {exc}); "
                "allowed: a module in the working directory or on PYTHONPATH"
            ) from None
        except Exception as exc:  # a syntax error, or raising on import
            raise ConfigError(
                f"plugins: cannot import plugin module '{name}' ({type(exc).__name__}: {exc})"
            ) from None
        extra.append(module)
        named.append((name, module))
    broken: dict[str, str] = {}
    try:
        pm = plugin_manager(extra, broken)
    except pluggy.PluginValidationError as exc:
        raise PluginError(f"plugins: {_validation_message(exc)}") from None
    for name, module in named:
        if not pm.get_hookcallers(module):
            raise ConfigError(
                f"plugins: module '{name}' implements no hook of the framework; allowed: a "
                f"module with @hookimpl functions such as {', '.join(_HOOKS.values())}"
            )
    return Registry(pm, broken)


def _validation_message(error: pluggy.PluginValidationError) -> str:
    """pluggy's several lines about a hook implemented with the wrong arguments, as one,
    with the arguments the framework's hook has."""
    text = "; ".join(line.strip() for line in str(error).splitlines() if line.strip())
    hook = re.search(r"for hook '(\w+)'", text)
    spec = getattr(hookspecs, hook.group(1), None) if hook else None
    if spec is None:
        return text
    arguments = ", ".join(inspect.signature(spec).parameters)
    return f"{text}; allowed: {hook.group(1)}({arguments})"

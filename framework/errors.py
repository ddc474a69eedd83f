"""Errors that are the user's to fix: reported as one line and a non-zero exit, no traceback."""

import math


class UserError(Exception):
    """Bad input: a config value, a name, a path. The message says what is wrong and what is
    allowed."""


class ConfigError(UserError):
    """A config value or key that the schemas reject."""


class PluginNotFound(UserError):
    """A config names a plugin that no registered plugin provides."""


class PluginError(UserError):
    """A plugin that cannot be used: its hook failed, or it registers something malformed."""


class UnreachableGoal(ConfigError):
    """The view graph leads nowhere near the goal. ``connected``: whether the start and the
    goal are joined by a chain of views sharing the graph's floor of features (when not, the
    task is outside what any strategy could do, and sweeps count it apart)."""

    def __init__(self, message: str, connected: bool):
        super().__init__(message)
        self.connected = connected


def check_range(
    key: str,
    value: float,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> None:
    """:class:`ConfigError` unless ``value`` is a finite number within ``[low, high]`` (open
    at an end when said): ``key: value; allowed: a finite number > 0 and <= 100``."""
    ok = math.isfinite(value)
    bounds = []
    if low is not None:
        ok = ok and (value > low if low_open else value >= low)
        bounds.append(f"{'>' if low_open else '>='} {low:g}")
    if high is not None:
        ok = ok and (value < high if high_open else value <= high)
        bounds.append(f"{'<' if high_open else '<='} {high:g}")
    if not ok:
        what = (
            "an integer"
            if isinstance(value, int) and not isinstance(value, bool)
            else ("a finite number")
        )
        raise ConfigError(f"{key}: {value:g}; allowed: {what} {' and '.join(bounds)}".rstrip())


def check_bools(schema: type, raw: object, prefix: str = "") -> None:
    """ConfigError for a number given to a true-or-false setting of the dataclass ``schema``
    (``raw``: the values as given, nested mappings): OmegaConf reads any number as one, so
    ``recording.enabled=2`` would be true without a word."""
    import dataclasses
    import typing

    if not (dataclasses.is_dataclass(schema) and isinstance(raw, dict)):
        return
    try:
        hints = typing.get_type_hints(schema)
    except Exception:  # annotations that do not resolve: nothing to check by type
        return
    for f in dataclasses.fields(schema):
        if f.name not in raw:
            continue
        value, hint = raw[f.name], hints.get(f.name)
        if hint is bool and isinstance(value, int | float) and not isinstance(value, bool):
            raise ConfigError(f"{prefix}{f.name}: {value}; allowed: true or false")
        check_bools(hint, value, f"{prefix}{f.name}.")

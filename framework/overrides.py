"""Command-line overrides checked before Hydra composes them: a config-group option that does
not exist is one line and exit code 2, as every other bad value (Hydra itself prints several
lines and exits 1).

Only the choice of an option of a config group is checked here (``simulator=nope``,
``+experiment=nope``, ``controller=full,nope`` in a sweep, ``experiment=sphere`` without the
``+`` an experiment needs); the values are validated by the schemas once composed
(:mod:`framework.schema`).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

#: groups chosen with ``+group=option`` (no default in conf/config.yaml)
APPENDED = frozenset({"experiment"})


def _search_dirs(conf_dir: Path, args: Sequence[str]) -> list[Path]:
    """conf/ and every ``file://`` directory of a ``hydra.searchpath`` override."""
    dirs = [conf_dir]
    for arg in args:
        if arg.lstrip("+").startswith("hydra.searchpath="):
            dirs += [Path(p) for p in re.findall(r"file://([^,\]\s'\"]+)", arg)]
    return dirs


def options(group: str, dirs: Sequence[Path]) -> list[str]:
    """The options of a config group: its YAML files in any of ``dirs``."""
    found = set()
    for d in dirs:
        found |= {p.stem for p in (d / group).glob("*.yaml")}
    return sorted(found)


def _hydra_options(group: str) -> list[str]:
    """The options Hydra and its installed plugins register for one of Hydra's own groups
    (``hydra/launcher``: basic, joblib, submitit_local, ...)."""
    from hydra.core.config_store import ConfigStore
    from hydra.core.plugins import Plugins

    Plugins.instance()  # discovers the installed plugins, which register their configs
    return [name.removesuffix(".yaml") for name in ConfigStore.instance().list(group)]


#: Hydra's flags of a run that change nothing about its overrides
RUN_FLAGS = ("-m", "--multirun", "--run", "-r")
#: Hydra's other flags (help, printing the config, another config): their commands are
#: Hydra's to read, values included
HYDRA_FLAGS = (
    "-h", "--help", "--hydra-help", "--version", "--cfg", "-c", "--info", "-i", "--resolve",
    "--package", "-p", "--config-path", "-cp", "--config-name", "-cn", "--config-dir", "-cd",
    "--shell-completion", "-sc", "--experimental-rerun",
)  # fmt: skip


def check_syntax(conf_dir: Path, args: Sequence[str]) -> str | None:
    """The error line for an option Hydra does not have, an override Hydra's grammar cannot
    read (``stop.max_iterations=[1``, a missing ``=``, a trailing comma, ``range(abc)``), or a
    config group chosen twice (``+experiment=a +experiment=b``): Hydra's own messages are a
    usage block or several lines with a link."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    if any(a.split("=", 1)[0] in HYDRA_FLAGS for a in args):
        return None
    parser, groups = OverridesParser.create(), {}
    dirs = _search_dirs(conf_dir, args)
    for arg in args:
        if arg in RUN_FLAGS:
            continue
        if arg.startswith("-"):
            return (
                f"run: no option '{arg}'; allowed: -m (--multirun), --cfg, --info, --help, "
                "and key=value overrides"
            )
        try:
            parser.parse_override(arg)
        except HydraException as exc:
            why = (str(exc).splitlines() or [""])[0].split(" expecting {")[0]
            return (
                f"'{arg}': not an override ({why}); allowed: key=value, +key=value, "
                "~key, and in a sweep key=a,b or key=range(n)"
            )
        key = arg.split("=", 1)[0]
        group = key.lstrip("+")
        if "=" in arg and "." not in group and any((d / group).is_dir() for d in dirs):
            value = arg.split("=", 1)[1]
            if group in groups:
                return (
                    f"{group}: chosen twice ('{groups[group]}', '{value}'); allowed: one "
                    f"option, or a sweep over several: -m {key}={groups[group]},{value}"
                )
            groups[group] = value
    return None


def check_groups(conf_dir: Path, args: Sequence[str]) -> str | None:
    """The error line for the first override choosing an option no config group has, or
    ``None`` when every choice exists."""
    dirs = _search_dirs(conf_dir, args)
    for arg in args:
        if "=" not in arg or arg.startswith("-") or arg.startswith("~"):
            continue
        key, value = arg.split("=", 1)
        group = key.lstrip("+")
        if group in ("hydra/launcher", "hydra/sweeper"):
            allowed = sorted({*options(group, dirs), *_hydra_options(group)})
            for choice in _choices(value):
                if choice not in allowed:
                    return f"{group}: no option '{choice}'; allowed: {', '.join(allowed)}"
            continue
        if group.startswith("hydra") or "." in group or not any((d / group).is_dir() for d in dirs):
            continue
        allowed = options(group, dirs)
        if group in APPENDED and not key.startswith("+"):
            return (
                f"{group}: '{value}' needs a '+': +{group}={value} (allowed: {', '.join(allowed)})"
            )
        choices = [v for v in _choices(value) if v]
        if value.startswith(("range(", "choice(", "glob(")):
            continue  # a sweep function Hydra expands
        for choice in choices:
            if choice not in allowed and choice != "null":
                return f"{group}: no option '{choice}'; allowed: {', '.join(allowed)}"
    return None


def check_dirs(args: Sequence[str]) -> str | None:
    """The error line for a run or sweep directory (``hydra.run.dir``, ``hydra.sweep.dir``) or
    a ``cache_dir`` that cannot be used: a file where a directory must be (or on its path), or
    a run or sweep directory that cannot be written (read-only), a path that cannot be created
    (``/proc/x``), an empty one or a dangling link: Hydra writes there before a run starts."""
    import os

    for arg in args:
        key, _, value = arg.lstrip("+").partition("=")
        if key not in ("hydra.run.dir", "hydra.sweep.dir", "cache_dir"):
            continue
        if not value.strip():
            return f"{key}: empty; allowed: a directory (created if missing)"
        path = Path(value).expanduser()
        if path.is_symlink() and not path.exists():
            return f"{key}: '{path}' is a link to '{os.readlink(path)}', which does not exist"
        existing = path
        while not existing.exists() and existing != existing.parent:
            existing = existing.parent
        if not existing.is_dir():
            return f"{key}: '{existing}' is a file; allowed: a directory (created if missing)"
        # a cache need not be writable: a complete one is only read (a missing artefact is
        # one line when it cannot be written, framework.cache)
        if key != "cache_dir" and not os.access(existing, os.W_OK | os.X_OK):
            return f"{key}: cannot write in '{existing}' (read-only or not allowed)"
        literal = "${" not in value and "," not in value  # no interpolation, no sweep
        if literal and not path.exists():
            problem = _creatable(key, path)
            if problem:
                return problem
    return None


def _creatable(key: str, path: Path) -> str | None:
    """The error line when directory ``path`` (missing) cannot be created (``/proc/x``, even
    for root, whom ``os.access`` says yes to); it is created to see and removed again, so
    that a refused command leaves nothing behind."""
    made = []
    for part in reversed([path, *path.parents]):
        if part.exists():
            continue
        try:
            part.mkdir()
        except OSError as exc:
            for d in reversed(made):
                d.rmdir()
            return f"{key}: cannot create '{path}' ({exc.strerror or exc})"
        made.append(part)
    for d in reversed(made):
        d.rmdir()
    return None


#: what a sweep's report writes at its top, beside its job directories (framework/report.py)
EARLIER_SWEEP = ("summary.csv", "summary.md", "statistics.csv", "statistics.png", "routes.png",
                 "error.png", "matches.png")  # fmt: skip


def _given(args: Sequence[str], key: str) -> str | None:
    """The literal value of ``key=...`` on the command line (None: not given, swept or
    interpolated)."""
    for arg in args:
        k, _, value = arg.lstrip("+").partition("=")
        if k == key and value and "${" not in value and "," not in value:
            return value
    return None


def _sweep_jobs(sweep: Path) -> list[Path]:
    """The job directories (Hydra's ``.hydra`` inside) directly in a sweep directory."""
    return sorted(d for d in sweep.iterdir() if d.is_dir() and (d / ".hydra").is_dir())


def check_earlier(args: Sequence[str]) -> str | None:
    """The error line for a run (sweep) directory on the command line that holds an earlier
    run's ``result.json`` (an earlier sweep's jobs or summary), unless ``overwrite=true``:
    the new run would write over it, and a sweep's summary would mix both sweeps' jobs."""
    if any(a.lstrip("+") in ("overwrite=true", "overwrite=True") for a in args):
        return None
    sweep = "-m" in args or "--multirun" in args
    key = "hydra.sweep.dir" if sweep else "hydra.run.dir"
    value = _given(args, key)
    if value is None:
        return None
    where = Path(value).expanduser()
    if not where.is_dir():
        return None
    if sweep:
        jobs = _sweep_jobs(where)
        if jobs or any((where / name).exists() for name in EARLIER_SWEEP):
            return (
                f"{key}: '{where}' holds an earlier sweep ({len(jobs)} jobs); allowed: "
                "another directory, or overwrite=true to replace that sweep"
            )
    elif (where / "result.json").exists():
        return (
            f"{key}: '{where}' holds an earlier run (result.json); allowed: another "
            "directory, or overwrite=true to replace that run"
        )
    return None


def clear_earlier(args: Sequence[str]) -> None:
    """With ``overwrite=true`` and a sweep: remove the earlier sweep's job directories and
    report (:data:`EARLIER_SWEEP`) in the sweep directory given on the command line, so that
    none of its jobs is counted as the new sweep's; nothing else there is touched. A run's
    directory needs nothing: the run replaces its earlier result, trace, views and recording
    as it starts (framework/app.py)."""
    import shutil

    if not any(a.lstrip("+") in ("overwrite=true", "overwrite=True") for a in args):
        return
    if "-m" not in args and "--multirun" not in args:
        return
    value = _given(args, "hydra.sweep.dir")
    if value is None or not Path(value).expanduser().is_dir():
        return
    where = Path(value).expanduser()
    for job in _sweep_jobs(where):
        shutil.rmtree(job)
    for name in EARLIER_SWEEP:
        (where / name).unlink(missing_ok=True)


def _choices(value: str) -> list[str]:
    """The values of a sweep list (``a,b``), or the one value."""
    return [v for v in re.split(r",(?![^\[(]*[\])])", value) if v] or [value]


def _missing(cfg, key: str) -> str | None:
    """The error line when ``key`` (dotted) is no setting of ``cfg``."""
    from omegaconf import OmegaConf

    node, path = cfg, []
    for part in key.split("."):
        if not OmegaConf.is_dict(node) or part not in node:
            where = ".".join(path)
            allowed = ", ".join(sorted(map(str, node))) if OmegaConf.is_dict(node) else "none"
            return f"{key}: no such setting; allowed{' in ' + where if where else ''}: {allowed}"
        path.append(part)
        node = node[part]
    return None


def check_keys(conf_dir: Path, args: Sequence[str]) -> str | None:
    """The error line for the first ``key=value`` override (no ``+``) naming a setting the
    composed config does not have, e.g. ``controller.gainz=0.3`` (Hydra's own message
    suggests ``+controller.gainz``, which the schema then refuses). Composes the config, with
    each option of a swept group in turn, only when there is a dotted override to check."""
    pairs = [a.split("=", 1) for a in args if "=" in a and not a.startswith(("-", "~"))]
    plain = {k for k, _ in pairs if "." in k and not k.startswith(("+", "hydra."))}
    if not plain:
        return None
    # the overrides that shape the config (group choices, appended keys), first values only
    base = [(k, _choices(v)) for k, v in pairs if k not in plain]
    variants = [[f"{k}={vs[0]}" for k, vs in base]]
    dirs = _search_dirs(conf_dir, args)
    for j, (key, values) in enumerate(base):
        group = key.lstrip("+")
        if "." in group or not any((d / group).is_dir() for d in dirs):
            continue  # not a config group: its value shapes no other key
        for value in values[1:]:  # every option of a swept group in turn
            variant = list(variants[0])
            variant[j] = f"{key}={value}"
            variants.append(variant)
    from hydra import compose, initialize_config_dir

    for overrides in variants:
        try:
            with initialize_config_dir(str(Path(conf_dir).resolve()), version_base="1.3"):
                cfg = compose("config", overrides=overrides)
        except Exception:  # anything else wrong is Hydra's to say, as before
            return None
        for key in sorted(plain):
            problem = _missing(cfg, key)
            if problem:
                return problem
    return None


def check_shared(conf_dir: Path, args: Sequence[str]) -> str | None:
    """In a sweep (``-m``): the error line for a value every job shares that the checks of a
    run refuse (``workers=-3`` beside ``strategy=a,b``), said once before the sweep instead
    of by each job. The config is composed with the first value of every swept override;
    an error about a swept key, or a setting of a swept group, is left to its jobs."""
    if "-m" not in args and "--multirun" not in args:
        return None
    pairs = [a.split("=", 1) for a in args if "=" in a and not a.startswith(("-", "~"))]
    swept = {
        k.lstrip("+")
        for k, v in pairs
        if len(_choices(v)) > 1 or v.startswith(("range(", "choice(", "glob("))
    }
    if any(v.startswith(("range(", "choice(", "glob(")) for _, v in pairs):
        firsts = None  # a sweep function's first value is Hydra's to expand
    else:
        firsts = [f"{k}={_choices(v)[0]}" for k, v in pairs if not k.startswith("hydra")]
    if firsts is None:
        return None
    from hydra import compose, initialize_config_dir

    from framework.errors import ConfigError
    from framework.registry import load_registry
    from framework.schema import validate

    try:
        with initialize_config_dir(str(Path(conf_dir).resolve()), version_base="1.3"):
            cfg = validate(compose("config", overrides=firsts))
        registry = load_registry(cfg.plugins)
        for kind in ("simulator", "extractor", "controller", "strategy", "estimator"):
            registry.settings(kind, getattr(cfg, kind))
    except ConfigError as exc:
        key = str(exc).split(":", 1)[0]
        if key in swept or key.split(".", 1)[0] in swept:
            return None
        return f"{exc} (shared by every job of the sweep)"
    except Exception:  # anything else is for the jobs to say, as before
        return None
    return None

"""The command line checked before Hydra reads it, so that a mistake is one line and exit
code 2, as every other bad value (Hydra itself prints a usage block or several lines and
exits 1), and nothing is written:

* :func:`check_config_flags`: a ``--config-dir`` that is no directory, a ``--config-name``
  that is no config;
* :func:`check_syntax`: an option Hydra does not have, an override its grammar cannot read,
  a sweep without ``-m``, a group appended twice;
* :func:`check_groups`: an option no config group has (``simulator=nope``, ``controller=a,nope``
  in a sweep, ``experiment=sphere`` without its ``+``, ``hydra/launcher=nope``);
* :func:`check_dirs`, :func:`check_earlier`: a run, sweep or cache directory that cannot be
  used, or a run (sweep) directory holding an earlier one (``overwrite=true`` replaces it,
  :func:`clear_earlier`);
* :func:`check_hydra`: a setting of Hydra's own (``hydra.*``) it does not have, or a value
  not of its type;
* :func:`check_keys`: a key the composed config does not have;
* :func:`check_values`: in a sweep, a bad value every job shares.

Values are read as Hydra reads them (quotes, spaces, sweep functions; a directory's
``${...}`` resolved against the composed config). The groups and keys of commands that
bring a config of their own (``--config-dir``, a ``pkg://`` search path) are Hydra's to
check, and commands that only print (``--cfg``, ``--info``) write nothing to check for.
The values themselves are validated by the schemas once composed (:mod:`framework.schema`).
"""

from __future__ import annotations

import difflib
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


#: Hydra's long options, whose unique prefixes its argument parser accepts too (``--multi``)
LONG_FLAGS = (
    "--multirun", "--run", "--help", "--hydra-help", "--version", "--cfg", "--resolve",
    "--package", "--info", "--config-path", "--config-name", "--config-dir",
    "--shell-completion", "--experimental-rerun",
)  # fmt: skip
SHORT_FLAGS = ("-m", "-r", "-h", "-c", "-p", "-i", "-cp", "-cn", "-cd", "-sc")
#: flags of a run that change nothing about its overrides
RUN_FLAGS = ("-m", "--multirun", "--run", "-r")
#: flags that only print (help, the config, completion): nothing runs, nothing is written
PRINT_FLAGS = ("-h", "--help", "--hydra-help", "--version", "--cfg", "-c", "--info", "-i",
               "--shell-completion", "-sc")  # fmt: skip
#: flags that bring another config: its groups and keys are Hydra's to check
CONFIG_FLAGS = ("--config-path", "-cp", "--config-name", "-cn", "--config-dir", "-cd",
                "--experimental-rerun")  # fmt: skip


def _flag(arg: str) -> str | None:
    """The Hydra flag ``arg`` is (a unique prefix of a long one expanded), or None."""
    name = arg.split("=", 1)[0]
    if name in SHORT_FLAGS or name in LONG_FLAGS:
        return name
    if name.startswith("--"):
        found = [f for f in LONG_FLAGS if f.startswith(name)]
        if len(found) == 1:
            return found[0]
    return None


def _flags(args: Sequence[str]) -> set[str]:
    return {f for f in map(_flag, args) if f is not None}


def prints_only(args: Sequence[str]) -> bool:
    """Whether the command only prints (``--cfg``, ``--info``, ``--help``, ...)."""
    return bool(_flags(args) & set(PRINT_FLAGS))


def _own_config(args: Sequence[str]) -> bool:
    """Whether the command brings config this module does not read (another config
    directory, path or name; a ``pkg://`` search path)."""
    return bool(_flags(args) & set(CONFIG_FLAGS)) or any(
        a.lstrip("+").startswith("hydra.searchpath=") and "pkg://" in a for a in args
    )


def _is_sweep(args: Sequence[str]) -> bool:
    return bool(_flags(args) & {"-m", "--multirun"}) or any(
        a.replace(" ", "") in ("hydra.mode=MULTIRUN", "hydra.mode=multirun") for a in args
    )


def _parsed(arg: str):
    """Hydra's reading of one override (None: not one)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    try:
        return OverridesParser.create().parse_override(arg)
    except HydraException:
        return None


def _values(arg: str) -> list[str] | None:
    """The values of an override as Hydra reads them (quotes and spaces gone, a sweep's list,
    ``sort``, ``shuffle`` and ``range`` expanded); None where only Hydra can expand them
    (``glob``, ``interval``) or for no override."""
    from hydra.errors import HydraException

    o = _parsed(arg)
    if o is None:
        return None
    if o.is_sweep_override():
        try:  # one pass: shuffle() draws anew on every iteration
            return [_unquoted(v) for v in o.sweep_iterator()]
        except (HydraException, ValueError):  # ValueError: range() with a step of 0
            return None
    value = o.value()
    return [value if isinstance(value, str) else "null" if value is None else str(value)]


def _unquoted(value) -> str:
    """A sweep's item as its job receives it: a quoted item without its quotes
    (``strategy='static',cost_optimal`` sweeps ``static``), others as Hydra writes them."""
    from hydra.core.override_parser.types import Override, QuotedString

    if isinstance(value, QuotedString):
        return value.text
    as_str = getattr(Override, "_get_value_element_as_str", None)  # Hydra 1.3's own writing
    return as_str(value) if as_str else str(value)


def _overwrite(args: Sequence[str]) -> bool:
    """Whether ``overwrite`` is set true (as the schema reads a bool: true, yes, on, 1)."""
    for arg in reversed(args):
        if arg.lstrip("+").split("=", 1)[0] == "overwrite":
            values = _values(arg)
            return bool(values) and values[0].lower() in ("true", "yes", "on", "1")
    return False


def check_syntax(conf_dir: Path, args: Sequence[str]) -> str | None:
    """The error line for an option Hydra does not have, an override Hydra's grammar cannot
    read (``stop.max_iterations=[1``, a missing ``=``, a trailing comma, ``range(abc)``), a
    sweep (``seed=0,1``, ``seed=range(2)``) without ``-m``, or a config group appended twice
    (``+experiment=a +experiment=b``): Hydra's own messages are a usage block or several lines
    with a link."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    modes = [
        m
        for m, names in (
            ("--run", ("--run", "-r")),
            ("--multirun", ("-m", "--multirun")),
            ("--cfg", ("--cfg", "-c")),
            ("--info", ("--info", "-i")),
            ("--shell-completion", ("--shell-completion", "-sc")),
        )
        if _flags(args) & set(names)
    ]
    if len(modes) > 1:
        return (
            f"run: {' and '.join(modes)} together; allowed: one of --run, --multirun (-m), "
            "--cfg, --info and --shell-completion"
        )
    bare = [k for k, a in enumerate(args) if _flag(a) in RUN_FLAGS]
    overrides = [k for k, a in enumerate(args) if not a.startswith("-")]
    if any(overrides[0] < k < overrides[-1] for k in bare) if overrides else False:
        flag = args[next(k for k in bare if overrides[0] < k < overrides[-1])]
        return f"run: '{flag}' between the overrides; allowed: before or after them"
    if prints_only(args) or _own_config(args):
        return None  # a flag's value (--cfg job) is no override
    parser, groups = OverridesParser.create(), {}
    dirs = _search_dirs(conf_dir, args)
    skip = False
    for arg in args:
        if skip:  # the value of the flag before
            skip = False
            continue
        flag = _flag(arg)
        if flag is not None:
            skip = flag in ("-p", "--package") and "=" not in arg
            continue
        if arg.startswith("-"):
            return (
                f"run: no option '{arg}'; allowed: -m (--multirun), --cfg, --info, --help, "
                "and key=value overrides"
            )
        try:
            parsed = parser.parse_override(arg)
        except HydraException as exc:
            why = (str(exc).splitlines() or [""])[0].split(" expecting {")[0]
            return (
                f"'{arg}': not an override ({why}); allowed: key=value, +key=value, "
                "~key, and in a sweep key=a,b or key=range(n)"
            )
        if parsed.is_sweep_override() and not _is_sweep(args):
            return (
                f"'{arg}': a sweep in a single run; allowed: one value, or the sweep with -m "
                f"(python -m framework run -m ... {arg})"
            )
        if parsed.is_sweep_override():
            problem = _sweep_problem(arg, parsed, args)
            if problem:
                return problem
        key = arg.split("=", 1)[0]
        group = key.lstrip("+")
        # appending a group twice is Hydra's error; choosing one twice, the last wins
        if key.startswith("+") and "." not in group and any((d / group).is_dir() for d in dirs):
            value = arg.split("=", 1)[1]
            if group in groups:
                return (
                    f"{group}: chosen twice ('{groups[group]}', '{value}'); allowed: one "
                    f"option, or a sweep over several: -m {key}={groups[group]},{value}"
                )
            groups[group] = value
    return None


def _sweep_problem(arg: str, parsed, args: Sequence[str]) -> str | None:
    """The error line for a sweep the basic sweeper cannot run: a ``range`` with a step of 0
    or an empty one, or an ``interval`` (only an optimising sweeper draws from one)."""
    from hydra.core.override_parser.types import IntervalSweep, RangeSweep

    value = parsed.value()
    if isinstance(value, IntervalSweep):
        sweepers = [_values(a) or [""] for a in args if a.lstrip("+").startswith("hydra/sweeper=")]
        if sweepers and sweepers[-1][0] != "basic":
            return None  # an optimising sweeper's to read
        return (
            f"'{arg}': interval() is for an optimising sweeper plugin, and the basic sweeper "
            "runs this sweep; allowed: a list key=a,b,c or key=range(start,stop,step)"
        )
    if isinstance(value, RangeSweep):
        if value.step == 0:
            return f"'{arg}': a range with a step of 0; allowed: a step other than 0"
        if not list(parsed.sweep_string_iterator()):
            return (
                f"'{arg}': an empty range; allowed: start < stop with a positive step "
                "(range(3) is 0, 1, 2), start > stop with a negative one"
            )
    return None


def _is_group(group: str, dirs: Sequence[Path]) -> bool:
    """Whether ``group`` is one of the project's config groups (not Hydra's, not a key)."""
    return (
        not group.startswith("hydra")
        and "." not in group
        and any((d / group).is_dir() for d in dirs)
    )


def _removal_problem(arg: str, args: Sequence[str], dirs: Sequence[Path]) -> str | None:
    """The error line for ``~group`` (or ``~group=option``) that Hydra cannot do or would do
    silently: a group with a default (the run would take the default's place), an appended
    group not appended, or one removed under another option than it was appended with."""
    group, _, option = arg[1:].partition("=")
    if not _is_group(group, dirs):
        return None
    allowed = ", ".join(options(group, dirs))
    if group not in APPENDED:
        return (
            f"{arg}: a config group cannot be removed (the run needs one of its options); "
            f"allowed: {group}=<option>, one of {allowed}"
        )
    chosen = [a.split("=", 1)[1] for a in args if a.startswith(f"+{group}=")]
    if not chosen:  # Hydra: two lines
        return (
            f"{arg}: no +{group}=... to remove; allowed: leaving it out, or +{group}=<option>, "
            f"one of {allowed}"
        )
    if option and option != chosen[-1]:  # Hydra: "Could not delete"
        return (
            f"{arg}: {group} is '{chosen[-1]}' (+{group}={chosen[-1]}); allowed: ~{group} or "
            f"~{group}={chosen[-1]}"
        )
    return None


def check_groups(conf_dir: Path, args: Sequence[str]) -> str | None:
    """The error line for the first override choosing an option no config group has (or
    ``null``, or nothing), choosing one with ``++``, or removing a group
    (:func:`_removal_problem`); ``None`` when every choice exists (values as Hydra reads them:
    quotes, spaces and sweep functions undone)."""
    if _own_config(args):
        return None
    dirs = _search_dirs(conf_dir, args)
    for arg in args:
        if arg.startswith("~"):
            problem = _removal_problem(arg, args, dirs)
            if problem:
                return problem
            continue
        if "=" not in arg or arg.startswith("-"):
            continue
        key, value = arg.split("=", 1)
        group = key.lstrip("+")
        hydras = group in ("hydra/launcher", "hydra/sweeper")
        if not hydras and not _is_group(group, dirs):
            continue
        allowed = options(group, dirs)
        if key.startswith("++") and not hydras:  # Hydra: a traceback
            plus = "+" if group in APPENDED else ""
            return (
                f"{key}={value}: ++ sets a setting, not a config group's option; allowed: "
                f"{plus}{group}={value}"
            )
        if hydras:
            allowed = sorted({*allowed, *_hydra_options(group)})
        elif group in APPENDED and not key.startswith("+"):
            return (
                f"{group}: '{value}' needs a '+': +{group}={value} (allowed: {', '.join(allowed)})"
            )
        for choice in _values(arg) or []:  # None: a sweep only Hydra expands (glob)
            if choice == "null":  # Hydra's traceback: a group's option must be a name
                return f"{group}: null; allowed: one of its options, {', '.join(allowed)}"
            if choice == "":  # Hydra: "Could not find 'group/'" and its search path
                return f"{group}: empty; allowed: one of its options, {', '.join(allowed)}"
            if choice not in allowed:
                from framework.registry import KINDS

                plugin = (  # a plugin of a module given with plugins=[...] has no YAML
                    f" (a plugin without a YAML of its own: {group}.name={choice})"
                    if group in KINDS and any(a.lstrip("+").startswith("plugins=") for a in args)
                    else ""
                )
                return f"{group}: no option '{choice}'; allowed: {', '.join(allowed)}{plugin}"
            problem = _option_file(group, str(choice), dirs) if not hydras else None
            if problem:
                return problem
    return None


def _option_file(group: str, choice: str, dirs: Sequence[Path]) -> str | None:
    """The error line for an option's YAML file that Hydra would fail on with a traceback
    (no YAML, or no mapping), or that names no plugin in a plugin group (the group's default
    plugin would then be given its settings)."""
    import yaml

    from framework.registry import KINDS  # the groups that choose a plugin (``name:``)

    for d in dirs:  # the first found is the one Hydra reads (conf/, then the search path)
        path = d / group / f"{choice}.yaml"
        if not path.is_file():
            continue
        try:
            text = path.read_text()
            content = yaml.safe_load(text)
        except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
            mark = getattr(exc, "problem_mark", None)
            why = getattr(exc, "problem", None) or type(exc).__name__
            if mark is not None:
                why = f"{why} at line {mark.line + 1}, column {mark.column + 1}"
            return f"{group}={choice}: {path} is no YAML ({why}); allowed: a YAML mapping"
        if content is not None and not isinstance(content, dict):
            return (
                f"{group}={choice}: {path} is a YAML {type(content).__name__}; allowed: a "
                "mapping of settings"
            )
        named = isinstance(content, dict) and ("name" in content or "defaults" in content)
        elsewhere = re.search(r"^#\s*@package\b", text, re.M)  # its keys go where it says
        if group in KINDS and not named and not elsewhere:
            return (
                f"{group}={choice}: {path} names no {group} plugin; allowed: a mapping with "
                f"'name:' (python -m framework plugins lists them) and its settings"
            )
        if group in APPENDED and isinstance(content, dict) and not elsewhere:
            # its keys would land under experiment: ("experiment: '{...}'; allowed: a string")
            return (
                f"+{group}={choice}: {path} sets the config's keys without '# @package "
                f"_global_' on its first line, so they would all go under '{group}:'; allowed: "
                "that line first, as in conf/experiment/*.yaml"
            )
        return None
    return None


def check_dirs(args: Sequence[str]) -> str | None:
    """The error line for a run or sweep directory (``hydra.run.dir``, ``hydra.sweep.dir``) or
    a ``cache_dir`` that cannot be used: a file where a directory must be (or on its path), or
    a run or sweep directory that cannot be written (read-only), a path that cannot be created
    (``/proc/x``), an empty one or a dangling link: Hydra writes there before a run starts."""
    import os

    for searched in _search_dirs(Path("."), args)[1:]:  # Hydra: a warning, then no option
        if not searched.is_dir():
            return (
                f"hydra.searchpath: file://{searched} is no directory; allowed: existing "
                "directories of config groups, [file://DIR,...]"
            )
    for arg in args:
        key, _, value = arg.lstrip("+").partition("=")
        if key not in ("hydra.run.dir", "hydra.sweep.dir", "cache_dir"):
            continue
        read = _read(args, arg) if value.strip() else value  # as Hydra reads it
        if read is None and "${" in value and "${hydra:" not in value:
            problem = _unresolved(args, arg)
            if problem:  # Hydra: a traceback while formatting its own error
                return f"{key}: '{value}': {problem}; allowed: ${{...}} of the config's keys"
        literal = read is not None  # no sweep, no interpolation left
        value = read if literal else value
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
        if literal and not path.exists():
            problem = _creatable(key, path)
            if problem:
                return problem
        if literal and path.is_dir() and key != "cache_dir":
            problem = _hydra_files(key, path)
            if problem:
                return problem
    return None


def _is(path: Path, kind: str) -> bool:
    """Whether something is at ``path``: ``kind`` "file", anything but a directory; "dir",
    anything but a file."""
    return path.exists() and (not path.is_dir() if kind == "file" else not path.is_file())


#: what Hydra writes in a run directory (a directory, files; with conf/config.yaml's
#: hydra.job.name and output_subdir) and at the top of a sweep's (a file)
_HYDRA_DIRS = {"hydra.run.dir": (".hydra",), "hydra.sweep.dir": ()}
_HYDRA_FILES = {
    "hydra.run.dir": (
        "run.log",
        ".hydra/config.yaml",
        ".hydra/hydra.yaml",
        ".hydra/overrides.yaml",
    ),
    "hydra.sweep.dir": ("multirun.yaml",),
}


def _hydra_files(key: str, path: Path) -> str | None:
    """The error line when a run or sweep directory holds a file where Hydra writes a
    directory, or a directory where it writes a file (Hydra would fail with a traceback)."""
    wrong = [(n, "a file", "a directory") for n in _HYDRA_DIRS[key] if _is(path / n, "file")]
    wrong += [(n, "a directory", "a file") for n in _HYDRA_FILES[key] if _is(path / n, "dir")]
    for name, found, wanted in wrong:
        return (
            f"{key}: '{path / name}' is {found} where Hydra writes {wanted}; allowed: "
            f"{wanted}, or nothing there"
        )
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


def _read(args: Sequence[str], arg: str) -> str | None:
    """The one value of override ``arg`` as Hydra reads it: quotes undone, a ``${...}``
    resolved against the config the command composes (None: a sweep, or an interpolation
    only Hydra's run resolves, ``${hydra:...}``)."""
    o, values = _parsed(arg), _values(arg)
    if o is None or o.is_sweep_override() or values is None or len(values) != 1:
        return None
    if "${" not in values[0]:
        return values[0]
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from framework.app import CONF_DIR

    overrides = [a for a in args if not a.startswith("-")]
    try:
        with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
            cfg = compose("config", overrides=overrides, return_hydra_config=True)
        return str(OmegaConf.select(cfg, o.key_or_group, throw_on_resolution_failure=True))
    except Exception:  # Hydra's to resolve, or to refuse, as before
        return None


def _first_job(args: Sequence[str]) -> list[str]:
    """The overrides of ``args`` as the first job of their sweep gets them (a swept override's
    first value; flags left out)."""
    out = []
    for arg in args:
        if arg.startswith("-"):
            continue
        parsed = _parsed(arg)
        values = _values(arg) if parsed is not None and parsed.is_sweep_override() else None
        out.append(f"{arg.split('=', 1)[0]}={values[0]}" if values else arg)
    return out


def _unresolved(args: Sequence[str], arg: str) -> str | None:
    """Why ``arg``'s ``${...}`` does not resolve against the config the command composes (its
    first line), or None when it does or the config does not compose (the others' to say)."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf
    from omegaconf.errors import InterpolationResolutionError

    from framework.app import CONF_DIR

    try:
        with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
            cfg = compose("config", overrides=_first_job(args), return_hydra_config=True)
    except Exception:
        return None
    try:
        OmegaConf.select(cfg, arg.lstrip("+").split("=", 1)[0], throw_on_resolution_failure=True)
    except InterpolationResolutionError as exc:
        return (str(exc).splitlines() or [""])[0]
    except Exception:
        return None
    return None


def _given(args: Sequence[str], key: str) -> str | None:
    """The value of ``key=...`` on the command line as Hydra reads it (None: not given,
    swept, or interpolated beyond what the composed config resolves)."""
    for arg in reversed(args):  # Hydra takes the last
        if arg.lstrip("+").partition("=")[0] == key:
            return _read(args, arg) or None
    return None


def _sweep_jobs(sweep: Path) -> list[Path]:
    """The job directories directly in a sweep directory (Hydra's ``.hydra`` or a
    ``result.json`` inside: ``hydra.output_subdir=null`` leaves no ``.hydra``)."""
    return sorted(
        d
        for d in sweep.iterdir()
        if d.is_dir() and ((d / ".hydra").is_dir() or (d / "result.json").is_file())
    )


def check_earlier(args: Sequence[str]) -> str | None:
    """The error line for a run (sweep) directory on the command line that holds an earlier
    run's ``result.json`` (an earlier sweep's jobs or summary), unless ``overwrite=true``:
    the new run would write over it, and a sweep's summary would mix both sweeps' jobs. A
    sweep's directory is never a run's, nor the other way round, ``overwrite=true`` or not:
    the report of the sweep would count the run as one of its jobs; nor does either go inside
    an earlier run or sweep (a run's own directory replaced with ``overwrite=true`` aside).
    A run given only a ``hydra.sweep.dir`` (a sweep only a ``hydra.run.dir``) is refused too:
    Hydra would ignore the directory."""
    if prints_only(args):
        return None
    sweep = _is_sweep(args)
    key = "hydra.sweep.dir" if sweep else "hydra.run.dir"
    other = "hydra.run.dir" if sweep else "hydra.sweep.dir"
    value = _given(args, key)
    if value is None and _given(args, other) is not None:
        # Hydra would ignore it, and write where the user did not look
        what = "a multirun (-m) writes its jobs to" if sweep else "a single run writes to"
        also = "" if sweep else " (or -m for a sweep)"
        return f"{other}: {what} {key}, not {other}; allowed: {key}=DIR{also}"
    if value is None:
        return None
    where = Path(value).expanduser()
    replacing = not sweep and _overwrite(args) and (where / "result.json").is_file()
    inside = None if replacing else _inside_earlier(where)
    if inside:
        return (
            f"{key}: '{where}' lies inside {inside}, whose report would count it; allowed: a "
            "directory outside it"
        )
    if not where.is_dir():
        return None
    if (where / "result.json").is_dir():  # no run's: where this run's result would go
        return (
            f"{key}: '{where / 'result.json'}' is a directory, where the run writes its "
            "result; allowed: move it out of the way, or another directory"
        )
    from framework.report import REPORT_FILES

    jobs = _sweep_jobs(where)
    earlier_sweep = bool(jobs) or any((where / name).exists() for name in REPORT_FILES)
    # a run's own directory has its result.json or .hydra/ at the top (and may hold a report
    # of that run, or runs of its own below); a sweep's has Hydra's multirun.yaml, or jobs only
    from framework.app import earlier_input_error

    # a run refused for its input left a result.json saying so, and nothing else worth keeping
    earlier_run = (where / "result.json").exists() and not earlier_input_error(
        where / "result.json"
    )
    a_run = earlier_run or (where / ".hydra").is_dir()
    a_sweep = (where / "multirun.yaml").exists() or (bool(jobs) and not a_run)
    if sweep and earlier_run:
        return (
            f"{key}: '{where}' holds an earlier run (result.json), not a sweep; allowed: "
            "another directory (overwrite=true replaces a sweep with a sweep)"
        )
    if not sweep and a_sweep:
        return (
            f"{key}: '{where}' holds an earlier sweep ({len(jobs)} jobs), not a run; allowed: "
            "another directory (overwrite=true replaces a run with a run)"
        )
    from framework.app import RUNNING, live_owner

    owner = live_owner(where / RUNNING) if (where / RUNNING).exists() else None
    if owner and not sweep:  # not an earlier run: one under way
        return (
            f"{key}: another run ({owner}) is writing to {where}; allowed: another {key}, or "
            "wait until it ends"
        )
    if _overwrite(args):
        return None
    if sweep and earlier_sweep:
        return (
            f"{key}: '{where}' holds an earlier sweep ({len(jobs)} jobs); allowed: "
            "another directory, or overwrite=true to replace that sweep"
        )
    if not sweep and earlier_run:
        return (
            f"{key}: '{where}' holds an earlier run (result.json); allowed: another "
            "directory, or overwrite=true to replace that run"
        )
    return None


def replaced_run_dir(args: Sequence[str]) -> Path | None:
    """The directory of a single run that ``overwrite=true`` lets replace an earlier run
    there (its ``hydra.run.dir``), or None (a sweep, no directory given, nothing written)."""
    if prints_only(args) or _is_sweep(args) or not _overwrite(args):
        return None
    value = _given(args, "hydra.run.dir")
    return None if value is None else Path(value).expanduser()


def _inside_earlier(where: Path) -> str | None:
    """The earlier run (a directory with its ``result.json``, a sweep's job among them) or
    sweep (Hydra's ``multirun.yaml``) that ``where`` lies inside, if any: a report counts every
    ``result.json`` below its directory."""
    for parent in where.resolve().parents:
        if (parent / "result.json").is_file():
            return f"the earlier run '{parent}'"
        if (parent / "multirun.yaml").is_file():
            return f"the earlier sweep '{parent}'"
    return None


def clear_earlier(sweep: Path) -> None:
    """Remove the earlier sweep's job directories and report (``REPORT_FILES``) in
    ``sweep`` (``overwrite=true``, when Hydra starts the new sweep:
    :class:`framework.callbacks.SweepReport`), so that none of its jobs is counted as the new
    sweep's; nothing else there is touched. A run's directory needs nothing: the run replaces
    its earlier result, trace, views and recording as it starts (framework/app.py)."""
    import shutil

    from framework.report import REPORT_FILES

    if not sweep.is_dir():
        return
    for job in _sweep_jobs(sweep):
        shutil.rmtree(job)
    for name in REPORT_FILES:
        (sweep / name).unlink(missing_ok=True)


#: config groups whose settings are a plugin's (a key the YAML lacks may still be one)
PLUGIN_GROUPS = ("simulator", "extractor", "controller", "estimator", "strategy", "perturbation")


def _missing(cfg, key: str) -> str | None:
    """The error line when ``key`` (dotted; a list's items by index) is no setting of
    ``cfg``."""
    from omegaconf import OmegaConf

    node, path = cfg, []
    for part in key.split("."):
        where = ".".join(path)
        if OmegaConf.is_list(node):
            if not part.isdigit() or int(part) >= len(node):
                return f"{key}: no such item; allowed in {where}: 0 to {len(node) - 1}"
            node = node[int(part)]
        elif not OmegaConf.is_dict(node) or part not in node:
            names = sorted(map(str, node)) if OmegaConf.is_dict(node) else []
            near = difflib.get_close_matches(part, names, n=1)
            allowed = (", ".join(names) or "none") + (f" (nearest: {near[0]})" if near else "")
            line = f"{key}: no such setting; allowed{' in ' + where if where else ''}: {allowed}"
            if where in PLUGIN_GROUPS and not near:  # a plugin's setting its YAML lacks
                line += f"; a setting the {where} plugin has but its YAML lacks: +{key}=..."
            return line
        else:
            node = node[part]
        path.append(part)
    return None


def check_task(conf_dir: Path, args: Sequence[str]) -> str | None:
    """The error line for task overrides that contradict each other on the command line:
    ``task.start`` / ``task.goal`` given with random pairs (the pair's views replace them),
    ``task=random_pairs`` with ``task.pairs=0`` (no pairs: the experiment's own task), or
    a ``task.pair`` (a sweep's ``range(60)``) beyond the pairs drawn, said before any job runs
    rather than by each job past the end."""
    given: dict[str, list[str]] = {}
    for arg in args:
        key, eq, _ = arg.lstrip("+~").partition("=")
        if eq and not arg.startswith("-") and key.startswith("task"):
            values = _values(arg)
            if values is None:
                return None  # only Hydra can read it: the run says what is wrong
            given[key] = values
    pairs = given.get("task.pairs")
    drawn = given.get("task") == ["random_pairs"]
    if drawn and pairs is not None and "0" in pairs:
        return (
            "task.pairs: 0 with task=random_pairs, which would run the experiment's own task; "
            "allowed: 1 or more (or task=perturbed for one start near the goal)"
        )
    if pairs is None and drawn:
        from omegaconf import OmegaConf

        pairs = [str(OmegaConf.load(Path(conf_dir) / "task" / "random_pairs.yaml").pairs)]
    if not pairs or not all(v.isdigit() for v in pairs) or "0" in pairs:
        return None
    for key in ("task.start", "task.goal"):
        if key in given:
            return (
                f"{key}: not used with random pairs (task.pairs={pairs[0]}: pair task.pair's "
                f"views are the start and the goal); allowed: {key} with task=perturbed (the "
                "default), or random pairs without it"
            )
    most = min(int(v) for v in pairs)
    beyond = [v for v in given.get("task.pair", []) if v.isdigit() and int(v) >= most]
    if beyond:
        return (
            f"task.pair: {beyond[0]}; allowed: 0 to {most - 1} (task.pairs={most}; more pairs: "
            f"task.pairs={int(max(beyond, key=int)) + 1})"
        )
    return None


def check_keys(conf_dir: Path, args: Sequence[str]) -> str | None:
    """The error line for the first ``key=value`` override (no ``+``) naming a setting the
    composed config does not have, e.g. ``controller.gainz=0.3`` or ``overwrit=true`` (Hydra's
    own message suggests ``+controller.gainz``, which the schema then refuses). Composes the
    config, with each option of a swept group in turn, only when there is a setting (a dotted
    key, or a top-level key that is no config group) to check."""
    if _own_config(args):
        return None
    pairs = [a.split("=", 1) for a in args if "=" in a and not a.startswith(("-", "~"))]
    dirs = _search_dirs(conf_dir, args)
    plain = {
        k
        for k, _ in pairs
        if not k.startswith(("+", "hydra"))
        and ("." in k or ("/" not in k and not any((d / k).is_dir() for d in dirs)))
    }
    if not plain:
        return None
    # the overrides that shape the config (group choices, appended keys), first values only
    base = [(k, _values(f"{k}={v}") or [v]) for k, v in pairs if k not in plain]
    variants = [[f"{k}={vs[0]}" for k, vs in base]]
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


def check_values(conf_dir: Path, args: Sequence[str]) -> str | None:
    """In a sweep: the error line for a value every job shares that the checks of a run
    refuse (the schema's ranges, the plugins' settings; ``workers=-3`` beside
    ``strategy=a,b``), said once before the sweep instead of by each job. The config is
    composed for a few of its jobs (the first, second and last value of every swept
    override); an error all of them share, about a key that is not swept nor a setting of a
    swept group, is the sweep's. Anything else is left to the jobs; a single run's bad value
    is said by the run, whose result.json keeps it."""
    if not _is_sweep(args) or _own_config(args):
        return None  # a run's own directory says what was wrong (its result.json)
    chosen = []  # (key, the sweep's values) or (the override as given, None)
    for arg in args:
        searchpath = arg.lstrip("+").startswith("hydra.searchpath=")  # composes with it
        if arg.startswith("-") or (arg.lstrip("+~").startswith("hydra") and not searchpath):
            continue
        o = _parsed(arg)
        if o is None:
            return None
        if not o.is_sweep_override():
            chosen.append((arg, None))
            continue
        values = _values(arg)
        if not values:
            return None  # a sweep only Hydra expands (glob, interval)
        chosen.append((arg.split("=", 1)[0], values))
    swept = {k.lstrip("+") for k, vs in chosen if vs is not None and len(vs) > 1}
    widest = max((len(vs) for _, vs in chosen if vs is not None), default=1)
    picks = sorted({0, min(1, widest - 1), widest - 1})
    from hydra import compose, initialize_config_dir

    from framework.errors import UserError
    from framework.registry import KINDS, load_registry
    from framework.schema import validate

    problems = []
    for k in picks:
        overrides = [
            key if vs is None else f"{key}={vs[min(k, len(vs) - 1)]}" for key, vs in chosen
        ]
        try:
            with initialize_config_dir(str(Path(conf_dir).resolve()), version_base="1.3"):
                cfg = validate(compose("config", overrides=overrides))
            registry = load_registry(cfg.plugins)
            for kind in KINDS:
                registry.settings(kind, getattr(cfg, kind))
        except UserError as exc:  # a value, or the plugins (a module, what it registers)
            problems.append(str(exc))
            continue
        except Exception:  # anything else is for the run or its jobs to say, as before
            return None
        return None  # one of the jobs passes: what the others lack is theirs to say
    keys = {m.split(":", 1)[0] for m in problems}
    key = next(iter(keys))
    if len(keys) > 1 or key in swept or key.split(".", 1)[0] in swept:
        return None
    return f"{problems[0]} (shared by every job of the sweep)"


def _flag_values(args: Sequence[str], names: Sequence[str]) -> list[str]:
    """The values given to the flags ``names`` (``--config-dir D``, ``-cd D``,
    ``--config-dir=D``)."""
    out = []
    for k, arg in enumerate(args):
        name, eq, value = arg.partition("=")
        if _flag(name) not in names:
            continue
        if eq:
            out.append(value)
        elif k + 1 < len(args):
            out.append(args[k + 1])
        else:
            out.append("")
    return out


def check_config_flags(conf_dir: Path, args: Sequence[str]) -> str | None:
    """The error line for a ``--config-dir`` that is no directory, or a ``--config-name``
    that no primary config of conf/ (or of a ``--config-dir``) is (Hydra's messages: several
    lines with the search path; a ``--config-path`` of the command's own is Hydra's to read)."""
    dirs = [Path(conf_dir)]
    for value in _flag_values(args, ("--config-dir", "-cd")):
        path = Path(value).expanduser()
        if not value or not path.is_dir():
            what = "empty" if not value else f"'{value}': no such directory"
            return f"run: --config-dir {what}; allowed: a directory of configs (added to conf/'s)"
        dirs.append(path)
    if _flag_values(args, ("--config-path", "-cp")):
        return None
    for value in _flag_values(args, ("--config-name", "-cn")):
        names = sorted({p.stem for d in dirs for p in d.glob("*.yaml")})
        if value.removesuffix(".yaml") not in names:
            return (
                f"run: --config-name '{value}': no such config; allowed: {', '.join(names)} "
                "(the primary configs of conf/ and of any --config-dir)"
            )
    return None


#: what a value of Hydra's own settings must be, by the type OmegaConf checks it against
_HYDRA_TYPES = {bool: "true or false", int: "an integer", float: "a number", str: "a string"}


def _hydra_allowed(cfg, key: str) -> str:
    """What ``key`` (a setting of Hydra's config) allows, from its node's type."""
    from enum import Enum

    from omegaconf import OmegaConf

    parent, _, name = key.rpartition(".")
    try:
        node = OmegaConf.select(cfg, parent)._get_node(name)
        kind, optional = node._metadata.ref_type, node._metadata.optional
    except Exception:
        return ""
    if isinstance(kind, type) and issubclass(kind, Enum):
        allowed = ", ".join(m.name for m in kind)
    else:
        allowed = _HYDRA_TYPES.get(kind, "")
    return f"{allowed}, or null" if allowed and optional else allowed


def check_hydra(conf_dir: Path, args: Sequence[str]) -> str | None:
    """The error line for the first override of one of Hydra's own settings (``hydra.*``,
    no ``+``) that Hydra's config does not have (``hydra.run.dirx``, a launcher's setting
    another launcher has) or whose value is not of its type (``hydra.job.chdir=maybe``,
    ``hydra.mode=RUNX``): Hydra's messages are several lines."""
    if _own_config(args):
        return None
    own = [
        a
        for a in args
        if "=" in a
        and a.split("=", 1)[0].startswith("hydra.")
        and not a.split("=", 1)[0].startswith("hydra.searchpath")
    ]
    if not own:
        return None
    # the config as the sweep's first job gets it
    shaping = _first_job([a for a in args if not a.startswith("~") and a not in own])
    from hydra import compose, initialize_config_dir

    def composed(extra: list[str]):
        with initialize_config_dir(str(Path(conf_dir).resolve()), version_base="1.3"):
            return compose("config", overrides=[*shaping, *extra], return_hydra_config=True)

    try:
        cfg = composed([])
    except Exception:  # anything else wrong is for the other checks, or Hydra, to say
        return None
    for arg in own:
        key = arg.split("=", 1)[0]
        problem = _missing(cfg, key)
        if problem:
            return problem
        values = _values(arg)
        value = values[0] if values else arg.split("=", 1)[1]
        parsed = _parsed(arg)
        swept = parsed is not None and parsed.is_sweep_override()
        first = f"{key}={value}" if swept else arg  # as given, quotes and all; a sweep's first
        try:
            composed([first])
        except Exception as exc:
            allowed = _hydra_allowed(cfg, key)
            if allowed:
                return f"{key}: '{value}'; allowed: {allowed}"
            cause = exc.__cause__ if exc.__cause__ is not None else exc
            return f"{key}: '{value}': {(str(cause).splitlines() or [''])[0]}"
        if key == "hydra.launcher.n_jobs" and "0" in (values or []):  # joblib's traceback
            return (
                f"{key}: 0; allowed: an integer >= 1 (parallel jobs), or negative (-1: one per "
                "core, -2: all cores but one)"
            )
    return None


def check_composes(conf_dir: Path, args: Sequence[str]) -> str | None:
    """The error line for a config Hydra cannot compose for another reason than the command
    line's own overrides (which the checks above read): a ``defaults:`` list in a user's
    option or experiment file naming an option no group has. Hydra's message is several
    lines with its search path; a sweep is composed as its first job."""
    if _own_config(args) or prints_only(args):
        return None
    from hydra import compose, initialize_config_dir
    from hydra.errors import MissingConfigException

    first = _first_job(args)
    jobs = [first]  # and each other option of a swept group, the rest as the first job
    dirs = _search_dirs(conf_dir, args)
    for k, arg in enumerate(a for a in args if not a.startswith("-")):
        key = arg.split("=", 1)[0]
        if _is_group(key.lstrip("+"), dirs):
            jobs += [[*first[:k], f"{key}={v}", *first[k + 1 :]] for v in (_values(arg) or [])[1:]]
    try:
        with initialize_config_dir(str(Path(conf_dir).resolve()), version_base="1.3"):
            for job in jobs:
                compose("config", overrides=job, return_hydra_config=True)
    except MissingConfigException as exc:
        said = (str(exc).splitlines() or [""])[0].rstrip(".")
        group = (exc.missing_cfg_file or "").rpartition("/")[0]
        allowed = ", ".join(exc.options) if exc.options else ""
        if not allowed and group:
            allowed = ", ".join(options(group, dirs))
        return f"{said}; allowed: {allowed or 'an option its group has'}"
    except Exception:  # the other checks', or the run's, to say
        return None
    return None


def check_arguments(conf_dir: Path, args: Sequence[str]) -> str | None:
    """The error line for the first thing wrong with ``python -m framework run ARGS``, from
    each check above in turn, or None: what the command line says before Hydra runs (and a
    script that launches runs can say before any of them starts)."""
    writes = not prints_only(args)  # --cfg, --info, --help write nothing
    return (
        check_config_flags(conf_dir, args)
        or check_syntax(conf_dir, args)
        or check_groups(conf_dir, args)
        or check_hydra(conf_dir, args)
        or (writes and (check_dirs(args) or check_earlier(args)))
        or check_keys(conf_dir, args)
        or check_task(conf_dir, args)
        or (writes and check_values(conf_dir, args))
        or check_composes(conf_dir, args)
        or None
    )

"""Argument types the benchmarks share: a bad flag is argparse's one line and exit 2."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path


def at_least(low: int) -> Callable[[str], int]:
    """An integer of at least ``low``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}'; allowed: an integer >= {low}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"{value}; allowed: an integer >= {low}")
        return value

    return parse


def numbers(low: float, high: float) -> Callable[[str], list[float]]:
    """Comma-separated numbers in ``[low, high]``, at least one."""

    def parse(text: str) -> list[float]:
        allowed = f"allowed: numbers in {low:g}..{high:g}, comma-separated"
        try:
            values = [float(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}'; {allowed}") from None
        if not values or any(not low <= v <= high for v in values):
            raise argparse.ArgumentTypeError(f"'{text}'; {allowed}")
        return values

    return parse


def whole_numbers(low: int) -> Callable[[str], list[int]]:
    """Comma-separated whole numbers of at least ``low``, at least one."""

    def parse(text: str) -> list[int]:
        allowed = f"'{text}'; allowed: whole numbers >= {low}, comma-separated"
        try:
            values = [int(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise argparse.ArgumentTypeError(allowed) from None
        if not values or min(values) < low:
            raise argparse.ArgumentTypeError(allowed)
        return values

    return parse


def directory(text: str) -> Path:
    """A directory, created if missing: what the framework's own command line accepts for
    ``cache_dir`` (:func:`framework.overrides.check_dirs`: not a file nor under one, not
    empty, no dangling link, creatable)."""
    from framework.overrides import check_dirs

    problem = check_dirs([f"cache_dir={text}"])
    if problem:
        raise argparse.ArgumentTypeError(problem.split(": ", 1)[1])
    return Path(text).expanduser()


def first_problem(commands: list[tuple[str, list[str]]]) -> str | None:
    """The framework's own error line for the first of ``commands`` (a label, and the ``run``
    arguments) it would refuse, labelled, said before any of them runs: a misspelt strategy
    or a bad override would otherwise show only in a log, after the scenes before it had
    run."""
    from framework.overrides import check_arguments

    conf = Path(__file__).resolve().parents[1] / "conf"
    for label, args in commands:
        problem = check_arguments(conf, args)
        if problem:
            return f"{label}: {problem}"
    return None


def run_arguments(args: list[str], where: Path, sweep: bool) -> list[str]:
    """``python -m framework run`` arguments that put a run (or a sweep, ``-m``) in ``where``,
    replacing what an earlier one left there."""
    key = "hydra.sweep.dir" if sweep else "hydra.run.dir"
    return [*(["-m"] if sweep else []), *args, f"{key}={where}", "overwrite=true"]

"""What the benchmarks share: their parser (a bad flag is one line and exit 2), argument types,
the framework runs they launch, and Ctrl-C (``interrupted``, exit 130, as the framework's)."""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

from framework.cli import OneLineParser

#: seconds a framework run gets to close its results after an interrupt
CLOSING_S = 120


def argument_parser(description: str) -> argparse.ArgumentParser:
    """The benchmark's parser: its errors on one line (what is wrong; the usage), exit 2."""
    return OneLineParser(description=description)


def entry(main: Callable[[], int]) -> int:
    """``main()``'s exit code; Ctrl-C (or SIGTERM) is one line and 130, as a framework run's,
    once the runs it launched have closed their results (:func:`child`)."""
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        return main()
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def child(command: list[str], **popen) -> subprocess.CompletedProcess:
    """``subprocess.run(command, **popen)``, except on an interrupt: the run is asked to stop
    (SIGINT: a terminal's Ctrl-C reaches it too, a ``kill`` of this process only this one) and
    given :data:`CLOSING_S` to close its results and its sweep's summary, where
    ``subprocess.run`` would kill it outright."""
    capture = popen.pop("capture_output", False)
    if capture:
        popen.update(stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    with subprocess.Popen(command, **popen) as proc:
        try:
            out, err = proc.communicate()
        except KeyboardInterrupt:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=CLOSING_S)
            except subprocess.TimeoutExpired:
                proc.kill()
            raise
    return subprocess.CompletedProcess(command, proc.returncode, out, err)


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

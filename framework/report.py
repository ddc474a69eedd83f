"""A sweep's report: ``summary.csv``, ``summary.md``, ``statistics.csv`` and the figures, built
from the jobs' ``result.json`` (and ``trace.json``, ``views.json``) files.

Written at the end of every multirun by :class:`framework.callbacks.SweepReport`, and rebuilt
at any time with ``python -m framework report SWEEP_DIR``. Every file is written atomically,
so a report interrupted half-way leaves the previous one intact.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from framework.cache import UNWRITABLE, atomic_write
from framework.errors import UserError

#: a sweep's jobs that Hydra planned (its multirun.yaml) but that left no directory
NOT_STARTED = "not started"
#: job statuses that make a sweep (and its report) end with code 1: the job did not run to an
#: end (a bad value, a goal that cannot be reached, a bug; killed: no result, or one that
#: still says running; a result that cannot be read; never started)
FAILED_JOBS = ("error", "missing", "running", "unreadable", NOT_STARTED)
#: of those, the jobs whose result a report cannot give (a rebuilt report ends with code 1)
UNREPORTED = ("missing", "running", "unreadable", NOT_STARTED)


@dataclass
class Report:
    sweep_dir: Path
    jobs: int
    written: list[Path] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    statuses: dict[str, int] = field(default_factory=dict)

    @property
    def failed(self) -> int:
        """Jobs that did not run to an end (:data:`FAILED_JOBS`)."""
        return sum(self.statuses.get(s, 0) for s in FAILED_JOBS)

    @property
    def unreported(self) -> int:
        """Jobs whose result the report cannot give (:data:`UNREPORTED`)."""
        return sum(self.statuses.get(s, 0) for s in UNREPORTED)

    @property
    def planned(self) -> int:
        """The jobs found and those planned that never started."""
        return self.jobs + self.statuses.get(NOT_STARTED, 0)


def planned_jobs(sweep_dir: Path) -> int | None:
    """How many jobs the sweep in ``sweep_dir`` planned: its ``multirun.yaml`` expanded as
    Hydra's basic sweeper expands it (the joblib and submitit launchers run its batches);
    None when that cannot be said (no multirun.yaml, another sweeper, an unreadable file)."""
    saved = sweep_dir / "multirun.yaml"
    if not saved.is_file():
        return None
    try:
        from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
        from hydra.core.override_parser.overrides_parser import OverridesParser
        from omegaconf import OmegaConf

        hydra = OmegaConf.load(saved).hydra
        if not str(hydra.sweeper.get("_target_", "")).endswith("BasicSweeper"):
            return None
        overrides = list(hydra.overrides.task)
        params = hydra.sweeper.get("params") or {}
        overrides += [f"{k}={v}" for k, v in params.items()]
        parsed = OverridesParser.create().parse_overrides(overrides)
        return sum(len(batch) for batch in BasicSweeper.split_arguments(parsed, None))
    except Exception:  # a report says what it can; the jobs found are still reported
        return None


#: every file a report writes at the top of its sweep directory (figures only when drawn)
REPORT_FILES = ("summary.csv", "summary.md", "statistics.csv", "routes.png", "error.png",
                "matches.png", "statistics.png", "summary.previous.csv")  # fmt: skip


def _write_text(path: Path, text: str) -> None:
    atomic_write(path, lambda tmp: tmp.write_text(text))


def sweep_baseline(sweep_dir: Path) -> str | None:
    """The baseline strategy the sweep was run with (``hydra.callbacks.sweep_report.baseline``
    in its ``multirun.yaml``), if any."""
    from omegaconf import OmegaConf

    saved = sweep_dir / "multirun.yaml"
    if not saved.is_file():
        return None
    try:
        value = OmegaConf.select(OmegaConf.load(saved), "hydra.callbacks.sweep_report.baseline")
    except Exception:  # an unreadable multirun.yaml: no ratios, the jobs still report
        return None
    return str(value) if value else None


def _separate(folder: Path) -> list[Path]:
    """The sweeps (Hydra's ``multirun.yaml``) and single runs (``mode: RUN`` in their
    ``.hydra/hydra.yaml``) below a folder that is neither itself (``runs/multirun/<date>``),
    outermost only: one report of them all would mix unrelated jobs."""
    if any((folder / name).exists() for name in ("multirun.yaml", "result.json", ".hydra")):
        return []
    found = {p.parent for p in folder.rglob("multirun.yaml")}
    for saved in folder.rglob(".hydra/hydra.yaml"):
        try:
            if re.search(r"^  mode: RUN$", saved.read_text(), re.M):
                found.add(saved.parent.parent)
        except (OSError, UnicodeDecodeError):
            continue
    return sorted(d for d in found if not any(p in found for p in d.parents))


def build_report(
    sweep_dir: Path | str,
    plots: bool = True,
    baseline: str | None = None,
    strict: bool = False,
) -> Report:
    """Summarise the jobs under ``sweep_dir``; :class:`UserError` if there are none, or if it
    is a folder of several separate sweeps and runs (which to report is the user's). Ratios of
    iterations are against ``baseline`` (by default the one the sweep was run with); one that
    is no strategy of the jobs is a warning when they ran several, and with ``strict`` (the
    command line's ``--baseline``) a :class:`UserError` before anything is written."""
    if not str(sweep_dir).strip():
        raise UserError("report: an empty path; allowed: a run or sweep directory")
    sweep_dir = Path(sweep_dir)
    if sweep_dir.is_file():
        raise UserError(f"report: '{sweep_dir}' is a file; allowed: a run or sweep directory")
    if not sweep_dir.is_dir():
        raise UserError(f"report: no such directory '{sweep_dir}'")
    if not os.access(sweep_dir, os.R_OK | os.X_OK):
        raise UserError(
            f"report: cannot read '{sweep_dir}' (permission denied); allowed: a directory the "
            "report may read and write"
        )
    in_the_way = [
        n for n in REPORT_FILES if (sweep_dir / n).exists() and not (sweep_dir / n).is_file()
    ]
    if in_the_way:
        raise UserError(
            f"report: '{sweep_dir / in_the_way[0]}' is a directory where the report writes a "
            "file; allowed: move it out of the way"
        )
    if next(sweep_dir.rglob("result.json"), None) is None:  # before the heavy imports
        raise UserError(
            f"report: no result.json under '{sweep_dir}' (is it a run or sweep directory?)"
        )
    separate = _separate(sweep_dir)
    if len(separate) > 1:
        names = ", ".join(str(p.relative_to(sweep_dir)) for p in separate[:6])
        more = ", ..." if len(separate) > 6 else ""
        raise UserError(
            f"report: '{sweep_dir}' holds {len(separate)} separate sweeps and runs ({names}"
            f"{more}); allowed: one of them, e.g. python -m framework report {separate[0]}"
        )
    from framework.summary import CSV_COLUMNS, csv_text, find_jobs, markdown, method_statistics

    jobs, warnings = find_jobs(sweep_dir)
    if not jobs:
        raise UserError(
            f"report: no result.json under '{sweep_dir}' (is it a run or sweep directory?)"
        )
    chosen = baseline or sweep_baseline(sweep_dir)
    strategies = sorted({j.strategy for j in jobs})
    # a baseline asked for that no job ran: an error; the sweep's own, among several
    # strategies: a warning (with one strategy there is nothing to compare)
    if chosen and chosen not in strategies and ((strict and baseline) or len(strategies) > 1):
        problem = (
            f"baseline '{chosen}' is no strategy of these jobs, so no ratios; allowed: "
            f"{', '.join(strategies)}"
        )
        if strict and baseline:
            raise UserError(f"report: {problem}")
        warnings = [*warnings, problem]
    methods = method_statistics(jobs, chosen)
    label_of = {(m.strategy, m.rest): m.label for m in methods}
    labels = {j.name: label_of.get(j.method, j.strategy) for j in jobs}
    report = Report(sweep_dir, len(jobs), warnings=warnings)
    for j in jobs:
        report.statuses[j.status] = report.statuses.get(j.status, 0) + 1
    planned = planned_jobs(sweep_dir)
    if planned is not None and planned > len(jobs):
        report.statuses[NOT_STARTED] = planned - len(jobs)
        warnings.append(
            f"{planned - len(jobs)} of the sweep's {planned} jobs never started (no directory)"
        )

    figures: list[str] = []
    if plots:
        from framework import plots as p

        warnings += [w for w in map(p.trace_problem, jobs) if w]
        report.warnings = warnings

        palette = p.Palette([m.label for m in methods] + list(labels.values()))
        drawn = [
            ("routes.png", p.plot_routes(jobs, labels, palette, sweep_dir / "routes.png")),
            ("error.png", p.plot_errors(jobs, labels, palette, sweep_dir / "error.png")),
            ("matches.png", p.plot_matches(jobs, labels, palette, sweep_dir / "matches.png")),
        ]
        if any(m.tasks > 1 for m in methods):
            drawn.append(
                (
                    "statistics.png",
                    p.plot_statistics(methods, palette, sweep_dir / "statistics.png"),
                )
            )
        figures = [name for name, ok in drawn if ok]

    earlier = sweep_dir / "summary.csv"
    if earlier.is_file() and any(j.status == "unreadable" for j in jobs):
        # its rows of the jobs unreadable now may be the only ones left: kept beside
        kept = sweep_dir / "summary.previous.csv"
        data = earlier.read_bytes()  # as it is, whatever its encoding
        atomic_write(kept, lambda tmp: tmp.write_bytes(data))
        warnings.append(f"the earlier summary.csv is kept as {kept.name}: some jobs are unreadable")
    _write_text(earlier, csv_text([j.row() for j in jobs], CSV_COLUMNS))
    rows = [m.as_row() for m in methods]
    if rows:
        _write_text(sweep_dir / "statistics.csv", csv_text(rows, list(rows[0])))
    title = sweep_dir.resolve().name
    try:
        title = str(sweep_dir.resolve().relative_to(Path.cwd()))
    except ValueError:
        pass
    _write_text(sweep_dir / "summary.md", markdown(title, jobs, methods, figures, warnings))
    report.written = [
        sweep_dir / n for n in ("summary.csv", "summary.md", "statistics.csv", *figures)
    ]
    return report


def unwritable_report(sweep_dir: Path | str, exc: OSError) -> str:
    """The error line of a report its directory does not take (full, read-only); the files of
    the previous report are left as they were (every file is written atomically)."""
    where = f"{exc.filename} in {sweep_dir}" if exc.filename else f"in {sweep_dir}"
    return (
        f"report: cannot write {where} ({exc.strerror}); allowed: a writable directory with "
        "room for the report"
    )


def report(sweep_dir: str, plots: bool = True, baseline: str | None = None) -> int:
    """``python -m framework report [--no-plots] [--baseline STRATEGY] SWEEP_DIR``: the exit
    code."""
    import sys

    try:
        built = build_report(sweep_dir, plots=plots, baseline=baseline, strict=True)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        if exc.errno not in UNWRITABLE:
            raise
        print(f"error: {unwritable_report(sweep_dir, exc)}", file=sys.stderr)
        return 2
    for warning in built.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    statuses = ", ".join(f"{n} {s}" for s, n in sorted(built.statuses.items()))
    print(f"{built.jobs} jobs ({statuses}); wrote " + ", ".join(p.name for p in built.written))
    print(f"summary: {built.sweep_dir / 'summary.md'}")
    if built.unreported:  # scripts see a report that lacks jobs (an error of a run is a result)
        print(
            f"error: {built.unreported} of {built.planned} jobs have no result to report "
            "(missing, running, unreadable or never started); see "
            f"{built.sweep_dir / 'summary.md'}",
            file=sys.stderr,
        )
        return 1
    if built.statuses.get("interrupted"):  # a result each, but the sweep is not complete
        print(
            f"error: {built.statuses['interrupted']} of {built.planned} jobs were interrupted "
            "(their results say how far each got); run the sweep again to complete it",
            file=sys.stderr,
        )
        return 1
    return 0

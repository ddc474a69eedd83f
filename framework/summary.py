"""A sweep's jobs as rows, and statistics per strategy over the tasks of a sweep.

Rows come from the jobs' ``result.json`` files (one per job directory, written atomically by
every run, also a failed one). The statistics group the rows by *method* and pair them by
*task*:

* The task of a job is given by its task overrides (``task.pair``, ``task.start``,
  ``task.goal``, ``task.pair_seed``, ``seed``): the same values are the same task.
* The method is the strategy (from ``result.json``) and every other override that varies,
  except those that only change speed or recording (``workers``, ``cache_dir``,
  ``recording.*``).

Per method: the success rate (status ``converged``, over the tasks that ran, :func:`counts`:
jobs interrupted, killed (``missing``: no ``result.json``) or ended by an error of their own
(a bad input, a bug, a goal no chain of shared features reaches) are counted apart; a goal
the estimator cut off although a chain reaches it, ``goal_connected: true``, is a failure)
with a 95% Wilson interval, the mean
iterations over the converged tasks with a 95% Student-t interval, and the paired ratio of
iterations against a baseline strategy's (the sweep report's ``baseline`` setting:
``hydra.callbacks.sweep_report.baseline``, ``static`` in conf/config.yaml) with the same other
overrides, over the tasks both converged on: the geometric mean of the per-task ratios, with a
95% t-interval of the mean log-ratio mapped back (a ratio and its inverse are then treated
alike, which an arithmetic mean of ratios does not do).
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

#: Overrides that choose the task rather than the method.
TASK_KEYS = frozenset(
    {"task.pair", "task.pairs", "task.start", "task.goal", "task.pair_seed", "seed"}
)
#: Overrides that choose the strategy (its name comes from result.json).
STRATEGY_KEYS = frozenset({"strategy", "strategy.name"})
#: Overrides that change how fast or what is recorded, not the result: not part of a method.
NEUTRAL_KEYS = frozenset({"workers", "cache_dir", "recording"})

CSV_COLUMNS = (
    "job",
    "overrides",
    "strategy",
    "start",
    "goal",
    "status",
    "iterations",
    "translation_m",
    "rotation_deg",
    "translation_rel",
    "route_views",
    "recoveries",
    "path_length_m",
    "matches_min",
    "matches_median",
    "wall_time_s",
    "loop_hz",
    "setup_s",
    "route",
    "reason",
)


def override_key(override: str) -> str:
    """``+task.pair=3`` -> ``task.pair``."""
    return override.split("=", 1)[0].lstrip("+~")


@dataclass
class Job:
    """One job of a sweep: its directory and its ``result.json``."""

    name: str
    path: Path
    result: dict[str, Any]

    @property
    def overrides(self) -> list[str]:
        return [str(o) for o in self.result.get("overrides") or []]

    @property
    def status(self) -> str:
        return str(self.result.get("status", "unreadable"))

    @property
    def strategy(self) -> str:
        """From result.json; for a job that failed before naming it (or whose result cannot
        be read), from its overrides, else from the config Hydra saved for it."""
        if self.result.get("strategy"):
            return str(self.result["strategy"])
        named = [o.split("=", 1)[1] for o in self.overrides if override_key(o) in STRATEGY_KEYS]
        return named[-1] if named else _saved_strategy(self.path) or "?"

    @property
    def task(self) -> tuple[str, ...]:
        return tuple(sorted(o for o in self.overrides if override_key(o) in TASK_KEYS))

    @property
    def method_rest(self) -> tuple[str, ...]:
        keys = TASK_KEYS | STRATEGY_KEYS | NEUTRAL_KEYS

        def part(o: str) -> bool:
            key = override_key(o)
            return key not in keys and key.split(".", 1)[0] not in NEUTRAL_KEYS

        return tuple(sorted(o for o in self.overrides if part(o)))

    @property
    def method(self) -> tuple[str, tuple[str, ...]]:
        return self.strategy, self.method_rest

    def row(self) -> dict[str, Any]:
        r = self.result
        err = r.get("final_error") or {}
        matches = r.get("matches") or {}
        seq = r.get("view_sequence") or []
        return {
            "job": self.name,
            "overrides": " ".join(self.overrides),
            "strategy": self.strategy,
            "start": r.get("start", ""),
            "goal": r.get("goal", ""),
            "status": self.status,
            "iterations": r.get("iterations", 0),
            "translation_m": err.get("translation_m"),
            "rotation_deg": err.get("rotation_deg"),
            "translation_rel": err.get("translation_rel"),
            "route_views": len(seq),
            "recoveries": len(r.get("recoveries") or []),
            "path_length_m": r.get("path_length_m"),
            "matches_min": matches.get("min"),
            "matches_median": matches.get("median"),
            "wall_time_s": r.get("wall_time_s"),
            "loop_hz": r.get("loop_hz"),
            "setup_s": sum((r.get("setup_s") or {}).values()) if r.get("setup_s") else None,
            "route": " -> ".join(seq),
            "reason": r.get("reason", ""),
        }


def _sort_key(rel: Path) -> tuple:
    return tuple((0, int(p), "") if p.isdigit() else (1, 0, p) for p in rel.parts)


def find_jobs(sweep_dir: Path) -> tuple[list[Job], list[str]]:
    """Every job under ``sweep_dir`` (any depth), in job-number order, and a warning for every
    ``result.json`` that cannot be read (its job is kept, with status ``unreadable``)."""
    sweep_dir = Path(sweep_dir)
    jobs, warnings = [], []
    found, closed = [], []  # closed: directories that cannot be listed (their jobs unseen)
    for top, dirs, files in os.walk(sweep_dir, onerror=closed.append):
        dirs[:] = [d for d in dirs if not d.startswith(".")]
        if "result.json" in files:
            found.append(Path(top) / "result.json")
    for path in sorted(found, key=lambda p: _sort_key(p.parent.relative_to(sweep_dir))):
        rel = path.parent.relative_to(sweep_dir)
        name = str(rel) if rel.parts else "."
        try:
            result = json.loads(path.read_text())
            if not isinstance(result, dict):
                raise ValueError("not a JSON object")
            if not isinstance(result.get("status"), str):
                raise ValueError("no status")
            its = result.get("iterations")
            if result["status"] == "converged" and (
                isinstance(its, bool) or not isinstance(its, int)
            ):
                raise ValueError("converged without its iterations")
            _check_fields(result)
        except (OSError, ValueError) as exc:
            warnings.append(f"{path}: unreadable ({exc}); listed with status 'unreadable'")
            overrides = overrides_of(path.parent / ".hydra" / "overrides.yaml")
            result = {"status": "unreadable", "reason": str(exc), "overrides": overrides}
        jobs.append(Job(name, path.parent, result))
    for exc in closed:  # a job directory the report may not read is no job never started
        where = Path(exc.filename)
        if where == sweep_dir:
            continue
        rel = where.relative_to(sweep_dir)
        warnings.append(f"{where}: cannot be read ({exc.strerror}); listed as 'unreadable'")
        result = {"status": "unreadable", "reason": exc.strerror, "overrides": []}
        jobs.append(Job(str(rel), where, result))
    # job directories (Hydra's .hydra/ inside) that have no result.json: killed before their
    # run could write one
    have = {j.path.resolve() for j in jobs}
    for hydra in sweep_dir.rglob(".hydra"):
        job_dir = hydra.parent
        if job_dir.resolve() in have or job_dir == sweep_dir and jobs:
            continue
        rel = job_dir.relative_to(sweep_dir)
        overrides = overrides_of(hydra / "overrides.yaml")
        warnings.append(f"{job_dir}: no result.json; listed with status 'missing'")
        result = {"status": "missing", "reason": "no result.json", "overrides": overrides}
        jobs.append(Job(str(rel) if rel.parts else ".", job_dir, result))
    jobs.sort(key=lambda j: _sort_key(j.path.relative_to(sweep_dir)))
    return jobs, warnings


_NUMBER = (int, float)
#: the type of each result.json field a report reads (None is allowed for each), and of the
#: values of its objects
_FIELDS: dict[str, tuple[type | tuple[type, ...], type | tuple[type, ...] | None]] = {
    "overrides": (list, str),
    "strategy": (str, None),
    "start": (str, None),
    "goal": (str, None),
    "reason": (str, None),
    "iterations": (_NUMBER, None),
    "final_error": (dict, _NUMBER),
    "matches": (dict, _NUMBER),
    "setup_s": (dict, _NUMBER),
    "view_sequence": (list, str),
    "recoveries": (list, dict),
    "path_length_m": (_NUMBER, None),
    "wall_time_s": (_NUMBER, None),
    "loop_hz": (_NUMBER, None),
}
_KIND = {list: "a list", dict: "an object", str: "a string", _NUMBER: "a number"}
#: the statuses a run's result.json can say (README, Outputs)
STATUSES = ("converged", "lost", "timeout", "diverged", "interrupted", "error", "running",
            "completed")  # fmt: skip


def _check_fields(result: dict) -> None:
    """ValueError naming the first field a report reads whose value has the wrong type, or a
    status no run writes, or a negative count of iterations."""
    if result["status"] not in STATUSES:
        raise ValueError(f"status '{result['status']}'; allowed: {', '.join(STATUSES)}")
    its = result.get("iterations")
    if isinstance(its, int | float) and not isinstance(its, bool) and not its >= 0:
        raise ValueError(f"iterations {its}; allowed: 0 or more")
    for key, (kind, item) in _FIELDS.items():
        value = result.get(key)
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, kind):
            raise ValueError(f"'{key}' is {type(value).__name__}; allowed: {_KIND[kind]}")
        if item is not None:
            items = value.values() if isinstance(value, dict) else value
            if any(
                v is not None and (isinstance(v, bool) or not isinstance(v, item)) for v in items
            ):
                raise ValueError(f"'{key}' holds other than {_KIND[item]}; allowed: those only")


def _saved_strategy(job_dir: Path) -> str | None:
    """``strategy.name`` of the config Hydra saved in ``job_dir/.hydra`` (None: none)."""
    try:
        import yaml

        saved = yaml.safe_load((job_dir / ".hydra" / "config.yaml").read_text())
        return str(saved["strategy"]["name"])
    except Exception:  # no saved config, or not one of ours
        return None


def overrides_of(path: Path) -> list[str]:
    """The overrides Hydra saved (``.hydra/overrides.yaml``); none when unreadable."""
    try:
        import yaml

        return [str(o) for o in yaml.safe_load(path.read_text()) or []]
    except Exception:  # unreadable: the job is still listed
        return []


def common_overrides(jobs: Sequence[Job]) -> list[str]:
    """Overrides every job has (in the first job's order)."""
    if not jobs:
        return []
    shared = set(jobs[0].overrides).intersection(*(set(j.overrides) for j in jobs[1:]))
    return [o for o in jobs[0].overrides if o in shared]


@dataclass
class Interval:
    value: float
    low: float = math.nan
    high: float = math.nan
    n: int = 0


@dataclass
class MethodStats:
    """Statistics of one method over the tasks of a sweep."""

    label: str
    strategy: str
    rest: tuple[str, ...]
    tasks: int
    converged: int
    errors: int
    success: Interval
    iterations: Interval
    median_iterations: float
    wall_time_s: float
    #: tasks whose start and goal no chain of shared features joins (not in ``success``)
    unconnected: int = 0
    #: jobs that did not run their task to an end: interrupted, killed, an error of the run
    #: itself (not in ``success``)
    not_run: int = 0
    #: geometric mean of iterations / the baseline's, over the tasks both converged on
    ratio: Interval | None = None
    #: the strategy ``ratio`` is against
    baseline: str = ""
    statuses: dict[str, int] = field(default_factory=dict)

    def as_row(self) -> dict[str, Any]:
        ratio = self.ratio or Interval(math.nan)
        return {
            "method": self.label,
            "strategy": self.strategy,
            "tasks": self.tasks,
            "converged": self.converged,
            "errors": self.errors,
            "unconnected": self.unconnected,
            "not_run": self.not_run,
            "success_rate": self.success.value,
            "success_ci_low": self.success.low,
            "success_ci_high": self.success.high,
            "iterations_mean": self.iterations.value,
            "iterations_ci_low": self.iterations.low,
            "iterations_ci_high": self.iterations.high,
            "iterations_median": self.median_iterations,
            "baseline": self.baseline,
            "ratio_vs_baseline": ratio.value,
            "ratio_ci_low": ratio.low,
            "ratio_ci_high": ratio.high,
            "ratio_pairs": ratio.n,
            "wall_time_mean_s": self.wall_time_s,
        }


def mean_interval(values: Sequence[float], confidence: float = 0.95) -> Interval:
    """Mean with a Student-t interval (nan bounds below two values)."""
    x = np.asarray(values, float)
    n = len(x)
    if n == 0:
        return Interval(math.nan, n=0)
    mean = float(x.mean())
    if n < 2:
        return Interval(mean, n=1)
    sem = float(x.std(ddof=1) / math.sqrt(n))
    if sem == 0.0:
        return Interval(mean, mean, mean, n)
    low, high = stats.t.interval(confidence, n - 1, loc=mean, scale=sem)
    return Interval(mean, float(low), float(high), n)


def rate_interval(successes: int, trials: int, confidence: float = 0.95) -> Interval:
    """Success rate with a Wilson score interval."""
    if trials == 0:
        return Interval(math.nan, n=0)
    ci = stats.binomtest(successes, trials).proportion_ci(confidence, method="wilson")
    return Interval(successes / trials, float(ci.low), float(ci.high), trials)


def ratio_interval(ratios: Sequence[float], confidence: float = 0.95) -> Interval:
    """Geometric mean of ratios, with the t-interval of the mean log-ratio mapped back."""
    logs = mean_interval(np.log(np.asarray(ratios, float)), confidence)
    return Interval(*(math.exp(v) for v in (logs.value, logs.low, logs.high)), n=logs.n)


def _label(strategy: str, rest: tuple[str, ...], common: set[str]) -> str:
    varying = [o for o in rest if o not in common]
    return " ".join([strategy, *varying])


#: statuses of jobs that did not run their task to an end: never a failed task
NOT_RUN = frozenset({"interrupted", "missing", "running", "unreadable"})


def counts(job: Job) -> bool:
    """Whether a job is a task a method succeeded or failed on: not one that never ran to an
    end (interrupted, killed, unreadable), nor an error of the run itself (a bad input, a bug)
    unless it is a goal the estimator cut off that a chain of shared features reaches
    (``goal_connected``)."""
    if job.status in NOT_RUN:
        return False
    if job.status == "error":
        return job.result.get("goal_connected") is True
    return True


def method_statistics(jobs: Sequence[Job], baseline: str | None = None) -> list[MethodStats]:
    """One :class:`MethodStats` per method, in order of first appearance; with a
    ``baseline`` strategy, each other method's paired ratio of iterations against it."""
    common = set(common_overrides(jobs))
    groups: dict[tuple, list[Job]] = {}
    for job in jobs:
        groups.setdefault(job.method, []).append(job)

    def converged_by_task(group: list[Job]) -> dict[tuple, int]:
        out: dict[tuple, int] = {}
        for j in group:
            if j.status == "converged":
                out.setdefault(j.task, int(j.result.get("iterations", 0)))
        return out

    out = []
    for (strategy, rest), group in groups.items():
        its = [int(j.result.get("iterations", 0)) for j in group if j.status == "converged"]
        statuses: dict[str, int] = {}
        for j in group:
            statuses[j.status] = statuses.get(j.status, 0) + 1
        walls = [float(j.result.get("wall_time_s") or 0.0) for j in group]
        ratio = None
        against = groups.get((baseline, rest)) if baseline else None
        if against is not None and strategy != baseline:
            mine, theirs = converged_by_task(group), converged_by_task(against)
            ratios = [
                mine[t] / theirs[t] for t in mine if t in theirs and theirs[t] > 0 and mine[t] > 0
            ]
            ratio = ratio_interval(ratios) if ratios else Interval(math.nan, n=0)
        apart = sum(not counts(j) for j in group)
        unconnected = sum(j.result.get("goal_connected") is False for j in group)
        out.append(
            MethodStats(
                label=_label(strategy, rest, common),
                strategy=strategy,
                rest=rest,
                tasks=len(group),
                converged=len(its),
                errors=statuses.get("error", 0),
                unconnected=unconnected,
                not_run=apart - unconnected,
                success=rate_interval(len(its), len(group) - apart),
                iterations=mean_interval(its),
                median_iterations=float(np.median(its)) if its else math.nan,
                wall_time_s=float(np.mean(walls)) if walls else math.nan,
                ratio=ratio,
                baseline=baseline if against is not None and strategy != baseline else "",
                statuses=statuses,
            )
        )
    return out


# ------------------------------------------------------------------------------ formatting


def _fmt(value: Any, digits: int = 3) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        if math.isnan(value):
            return ""
        return f"{value:.{digits}g}" if abs(value) < 1e-3 and value != 0 else f"{value:.{digits}f}"
    return str(value)


def _csv_value(value: Any) -> Any:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return value


def csv_text(rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> str:
    import csv
    import io

    buf = io.StringIO()
    writer = csv.DictWriter(
        buf, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n"
    )
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _csv_value(row.get(k)) for k in columns})
    return buf.getvalue()


def _md_escape(text: str) -> str:
    return re.sub(r"([|])", r"\\\1", text)


def _ci(iv: Interval, digits: int = 1, percent: bool = False) -> str:
    scale = 100.0 if percent else 1.0
    unit = "%" if percent else ""
    if math.isnan(iv.value):
        return "–"
    text = f"{iv.value * scale:.{digits}f}{unit}"
    if not math.isnan(iv.low):
        text += f" ({iv.low * scale:.{digits}f}–{iv.high * scale:.{digits}f})"
    return text


def markdown(
    title: str,
    jobs: Sequence[Job],
    methods: Sequence[MethodStats],
    figures: Sequence[str],
    warnings: Sequence[str] = (),
) -> str:
    common = common_overrides(jobs)
    counts: dict[str, int] = {}
    for j in jobs:
        counts[j.status] = counts.get(j.status, 0) + 1
    lines = [f"# Sweep summary: {title}", ""]
    lines.append(
        f"{len(jobs)} jobs: " + ", ".join(f"{n} {s}" for s, n in sorted(counts.items())) + "."
    )
    if common:
        lines.append(f"Common overrides: `{' '.join(common)}`.")
    lines += ["", "## Jobs", ""]
    lines.append(
        "| job | overrides | status | iterations | final error (m / deg / rel) | route (views) "
        "| path (m) | matches min / median | wall (s) |"
    )
    lines.append("| --- | --- | --- | ---: | --- | ---: | ---: | --- | ---: |")
    shared = set(common)
    for j in jobs:
        r = j.row()
        varying = " ".join(o for o in j.overrides if o not in shared) or "(common only)"
        err = (
            f"{r['translation_m']:.4f} / {r['rotation_deg']:.2f} / {r['translation_rel']:.2%}"
            if r["translation_m"] is not None
            else "–"
        )
        matches = (
            f"{r['matches_min']} / {_fmt(r['matches_median'], 1)}"
            if r["matches_min"] is not None
            else "–"
        )
        lines.append(
            f"| {j.name} | `{_md_escape(varying)}` | {r['status']} | {r['iterations']} | {err} "
            f"| {r['route_views']} | {_fmt(r['path_length_m'], 2)} | {matches} "
            f"| {_fmt(r['wall_time_s'], 1)} |"
        )
    lines += ["", "Routes and reasons:", ""]
    for j in jobs:
        r = j.row()
        route = r["route"] or "(none)"
        reason = f" — {r['reason']}" if r["reason"] else ""
        lines.append(f"- job {j.name}: {_md_escape(route)}{_md_escape(reason)}")
    if methods and any(m.tasks > 1 for m in methods):
        against = next((m.baseline for m in methods if m.baseline), "") or "the baseline"
        lines += ["", "## Per strategy", ""]
        lines.append(
            "Success: converged / tasks, without those whose start and goal no chain of "
            "shared features joins (unconnected) and those that did not run to an end "
            "(interrupted, killed, errors of the run; 95% Wilson interval). Iterations: mean "
            "over the converged tasks (95% t-interval). Ratio: geometric mean of iterations / "
            f"{against}'s on the tasks both converged on (95% t-interval of the mean "
            "log-ratio)."
        )
        lines.append("")
        lines.append(
            f"| method | tasks | converged | success | iterations | median | ratio vs {against} "
            "(pairs) | errors | unconnected | not run |"
        )
        lines.append("| --- | ---: | ---: | --- | --- | ---: | --- | ---: | ---: | ---: |")
        for m in methods:
            ratio = "–" if m.ratio is None else f"{_ci(m.ratio, 2)} ({m.ratio.n})"
            lines.append(
                f"| `{_md_escape(m.label)}` | {m.tasks} | {m.converged} "
                f"| {_ci(m.success, 0, True)} | {_ci(m.iterations)} "
                f"| {_fmt(m.median_iterations, 1)} | {ratio} | {m.errors} | {m.unconnected} "
                f"| {m.not_run} |"
            )
    if figures:
        lines += ["", "## Figures", ""]
        lines += [f"![{Path(f).stem}]({f})" for f in figures]
    if warnings:
        lines += ["", "## Warnings", ""]
        lines += [f"- {_md_escape(w)}" for w in warnings]
    return "\n".join(lines) + "\n"

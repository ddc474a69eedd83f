"""The navigation benchmark: random start/goal pairs in several scenes, every strategy.

For each scene (an experiment config) it runs, as a user would, one Hydra multirun with the
joblib launcher over ``K`` random pairs of reference views and the strategies::

    python -m framework run -m +experiment=SCENE task=random_pairs task.pairs=K \\
        'task.pair=range(K)' strategy=cost_optimal,distance,static hydra/launcher=joblib \\
        recording.enabled=false workers=1

and one over the scene's own task (the paper's: pole to pole, upper left to lower right). A
``job=scene`` run first builds what the sweeps share (views, training runs, network, graph) and
draws the scene's ``views.png``. Then ``OUT/statistics.csv`` has one row per scene, task set
and strategy: success with its Wilson 95 % interval (a pair no chain of views sharing the
graph's floor of features joins, and a job that did not run to an end, are counted apart),
mean iterations with a t-interval, and the paired ratio of iterations against static over
the pairs both converged on (geometric mean, t-interval of the mean log-ratio);
``OUT/statistics.png`` draws the success rates and ratios per scene.

    .venv/bin/python benchmarks/navigation.py                     # every scene, ~40 min
    .venv/bin/python benchmarks/navigation.py --scenes sphere --pairs 10
    .venv/bin/python benchmarks/navigation.py --report-only   # statistics of the last runs
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.arguments import (  # noqa: E402
    argument_parser,
    at_least,
    child,
    directory,
    entry,
    first_problem,
    run_arguments,
)
from framework.cache import atomic_write  # noqa: E402
from framework.summary import csv_text, find_jobs, method_statistics  # noqa: E402

#: scene (experiment) -> random pairs by default
SCENES = {"sphere": 50, "cylinder": 30, "sphere_relief": 20, "cylinder_panorama1": 20}
STRATEGIES = ("cost_optimal", "distance", "static")
#: the ratios of iterations are against this strategy's
BASELINE = "static"
COLUMNS = (
    "scene",
    "tasks_kind",
    "strategy",
    "tasks",
    "converged",
    "unconnected",
    "not_run",
    "success_rate",
    "success_ci_low",
    "success_ci_high",
    "iterations_mean",
    "iterations_ci_low",
    "iterations_ci_high",
    "ratio_vs_baseline",
    "ratio_ci_low",
    "ratio_ci_high",
    "ratio_pairs",
    "recoveries_mean",
    "statuses",
)


def framework(*args: str, log: Path) -> int:
    """``python -m framework ARGS``, output to ``log``; its exit code."""
    env = {**os.environ, "OPENCV_FOR_THREADS_NUM": "1"}
    with open(log, "w") as fh:
        return child(
            [sys.executable, "-m", "framework", *args],
            cwd=ROOT,
            env=env,
            stdout=fh,
            stderr=subprocess.STDOUT,
        ).returncode


def sweep_args(
    scene: str, out: Path, strategies: list[str], extra: list[str], task: list[str], n_jobs
) -> list[str]:
    """The ``python -m framework run`` arguments of one scene's sweep into ``out``."""
    args = [
        f"+experiment={scene}",
        *task,
        f"strategy={','.join(strategies)}",
        "hydra/launcher=joblib",
        f"hydra.launcher.n_jobs={n_jobs}",
        "recording.enabled=false",
        "workers=1",
        "hydra.callbacks.sweep_report.plots=false",
        *extra,
    ]
    return run_arguments(args, out, sweep=True)


def scene_args(scene: str, base: Path, extra: list[str]) -> list[str]:
    """The arguments of the job that builds what every run of a scene shares."""
    args = [f"+experiment={scene}", "job=scene", *extra]
    return run_arguments(args, base / "scene", sweep=False)


def sweep(scene: str, out: Path, args: list[str]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    code = framework("run", *args, log=out.parent / f"{out.name}.log")
    if code not in (0, 1):  # 1: some jobs did not run to an end (counted apart)
        raise SystemExit(f"error: the sweep of {scene} failed (exit {code}); see {out}.log")


def rows_of(scene: str, kind: str, sweep_dir: Path) -> list[dict]:
    jobs, _ = find_jobs(sweep_dir)
    rows = []
    for m in method_statistics(jobs, BASELINE):
        group = [j for j in jobs if j.method == (m.strategy, m.rest)]
        recoveries = [len(j.result.get("recoveries") or []) for j in group]
        r = m.as_row()
        rows.append(
            {
                "scene": scene,
                "tasks_kind": kind,
                **{k: r[k] for k in r if k in COLUMNS},
                "unconnected": m.unconnected,
                "not_run": m.not_run,
                "recoveries_mean": sum(recoveries) / max(len(recoveries), 1),
                "statuses": " ".join(f"{s}:{n}" for s, n in sorted(m.statuses.items())),
            }
        )
    return rows


def figure(rows: list[dict], path: Path) -> None:
    import numpy as np
    from matplotlib.figure import Figure

    pairs = [r for r in rows if r["tasks_kind"] == "pairs"]
    scenes = list(dict.fromkeys(r["scene"] for r in pairs))
    if not scenes:
        return
    strategies = list(dict.fromkeys(r["strategy"] for r in pairs))
    fig = Figure(figsize=(3.2 * len(scenes) + 1, 5.6), layout="constrained")
    axes = fig.subplots(2, len(scenes), squeeze=False)
    colours = {"cost_optimal": "#1b9e77", "distance": "#d95f02", "static": "#7570b3"}
    for k, scene in enumerate(scenes):
        mine = {r["strategy"]: r for r in pairs if r["scene"] == scene}
        x = np.arange(len(strategies))
        for ax, key, label in (
            (axes[0][k], "success", "success (95 % Wilson)"),
            (axes[1][k], "ratio", "iterations / static's (95 % t)"),
        ):
            vals, lows, highs = [], [], []
            for s in strategies:
                r = mine.get(s, {})
                v = r.get(f"{key}_rate" if key == "success" else "ratio_vs_baseline", float("nan"))
                lo = r.get(f"{key}_ci_low", float("nan"))
                hi = r.get(f"{key}_ci_high", float("nan"))
                vals.append(float(v))
                lows.append(float(lo))
                highs.append(float(hi))
            v = np.array(vals)
            err = np.nan_to_num(np.array([v - np.array(lows), np.array(highs) - v]))
            ax.bar(
                x,
                np.nan_to_num(v),
                yerr=err,
                capsize=4,
                color=[colours.get(s, "grey") for s in strategies],
            )
            ax.set_xticks(x, strategies, fontsize=7, rotation=15)
            ax.tick_params(labelsize=7)
            if key == "success":
                n = max(
                    (int(mine[s]["tasks"]) - int(mine[s]["unconnected"]) for s in mine), default=0
                )
                ax.set_title(f"{scene} ({n} pairs)", fontsize=9)
                ax.set_ylim(0, 1.05)
            else:
                ax.axhline(1.0, color="black", linewidth=0.6)
                ax.set_ylim(bottom=0)
            if k == 0:
                ax.set_ylabel(label, fontsize=8)
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))


def main(argv: list[str] | None = None) -> int:
    ap = argument_parser(__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=directory, default=ROOT / "runs" / "benchmarks" / "navigation")
    ap.add_argument("--scenes", default=",".join(SCENES), help="experiments, comma-separated")
    ap.add_argument(
        "--pairs", type=at_least(0), default=0, help="pairs per scene (0: each scene's own)"
    )
    ap.add_argument("--strategies", default=",".join(STRATEGIES))
    ap.add_argument("--no-task", action="store_true", help="skip each scene's own task")
    ap.add_argument("--jobs", type=at_least(1), default=2, help="joblib processes")
    ap.add_argument(
        "--report-only", action="store_true", help="only rebuild the statistics from OUT's sweeps"
    )
    ap.add_argument("extra", nargs="*", help="overrides for every run (e.g. cache_dir=...)")
    args = ap.parse_args(argv)
    scenes = [s for s in args.scenes.split(",") if s]
    if not scenes:
        print(f"error: --scenes: none given; allowed: {', '.join(SCENES)}", file=sys.stderr)
        return 2
    unknown = [s for s in scenes if not (ROOT / "conf" / "experiment" / f"{s}.yaml").is_file()]
    if unknown:
        print(f"error: --scenes: no experiment '{unknown[0]}' in conf/experiment", file=sys.stderr)
        return 2
    strategies = [s for s in args.strategies.split(",") if s]
    out = args.out.resolve()
    plan = []  # per scene: its pairs, the scene job's arguments, its sweeps' (out, arguments)
    for scene in scenes:
        k = args.pairs or SCENES.get(scene, 20)
        base = out / scene
        pairs = ["task=random_pairs", f"task.pairs={k}", f"task.pair=range({k})"]
        sweeps = [(base / "pairs", sweep_args(scene, base / "pairs", strategies, args.extra,
                                              pairs, args.jobs))]  # fmt: skip
        if not args.no_task:
            sweeps.append(
                (base / "task", sweep_args(scene, base / "task", strategies, args.extra, [],
                                           args.jobs))
            )  # fmt: skip
        plan.append((scene, k, scene_args(scene, base, args.extra), sweeps))
    if not args.report_only:
        problem = first_problem(
            [(f"{scene}, job=scene", job) for scene, _, job, _ in plan]
            + [(f"{scene}, {w.name} sweep", a) for scene, _, _, sw in plan for w, a in sw]
        )
        if problem:
            print(f"error: {problem}", file=sys.stderr)
            return 2
        out.mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    for scene, k, job, sweeps in plan:
        started = time.time()
        base = out / scene
        if args.report_only:
            rows += rows_of(scene, "pairs", base / "pairs")
            if not args.no_task and (base / "task").is_dir():
                rows += rows_of(scene, "task", base / "task")
            continue
        base.mkdir(parents=True, exist_ok=True)
        # what every job shares, built once (in parallel workers) before the sweeps
        if framework("run", *job, log=base / "scene.log") != 0:
            print(f"error: job=scene of {scene} failed; see {base / 'scene.log'}", file=sys.stderr)
            return 1
        for where, sweep_arguments in sweeps:
            sweep(scene, where, sweep_arguments)
            rows += rows_of(scene, where.name, where)
        done = [r for r in rows if r["scene"] == scene and r["tasks_kind"] == "pairs"]
        print(
            f"{scene}: {k} pairs in {time.time() - started:.0f} s; "
            + ", ".join(f"{r['strategy']} {r['converged']}/{r['tasks']}" for r in done),
            flush=True,
        )
    if not rows:  # --report-only with no sweeps there: nothing to say, nothing written
        print(f"error: --out: no sweeps under {out}; allowed: a benchmark's OUT", file=sys.stderr)
        return 2
    atomic_write(out / "statistics.csv", lambda tmp: tmp.write_text(csv_text(rows, COLUMNS)))
    figure(rows, out / "statistics.png")
    print(f"wrote {out / 'statistics.csv'} and {out / 'statistics.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(entry(main))

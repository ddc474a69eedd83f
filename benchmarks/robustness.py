"""The robustness benchmark: success against the level of image perturbation.

At each level the live camera's images are occluded by random blocks covering ``0.1 x level``
of the image and carry Gaussian noise of ``5/3 x level`` grey levels (level 3: 30 % occluded,
sigma 5), drawn anew every frame (``perturbation=image``, plugins/perturbations/image.py); the
reference views and the training runs stay clean. Per level, as a user would run them:

* ``sphere_local``, seeds 0-19: servoing to one view from a perturbed start;
* the edge study of ``sphere`` (60 view-graph edges between neighbours);
* ``sphere`` pole to pole with ``cost_optimal``.

Each with every ``--coast`` setting of the stop rule (``stop.coast``: frames with too few
matches the camera stands still through before the view is lost, 3 by default; 0, the
paper's reading, loses it at the first). ``OUT/robustness.csv`` has one row per level,
setting and measurement (converged / tasks with the Wilson 95 % interval);
``OUT/robustness.png`` draws the rates against the level.

    .venv/bin/python benchmarks/robustness.py                 # levels 0-4, about 15 min
    .venv/bin/python benchmarks/robustness.py --levels 0,3 --seeds 10 --coast 0
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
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
    numbers,
    run_arguments,
    whole_numbers,
)
from framework.cache import atomic_write  # noqa: E402
from framework.summary import csv_text, find_jobs, rate_interval  # noqa: E402

COLUMNS = ("level", "occlusion", "noise_sigma", "coast", "measurement", "converged", "tasks",
           "rate", "ci_low", "ci_high", "command")  # fmt: skip


def perturbation(level: float) -> list[str]:
    return [
        "perturbation=image",
        f"perturbation.occlusion={0.1 * level:.3f}",
        f"perturbation.noise_sigma={5.0 * level / 3.0:.3f}",
    ]


def run(args: list[str], where: Path, sweep: bool, one_thread: bool = True) -> None:
    """``python -m framework run`` into ``where``; ``one_thread``: OpenCV on one thread per
    process (jobs side by side), else as many as it likes (a timed run alone)."""
    env = {**os.environ, "OPENCV_FOR_THREADS_NUM": "1"} if one_thread else None
    cmd = [sys.executable, "-m", "framework", "run", *run_arguments(args, where, sweep)]
    where.parent.mkdir(parents=True, exist_ok=True)
    with open(where.with_suffix(".log"), "w") as log:
        code = child(cmd, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT, env=env).returncode
    if code not in (0, 1) if sweep else code != 0:  # a sweep's 1: some jobs did not run
        raise SystemExit(f"error: {' '.join(args)} failed (exit {code}); see {where}.log")


def row(level: float, coast: int, what: str, converged: int, tasks: int, args: list[str]) -> dict:
    iv = rate_interval(converged, tasks)
    return {
        "level": level, "occlusion": round(0.1 * level, 3),
        "noise_sigma": round(5.0 * level / 3.0, 3), "coast": coast, "measurement": what,
        "converged": converged, "tasks": tasks, "rate": iv.value, "ci_low": iv.low,
        "ci_high": iv.high, "command": "python -m framework run " + " ".join(args),
    }  # fmt: skip


def plan(level: float, coast: int | None, out: Path, seeds: int, extra: list[str]):
    """The three measurements at one level, with ``stop.coast=coast`` (None: the default):
    (name, ``run`` arguments, output directory, whether a sweep) each."""
    setting = [] if coast is None else [f"stop.coast={coast}"]
    p = [*perturbation(level), *setting, "recording.enabled=false", *extra]
    here = out / f"level{level:g}" / ("" if coast is None else f"coast{coast}")
    local = ["+experiment=sphere_local", f"seed=range({seeds})", "hydra/launcher=joblib",
             "workers=1", "hydra.callbacks.sweep_report.plots=false", *p]  # fmt: skip
    return [
        ("sphere_local", local, here / "local", True),
        ("edge study", ["+experiment=sphere", "job=edge_study", *p], here / "edges", False),
        ("pole to pole", ["+experiment=sphere", "strategy=cost_optimal", *p], here / "pole", False),
    ]


def measure(level: float, coast: int | None, out: Path, seeds: int, extra: list[str]) -> list[dict]:
    """The three measurements at one level, with ``stop.coast=coast`` (None: the default)."""
    rows = []
    for what, args, where, sweep in plan(level, coast, out, seeds, extra):
        run(args, where, sweep=sweep)
        if what == "sphere_local":
            jobs, _ = find_jobs(where)
            done = sum(j.status == "converged" for j in jobs)
            rows.append(row(level, coast, what, done, len(jobs), ["-m", *args]))
        elif what == "edge study":
            report = json.loads((where / "edge_report.json").read_text())
            rows.append(row(level, coast, what, report["converged"], report["edges"], args))
        else:
            result = json.loads((where / "result.json").read_text())
            rows.append(row(level, coast, what, int(result["status"] == "converged"), 1, args))
    return rows


def figure(rows: list[dict], path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 3.8), layout="constrained")
    ax = fig.subplots()
    coasts = sorted({int(r["coast"]) for r in rows})
    measurements = (("sphere_local", "o", "C0"), ("edge study", "s", "C1"),
                    ("pole to pole", "^", "C2"))  # fmt: skip
    for coast, style in zip(coasts, ("-", "--", ":", "-."), strict=False):
        for what, marker, colour in measurements:
            mine = [r for r in rows if r["measurement"] == what and int(r["coast"]) == coast]
            if not mine:
                continue
            x = [r["level"] for r in mine]
            y = [r["rate"] for r in mine]
            err = [[r["rate"] - r["ci_low"] for r in mine],
                   [r["ci_high"] - r["rate"] for r in mine]]  # fmt: skip
            ax.errorbar(x, y, yerr=err if what != "pole to pole" else None, marker=marker,
                        capsize=3, linestyle=style, color=colour,
                        label=f"{what}, stop.coast={coast}")  # fmt: skip
    levels = sorted({r["level"] for r in rows})
    ax.set_xticks(levels, [f"{lv:g}\n{10 * lv:.0f}%, {5 * lv / 3:.1f}" for lv in levels],
                  fontsize=7)  # fmt: skip
    ax.set_xlabel("level (occluded fraction, noise sigma in grey levels)", fontsize=8)
    ax.set_ylabel("converged (95% Wilson)", fontsize=8)
    ax.set_ylim(-0.02, 1.05)
    ax.legend(fontsize=7)
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))


def main(argv: list[str] | None = None) -> int:
    ap = argument_parser(__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=directory, default=ROOT / "runs" / "results" / "robustness")
    ap.add_argument("--levels", type=numbers(0, 8), default="0,1,2,3,4")
    ap.add_argument("--seeds", type=at_least(1), default=20)
    ap.add_argument("--coast", type=whole_numbers(0), default="0,3",
                    help="stop.coast settings, comma-separated")  # fmt: skip
    ap.add_argument("extra", nargs="*", help="overrides for every run (e.g. cache_dir=...)")
    args = ap.parse_args(argv)
    levels, coasts = args.levels, args.coast
    out = args.out.resolve()
    problem = first_problem(
        [(f"level {lv:g}, stop.coast={c}, {what}", run_arguments(a, where, sweep))
         for lv in levels for c in coasts
         for what, a, where, sweep in plan(lv, c, out, args.seeds, args.extra)]
    )  # fmt: skip
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    rows: list[dict] = []
    for level in levels:
        for coast in coasts:
            rows += measure(level, coast, out, args.seeds, args.extra)
            print(", ".join(f"{r['measurement']} {r['converged']}/{r['tasks']}"
                            for r in rows[-3:]),
                  f"at level {level:g}, stop.coast={coast}", flush=True)  # fmt: skip
    atomic_write(out / "robustness.csv", lambda tmp: tmp.write_text(csv_text(rows, COLUMNS)))
    figure(rows, out / "robustness.png")
    print(f"wrote {out / 'robustness.csv'} and {out / 'robustness.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(entry(main))

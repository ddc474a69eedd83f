"""A two-job sweep run one job at a time and then with the joblib launcher, on this machine.

Both sweeps are the same: two seeds of the foundation task on the globe (fixed strategy,
recording off, ``workers=1``), with the tolerances at zero so that every job runs exactly
``--iterations`` control cycles. A first sweep warms the cache (the prefiltered texture and
the taught view), so the timed sweeps only servo. Each sweep is timed as a user sees it, the
whole ``python -m framework run -m ...`` command, and the ratio of the two is printed:
measured in one run, so a busy machine slows both sides (but a busy machine also has fewer
free cores for the parallel side: the load averages are printed with the result).

Two settings of OpenCV's threads: its default (one per core: a job alone on the machine already
runs SIFT on both cores, which bounds what a second job can add) and one thread per job
(``OPENCV_FOR_THREADS_NUM=1``, for both sweeps: jobs that do not compete for the cores).

    .venv/bin/python benchmarks/sweep_parallel.py [--iterations 300] [--jobs 2] [--threads both]
        [--repeats 1]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.arguments import argument_parser, at_least, child, directory, entry  # noqa: E402


def sweep(out: Path, args: argparse.Namespace, *extra: str, env: dict | None = None) -> float:
    seeds = ",".join(str(s) for s in range(args.jobs))
    cmd = [
        sys.executable,
        "-m",
        "framework",
        "run",
        "-m",
        "+experiment=sphere_local",
        "strategy=fixed",
        "recording.enabled=false",
        "workers=1",
        f"seed={seeds}",
        f"cache_dir={args.cache_dir}",
        f"hydra.sweep.dir={out}",
        "overwrite=true",
        "hydra.callbacks.sweep_report.plots=false",
        *extra,
    ]
    started = time.perf_counter()
    proc = child(cmd, cwd=ROOT, capture_output=True, text=True, env=env)
    elapsed = time.perf_counter() - started
    if proc.returncode != 0:
        sys.exit(f"sweep failed:\n{proc.stderr[-2000:]}")
    return elapsed


def job_times(out: Path) -> list[float]:
    return [json.loads(p.read_text())["wall_time_s"] for p in sorted(out.glob("*/result.json"))]


def main() -> int:
    parser = argument_parser(__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=at_least(1), default=300)
    parser.add_argument("--jobs", type=at_least(1), default=2)
    parser.add_argument("--cache-dir", type=directory, default=str(ROOT / "runs" / "cache"))
    parser.add_argument("--threads", choices=["default", "one", "both"], default="both")
    parser.add_argument(
        "--repeats", type=at_least(1), default=1, help="pairs of sweeps, in alternating order"
    )
    args = parser.parse_args()
    timed = [
        f"stop.max_iterations={args.iterations}",
        "stop.tolerance_translation=0",
        "stop.tolerance_rotation_deg=0",
    ]
    settings = {"default": None, "one": "1"}
    chosen = list(settings) if args.threads == "both" else [args.threads]
    print(f"{args.jobs} jobs x {args.iterations} iterations, {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory(prefix="sweep_parallel_") as tmp:
        tmp = Path(tmp)
        sweep(tmp / "warm", args, "stop.max_iterations=1")
        for name in chosen:
            env = dict(os.environ)
            if settings[name]:
                env["OPENCV_FOR_THREADS_NUM"] = settings[name]
            print(f"OpenCV threads: {'one per job' if settings[name] else 'default'}")
            ratios = []
            for r in range(args.repeats):
                load_before = os.getloadavg()
                # alternate the order, so a load that rises or falls favours neither side
                times = {}
                for kind in ("basic", "joblib") if r % 2 == 0 else ("joblib", "basic"):
                    extra = (
                        ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={args.jobs}"]
                        if kind == "joblib"
                        else []
                    )
                    out = tmp / f"{kind}_{name}_{r}"
                    times[kind] = (sweep(out, args, *timed, *extra, env=env), job_times(out))
                load_after = os.getloadavg()
                (sequential, seq_jobs), (parallel, par_jobs) = times["basic"], times["joblib"]
                ratios.append(sequential / parallel)
                print(
                    f"  one job at a time (basic launcher): {sequential:6.1f} s  (jobs: "
                    + ", ".join(f"{t:.1f}" for t in seq_jobs)
                    + " s)"
                )
                print(
                    f"  joblib launcher, n_jobs={args.jobs}:      {parallel:6.1f} s  (jobs: "
                    + ", ".join(f"{t:.1f}" for t in par_jobs)
                    + " s)"
                )
                print(
                    f"  speed-up: {ratios[-1]:.2f}x; load average (1, 5, 15 min) before "
                    + "{:.2f} {:.2f} {:.2f}".format(*load_before)
                    + ", after {:.2f} {:.2f} {:.2f}".format(*load_after)
                )
            if len(ratios) > 1:
                print(
                    f"  median speed-up over {len(ratios)} pairs: {statistics.median(ratios):.2f}x"
                )
    return 0


if __name__ == "__main__":
    sys.exit(entry(main))

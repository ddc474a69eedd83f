"""The tracking benchmark: ``extractor=sift_klt`` against SIFT on every frame.

For each extractor, the robustness benchmark's measurements on clean images
(``benchmarks/robustness.py`` at level 0: ``sphere_local`` seeds 0-19, the edge study of
``sphere``, pole to pole with ``cost_optimal``), then the loop's rate: pole to pole with
``recording.enabled=false``, the two extractors in turn, ``--runs`` times each (warm cache), the
median ``loop_hz`` of each and their ratio, and the rate the render and extract stages alone
allow in the same runs (the loop's ceiling, which moves with the machine's speed), measured in
one run of this script so that a noisy machine affects both alike.

``OUT/tracking.csv`` has one row per extractor and measurement; ``OUT/tracking.png`` draws the
success rates and the loop rates.

    .venv/bin/python benchmarks/tracking.py                # about 10 min
    .venv/bin/python benchmarks/tracking.py --seeds 5 --runs 2
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.arguments import (  # noqa: E402
    argument_parser,
    at_least,
    directory,
    entry,
    first_problem,
)
from benchmarks.robustness import measure, run  # noqa: E402
from framework.cache import atomic_write  # noqa: E402
from framework.summary import csv_text  # noqa: E402

EXTRACTORS = ("sift", "sift_klt")
COLUMNS = ("extractor", "measurement", "converged", "tasks", "rate", "ci_low", "ci_high",
           "iterations", "loop_hz", "ceiling_hz", "command")  # fmt: skip


def rates(extractor: str, out: Path, seeds: int, extra: list[str]) -> list[dict]:
    rows = measure(0.0, None, out / extractor, seeds, [f"extractor={extractor}", *extra])
    pole = json.loads((out / extractor / "level0" / "pole" / "result.json").read_text())
    for r in rows:
        del r["level"], r["occlusion"], r["noise_sigma"], r["coast"]
        r.update(extractor=extractor, iterations="", loop_hz="", ceiling_hz="")
        if r["measurement"] == "pole to pole":
            r["iterations"] = pole["iterations"]
    return rows


def loop_rates(
    out: Path, runs: int, extra: list[str]
) -> tuple[dict[str, list[float]], dict[str, list[float]]]:
    """Pole to pole without recording, the extractors in turn: each run's loop_hz, and the
    rate its render and extract stages alone allow (their mean per cycle, ``timing_mean_ms``):
    the loop's ceiling on this machine at that moment."""
    hz: dict[str, list[float]] = {e: [] for e in EXTRACTORS}
    ceiling: dict[str, list[float]] = {e: [] for e in EXTRACTORS}
    for k in range(runs):
        for e in EXTRACTORS:
            where = out / "rate" / f"{e}-{k}"
            run(["+experiment=sphere", f"extractor={e}", "recording.enabled=false", *extra],
                where, sweep=False, one_thread=False)  # fmt: skip
            result = json.loads((where / "result.json").read_text())
            if result["status"] != "converged":
                raise SystemExit(f"error: pole to pole with {e} did not converge: {where}")
            hz[e].append(float(result["loop_hz"]))
            mean = result["timing_mean_ms"]
            ceiling[e].append(1000.0 / (mean["render"] + mean["extract"]))
            print(f"run {k}, {e}: {hz[e][-1]:.1f} Hz of {ceiling[e][-1]:.1f}", flush=True)
    return hz, ceiling


def figure(rows: list[dict], hz: dict[str, float], path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.2, 3.2), layout="constrained")
    left, right = fig.subplots(1, 2, width_ratios=[3, 1])
    what = [r["measurement"] for r in rows if r["extractor"] == EXTRACTORS[0]]
    x = np.arange(len(what))
    for k, e in enumerate(EXTRACTORS):
        mine = [r for r in rows if r["extractor"] == e]
        y = np.array([r["rate"] for r in mine])
        err = [y - [r["ci_low"] for r in mine], [r["ci_high"] for r in mine] - y]
        left.bar(x + (k - 0.5) * 0.38, y, 0.38, yerr=err, capsize=3, label=e)
    left.set_xticks(x, what, fontsize=8)
    left.set_ylabel("converged (95% Wilson)", fontsize=8)
    left.set_ylim(0, 1.08)
    left.legend(fontsize=7, loc="lower right")
    right.bar(list(hz), list(hz.values()), color=["C0", "C1"])
    right.set_ylabel("loop_hz, pole to pole (median)", fontsize=8)
    right.tick_params(labelsize=8)
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))


def main(argv: list[str] | None = None) -> int:
    ap = argument_parser(__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=directory, default=ROOT / "runs" / "results" / "tracking")
    ap.add_argument("--seeds", type=at_least(1), default=20, help="sphere_local seeds")
    ap.add_argument("--runs", type=at_least(1), default=5, help="timed pole-to-pole runs each")
    ap.add_argument("extra", nargs="*", help="overrides for every run (e.g. cache_dir=...)")
    args = ap.parse_args(argv)
    problem = first_problem(
        [(f"extractor={e}", ["-m", "+experiment=sphere", f"extractor={e}", *args.extra])
         for e in EXTRACTORS]  # as a sweep: its values are checked before it runs
    )  # fmt: skip
    if problem:  # an override every run takes, said before any of them runs
        print(f"error: {problem}", file=sys.stderr)
        return 2
    out = args.out.resolve()
    rows = [r for e in EXTRACTORS for r in rates(e, out, args.seeds, args.extra)]
    rates_hz, ceilings = loop_rates(out, args.runs, args.extra)
    hz = {e: float(np.median(v)) for e, v in rates_hz.items()}
    ceiling = {e: float(np.median(v)) for e, v in ceilings.items()}
    for r in rows:
        if r["measurement"] == "pole to pole":
            r["loop_hz"] = round(hz[r["extractor"]], 1)
            r["ceiling_hz"] = round(ceiling[r["extractor"]], 1)
    for r in rows:
        print(f"{r['extractor']}: {r['measurement']} {r['converged']}/{r['tasks']}")
    print("loop_hz median: " + ", ".join(f"{e} {v:.1f}" for e, v in hz.items()))
    print(
        "render + extract alone allow (median): "
        + ", ".join(f"{e} {v:.1f} Hz ({hz[e] / v:.2f} of it)" for e, v in ceiling.items())
    )
    print(f"sift_klt / sift = {hz['sift_klt'] / hz['sift']:.2f}")
    atomic_write(out / "tracking.csv", lambda tmp: tmp.write_text(csv_text(rows, COLUMNS)))
    figure(rows, hz, out / "tracking.png")
    print(f"wrote {out / 'tracking.csv'} and {out / 'tracking.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(entry(main))

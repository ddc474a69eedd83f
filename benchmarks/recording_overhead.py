"""What the Rerun recording costs the servo loop: pole to pole with recording off and on.

Runs ``+experiment=sphere`` (warm cache) in turn without recording, with it on the recorder's
own thread (``recording.background=true``) and with it in the loop (``background=false``,
the default), ``--runs`` times each, and prints each run's ``loop_hz`` (servo cycles
per second of the loop, result.json) and, per mode, the median over the runs of its rate over
the rate of the run without recording just before it: paired, so the machine's drift from run
to run (larger than what the recording costs) cancels; ``spread`` is a mode's largest run
over its smallest, minus one.

    .venv/bin/python benchmarks/recording_overhead.py [--runs 2] [--cache-dir runs/cache]
        [--out runs/results/recording_overhead]    # OUT/recording.csv
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.arguments import argument_parser, directory, entry  # noqa: E402
from framework.app import CONF_DIR, execute  # noqa: E402
from framework.cache import atomic_write  # noqa: E402
from framework.summary import csv_text  # noqa: E402

#: name -> the recording overrides
MODES = {
    "off": ["recording.enabled=false"],
    "background": ["recording.enabled=true", "recording.background=true"],
    "in the loop": ["recording.enabled=true", "recording.background=false"],
}


def loop_hz(mode: str, cache_dir: Path, out: Path) -> float:
    overrides = ["+experiment=sphere", *MODES[mode], f"cache_dir={cache_dir}"]
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    result = execute(cfg, out, overrides)
    if result["status"] != "converged":
        raise SystemExit(f"error: pole to pole did not converge ({result['reason']})")
    return float(result["loop_hz"])


def main() -> int:
    parser = argument_parser(__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10, help="runs of each mode")
    parser.add_argument("--cache-dir", type=directory, default=ROOT / "runs" / "cache")
    parser.add_argument(
        "--out", type=directory, default=ROOT / "runs" / "results" / "recording_overhead"
    )
    args = parser.parse_args()
    if args.runs < 1:
        print("error: --runs must be at least 1", file=sys.stderr)
        return 2
    hz: dict[str, list[float]] = {mode: [] for mode in MODES}
    with tempfile.TemporaryDirectory() as tmp:
        loop_hz("off", args.cache_dir, Path(tmp) / "warm")  # teach-in, training: not timed
        for k in range(args.runs):
            for mode in MODES:
                value = loop_hz(mode, args.cache_dir, Path(tmp) / f"{k}-{mode}")
                hz[mode].append(value)
                print(f"run {k}, recording {mode}: {value:.1f} Hz")
    median = {mode: float(np.median(values)) for mode, values in hz.items()}
    print("\nloop_hz median: " + ", ".join(f"{m} {v:.1f}" for m, v in median.items()))
    rows = []
    for mode in MODES:
        # paired: each run against the run without recording just before it (the machine's
        # speed drifts between runs far more than the recording costs)
        ratio = float(np.median(np.array(hz[mode]) / np.array(hz["off"])))
        spread = max(hz[mode]) / min(hz[mode]) - 1.0
        rows.append({"recording": mode, "runs": args.runs, "loop_hz": round(median[mode], 1),
                     "ratio_vs_off": round(ratio, 3), "spread": round(spread, 3)})  # fmt: skip
        if mode != "off":
            print(f"recording {mode} / off = {ratio:.3f} (median of the {args.runs} pairs)")
    table = args.out / "recording.csv"
    table.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(table, lambda tmp: tmp.write_text(csv_text(rows, list(rows[0]))))
    print(f"wrote {table}")
    return 0


if __name__ == "__main__":
    sys.exit(entry(main))

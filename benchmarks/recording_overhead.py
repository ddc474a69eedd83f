"""What the Rerun recording costs the servo loop: pole to pole with recording off and on.

Runs ``+experiment=sphere`` (warm cache) alternately without and with ``recording.enabled``,
``--runs`` times each, and prints each run's ``loop_hz`` (servo cycles per second of the loop,
result.json) and the ratio of the medians, on over off: measured in one run of this script, so a
noisy machine affects both sides alike.

    .venv/bin/python benchmarks/recording_overhead.py [--runs 2] [--cache-dir runs/cache]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from framework.app import CONF_DIR, execute  # noqa: E402


def loop_hz(recording: bool, cache_dir: str, out: Path) -> float:
    overrides = [
        "+experiment=sphere",
        f"recording.enabled={str(recording).lower()}",
        f"cache_dir={cache_dir}",
    ]
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    result = execute(cfg, out, overrides)
    if result["status"] != "converged":
        raise SystemExit(f"error: pole to pole did not converge ({result['reason']})")
    return float(result["loop_hz"])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2, help="runs with and without recording")
    parser.add_argument("--cache-dir", default=str(ROOT / "runs" / "cache"))
    args = parser.parse_args()
    if args.runs < 1:
        print("error: --runs must be at least 1", file=sys.stderr)
        return 2
    hz: dict[bool, list[float]] = {False: [], True: []}
    with tempfile.TemporaryDirectory() as tmp:
        loop_hz(False, args.cache_dir, Path(tmp) / "warm")  # teach-in, training: not timed
        for k in range(args.runs):
            for recording in (False, True):
                value = loop_hz(recording, args.cache_dir, Path(tmp) / f"{k}-{recording}")
                hz[recording].append(value)
                print(f"run {k}, recording {'on ' if recording else 'off'}: {value:.1f} Hz")
    off, on = float(np.median(hz[False])), float(np.median(hz[True]))
    print(f"\nloop_hz median: off {off:.1f}, on {on:.1f}; on / off = {on / off:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

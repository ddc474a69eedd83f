"""Where a control cycle's time goes, on the globe.

Runs the foundation task (servo to one reference view from perturbed starts) and prints the
median time per stage (render, extract, match, moments + control) and the ratio of the whole
loop to render + extract: how much the framework adds on top of the two stages that any visual
servo must pay. Ratios measured in one run, so a noisy machine affects both sides alike.

    .venv/bin/python benchmarks/loop_timing.py [--simulator globe|globe_pybullet] [--runs 3]
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.arguments import argument_parser, at_least, directory, entry  # noqa: E402
from framework import hookimpl  # noqa: E402
from framework.app import CONF_DIR, execute  # noqa: E402
from framework.registry import add_plugin, remove_plugin  # noqa: E402


class StageTimes:
    """A lifecycle listener collecting each cycle's stage timings and its wall time."""

    def __init__(self) -> None:
        self.stages: dict[str, list[float]] = {}
        self.cycles: list[float] = []
        self._last = None

    @hookimpl
    def on_step(self, run, step) -> None:
        now = time.perf_counter()
        if self._last is not None:
            self.cycles.append((now - self._last) * 1e3)
        self._last = now
        for stage, ms in step.timings_ms.items():
            self.stages.setdefault(stage, []).append(ms)

    @hookimpl
    def on_run_end(self, run, result) -> None:
        self._last = None


def main() -> int:
    parser = argument_parser(__doc__.splitlines()[0])
    parser.add_argument("--simulator", default="globe", choices=["globe", "globe_pybullet"])
    parser.add_argument("--extractor", default="sift", choices=["sift", "orb"])
    parser.add_argument("--runs", type=at_least(1), default=3)
    parser.add_argument("--recording", action="store_true", help="also log to Rerun")
    parser.add_argument("--cache-dir", type=directory, default="runs/cache")
    args = parser.parse_args()

    listener = StageTimes()
    add_plugin(listener)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for seed in range(args.runs):
                overrides = [
                    "+experiment=sphere_local",
                    f"simulator={args.simulator}",
                    f"extractor={args.extractor}",
                    f"seed={seed}",
                    f"cache_dir={args.cache_dir}",
                    f"recording.enabled={str(args.recording).lower()}",
                ]
                with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
                    cfg = compose("config", overrides=overrides)
                result = execute(cfg, Path(tmp) / str(seed), overrides)
                print(f"seed {seed}: {result['status']} in {result['iterations']} iterations")
    finally:
        remove_plugin(listener)

    med = {stage: float(np.median(v)) for stage, v in listener.stages.items()}
    loop = float(np.median(listener.cycles))
    print(f"\n{args.simulator} + {args.extractor}, {len(listener.cycles)} cycles")
    print(f"{'stage':<18}{'median ms':>10}")
    for stage in ("render", "extract", "match"):
        print(f"{stage:<18}{med[stage]:>10.2f}")
    print(f"{'moments+control':<18}{med['control']:>10.2f}")
    print(f"{'strategy':<18}{med['plan']:>10.2f}")
    print(f"{'whole cycle':<18}{loop:>10.2f}")
    ratio = loop / (med["render"] + med["extract"])
    print(f"\nratio loop / (render + extract) = {ratio:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(entry(main))

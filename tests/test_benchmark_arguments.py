"""The benchmarks' command lines: a bad flag is argparse's error and exit 2 before anything
runs, never a traceback (benchmarks/arguments.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    ("script", "flags", "message"),
    [
        ("navigation.py", ["--out", "/etc/passwd"],
         "argument --out: '/etc/passwd' is a file; allowed: a directory (created if missing)"),
        ("navigation.py", ["--jobs", "0"], "argument --jobs: 0; allowed: an integer >= 1"),
        ("view_graph_scaling.py", ["--steps", "abc"],
         "argument --steps: 'abc'; allowed: numbers in 1..90, comma-separated"),
        ("view_graph_scaling.py", ["--steps", ""],
         "argument --steps: ''; allowed: numbers in 1..90, comma-separated"),
        ("loop_timing.py", ["--runs", "-3"], "argument --runs: -3; allowed: an integer >= 1"),
        ("loop_timing.py", ["--cache-dir", "/etc/passwd/x"],
         "argument --cache-dir: '/etc/passwd' is a file; allowed: a directory (created if "
         "missing)"),
        ("sweep_parallel.py", ["--jobs", "zero"],
         "argument --jobs: 'zero'; allowed: an integer >= 1"),
        ("robustness.py", ["--coast", "0,-1"],
         "argument --coast: '0,-1'; allowed: whole numbers >= 0, comma-separated"),
        ("robustness.py", ["--out", "/etc/passwd"],
         "argument --out: '/etc/passwd' is a file; allowed: a directory (created if missing)"),
        ("tracking.py", ["--out", "/etc/passwd/x"],
         "argument --out: '/etc/passwd' is a file; allowed: a directory (created if missing)"),
        ("recording_overhead.py", ["--cache-dir", "/etc/passwd"],
         "argument --cache-dir: '/etc/passwd' is a file; allowed: a directory (created if "
         "missing)"),
    ],
)  # fmt: skip
def test_a_bad_benchmark_flag_is_argparses_error(script, flags, message):
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / script), *flags],
        capture_output=True, text=True, timeout=120, cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stderr.splitlines()[-1] == f"{script}: error: {message}"


def test_report_only_without_sweeps_is_an_error_and_writes_nothing(tmp_path):
    out = tmp_path / "nothing"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "navigation.py"), "--report-only",
         "--out", str(out)],
        capture_output=True, text=True, timeout=120, cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [
        f"error: --out: no sweeps under {out}; allowed: a benchmark's OUT"
    ]
    assert not out.exists()


@pytest.mark.parametrize(
    ("script", "flags", "message"),
    [
        ("navigation.py", ["--scenes", "sphere_local,sphere", "--strategies", "cost-optimal"],
         "error: sphere_local, pairs sweep: strategy: no option 'cost-optimal'; allowed: "
         "cost_optimal,"),
        ("navigation.py", ["--scenes", "sphere_local,sphere", "stop.max_iterations=abc"],
         "error: sphere_local, pairs sweep: stop.max_iterations: 'abc'; allowed: an integer"),
        ("robustness.py", ["--levels", "0,1", "stop.max_iterations=abc"],
         "error: level 0, stop.coast=0, sphere_local: stop.max_iterations: 'abc'; allowed: an "
         "integer"),
    ],
)  # fmt: skip
def test_an_override_the_framework_refuses_is_its_line_before_any_run(
    tmp_path, script, flags, message
):
    """Said before the first scene's jobs (minutes of them), not found later in a log."""
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / script), "--out", str(out), *flags],
        capture_output=True, text=True, timeout=120, cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.splitlines()) == 1 and proc.stderr.startswith(message), proc.stderr
    assert not out.exists()

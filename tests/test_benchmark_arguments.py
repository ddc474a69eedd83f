"""The benchmarks' command lines: a bad flag is one line and exit 2 before anything runs, never
a traceback; Ctrl-C is one line and exit 130 (benchmarks/arguments.py)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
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
        ("navigation.py", ["--pairs", "abc"], "argument --pairs: 'abc'; allowed: an integer >= 0"),
        ("robustness.py", ["--seeds", "0"], "argument --seeds: 0; allowed: an integer >= 1"),
        ("robustness.py", ["--levels", "9"],
         "argument --levels: '9'; allowed: numbers in 0..8, comma-separated"),
        ("tracking.py", ["--runs", "0"], "argument --runs: 0; allowed: an integer >= 1"),
    ],
)  # fmt: skip
def test_a_bad_benchmark_flag_is_one_line(script, flags, message):
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / script), *flags],
        capture_output=True, text=True, timeout=120, cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {message}; usage: {script}"), lines


@pytest.mark.parametrize(
    ("script", "flags", "message"),
    [
        ("navigation.py", ["--scenes", ","], "error: --scenes: none given; allowed: sphere,"),
        ("results.py", ["--only", ""], "error: --only: no section; allowed: edges,"),
    ],
)  # fmt: skip
def test_an_empty_choice_is_one_line_and_writes_nothing(tmp_path, script, flags, message):
    page = (ROOT / "docs" / "results.md").read_bytes()
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / script), *flags],
        capture_output=True, text=True, timeout=120, cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 2 and proc.stderr.startswith(message), proc.stderr
    assert len(proc.stderr.splitlines()) == 1
    assert (ROOT / "docs" / "results.md").read_bytes() == page


def test_an_interrupted_benchmark_lets_its_run_close_then_says_so(tmp_path):
    """Ctrl-C reaches the benchmark and the run it launched: the run gets the time it needs to
    close its results (``subprocess.run`` would kill it outright), and the benchmark ends with
    one line and code 130, as a framework run does."""
    closed, launched = tmp_path / "closed", tmp_path / "launched"
    # a run that needs a second to close after an interrupt, deaf to further ones (as a
    # framework run: framework.signals.ignore_further)
    run = tmp_path / "run.py"
    run.write_text(
        "import pathlib, signal, time\n"
        f"pathlib.Path({str(launched)!r}).touch()\n"
        "try:\n    time.sleep(60)\n"
        "except KeyboardInterrupt:\n    signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
        f"    time.sleep(1)\n    pathlib.Path({str(closed)!r}).touch()\n"
    )
    script = tmp_path / "bench.py"
    script.write_text(
        f"import sys\nsys.path.insert(0, {str(ROOT)!r})\n"
        "from benchmarks.arguments import child, entry\n"
        f"sys.exit(entry(lambda: child([sys.executable, {str(run)!r}]).returncode))\n"
    )
    proc = subprocess.Popen(
        [sys.executable, str(script)], stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    deadline = time.time() + 30
    while not launched.exists():
        assert time.time() < deadline and proc.poll() is None
        time.sleep(0.05)
    time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and err.splitlines() == ["interrupted"], err
    assert closed.exists()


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

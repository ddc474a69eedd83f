"""An interrupted sweep under the joblib launcher stops as a whole: Ctrl-C (every process of the
sweep signalled) or a signal to the launching process alone ends every job, no process
outlives the command, every job's result.json says how it ended (none `running`, none an
`error` of the interrupt), the jobs that never started count as not run, and the launching
process reports once, exit 130."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

#: end to end through real runs: `make test-fast` leaves them out
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
#: runs that go on until they are stopped (tests/test_signals.py's), two at a time: jobs 0
#: and 1 run, job 2 waits for a worker
SWEEP = ["+experiment=sphere_local", "controller.gain=0.02", "stop.max_iterations=100000",
         "stop.tolerance_translation=0", "navigation.recovery.stall=0", "seed=0,1,2",
         "recording.enabled=false", "workers=1", "hydra/launcher=joblib",
         "hydra.launcher.n_jobs=2", "hydra.callbacks.sweep_report.plots=false"]  # fmt: skip


def status(job: Path) -> str | None:
    try:
        return json.loads((job / "result.json").read_text())["status"]
    except (OSError, ValueError, KeyError):  # not yet, or being replaced this instant
        return None


def group_gone(pgid: int, timeout: float) -> bool:
    """Whether no process of the group is left within ``timeout`` seconds."""
    t0 = time.time()
    while time.time() - t0 < timeout:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.2)
    return False


@pytest.mark.parametrize("to_group", [True, False], ids=["ctrl-c", "kill-launcher"])
def test_an_interrupted_joblib_sweep_stops_as_a_whole(cache_dir, tmp_path, to_group):
    sweep = tmp_path / "sweep"
    err_path = tmp_path / "stderr"
    with open(err_path, "w") as err:
        proc = subprocess.Popen(
            [sys.executable, "-m", "framework", "run", "-m", *SWEEP,
             f"cache_dir={cache_dir}", f"hydra.sweep.dir={sweep}"],
            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=err, start_new_session=True,
        )  # fmt: skip
    pgid = proc.pid
    try:
        t0 = time.time()
        while not all(status(sweep / job) == "running" for job in ("0", "1")):
            assert proc.poll() is None, err_path.read_text()
            assert time.time() - t0 < 40, "the jobs did not start"
            time.sleep(0.2)
        time.sleep(1.0)
        if to_group:  # what a terminal's Ctrl-C does
            os.killpg(pgid, signal.SIGINT)
        else:  # kill PID: the workers hear nothing but from the launcher
            os.kill(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)
        assert group_gone(pgid, timeout=10), "a process of the sweep outlived the command"
    finally:
        with_survivors = not group_gone(pgid, timeout=0.1)
        if with_survivors:
            os.killpg(pgid, signal.SIGKILL)
    err = err_path.read_text()
    assert proc.returncode == 130, err
    lines = err.splitlines()
    assert [line for line in lines if line.startswith("sweep interrupted")] == [
        f"sweep interrupted; summary in {sweep / 'summary.md'}"
    ], err
    assert len(lines) <= 2 and "Traceback" not in err, err
    statuses = {job: status(sweep / job) for job in ("0", "1", "2")}
    # jobs 0 and 1 closed their runs; job 2 never started (its worker's first job goes on)
    assert statuses == {"0": "interrupted", "1": "interrupted", "2": "interrupted"}, statuses
    reason = json.loads((sweep / "2" / "result.json").read_text())["reason"]
    assert reason.startswith("not started"), reason
    assert not (sweep / "2" / ".hydra").exists()  # no job began after the interrupt
    assert not list(sweep.rglob(".running"))
    summary = (sweep / "summary.md").read_text()
    assert "3 jobs: 3 interrupted." in summary, summary

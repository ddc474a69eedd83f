"""Signals end a run as an interruption: result.json written, the recording completed, exit 130;
a killed run leaves no earlier result looking current (the bad-input review's cases 93-102)."""

from __future__ import annotations

import json
import operator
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
#: a run that goes on until it is stopped: it never arrives (tolerance 0) nor stalls, on any
#: machine (a slow gain alone arrived within seconds on a fast one)
SLOW = ["+experiment=sphere_local", "controller.gain=0.02", "stop.max_iterations=100000",
        "stop.tolerance_translation=0", "navigation.recovery.stall=0"]  # fmt: skip
#: test ids by the signal's name (its number says SIGHUP as "1")
NAME = operator.attrgetter("name")


#: the processes the test under way started: one still running when it ends (the test failed)
#: is killed, lest a run that never stops load the machine for every test after it
STARTED: list[subprocess.Popen] = []


@pytest.fixture(autouse=True)
def no_run_outlives_its_test():
    yield
    while STARTED:
        proc = STARTED.pop()
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def popen(args: list[str], **kwargs) -> subprocess.Popen:
    """``subprocess.Popen`` in the repository, its output read as text, killed with the test."""
    proc = subprocess.Popen(
        args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs
    )
    STARTED.append(proc)
    return proc


def start_run(cache_dir: Path, run_dir: Path, *extra: str, preexec_fn=None) -> subprocess.Popen:
    return popen(
        [sys.executable, "-m", "framework", "run", *SLOW, f"cache_dir={cache_dir}",
         f"hydra.run.dir={run_dir}", *extra],
        preexec_fn=preexec_fn,
    )  # fmt: skip


def test_a_run_started_with_the_signals_blocked_still_ends_on_one(cache_dir, tmp_path):
    """A signal mask is inherited across exec: started by a process that blocks SIGTERM (a
    test runner's thread did), the run held it pending, never handled, and servoed on."""

    def blocked():
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM, signal.SIGINT})

    run_dir = tmp_path / "run"
    proc = start_run(cache_dir, run_dir, preexec_fn=blocked)
    wait_servoing(proc, run_dir)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert json.loads((run_dir / "result.json").read_text())["status"] == "interrupted"


def wait_servoing(proc: subprocess.Popen, run_dir: Path, timeout: float = 120.0) -> None:
    """Until the run's recording exists (the servo loop has started), and a little more."""
    t0 = time.time()
    while not (run_dir / "run.rrd").exists():
        assert proc.poll() is None, proc.communicate()
        assert time.time() - t0 < timeout, "the run did not start servoing"
        time.sleep(0.2)
    time.sleep(2.0)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP], ids=NAME)
def test_a_signal_while_servoing_ends_the_run_as_interrupted(cache_dir, tmp_path, signum):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    # an earlier run's result in the same directory must not survive as this run's
    (run_dir / "result.json").write_text(json.dumps({"status": "converged", "iterations": 7}))
    proc = start_run(cache_dir, run_dir, "overwrite=true")
    wait_servoing(proc, run_dir)
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    result = json.loads((run_dir / "result.json").read_text())
    assert result["status"] == "interrupted" and result["iterations"] > 0
    verify = subprocess.run(
        [str(Path(sys.executable).parent / "rerun"), "rrd", "verify", str(run_dir / "run.rrd")],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert verify.returncode == 0, verify.stderr


@pytest.mark.parametrize("delay", [0.3, 0.5, 0.8])
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=NAME)
def test_a_signal_before_the_run_begins_is_one_line_and_exit_130(
    cache_dir, tmp_path, signum, delay
):
    """Ctrl-C or SIGTERM while the command line is checked and Hydra composes the config
    (raised as an exception there, one in ten came out as OmegaConf's AttributeError)."""
    proc = start_run(cache_dir, tmp_path / "run")
    time.sleep(delay)
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=60)
    # 130, or (an interrupt in the first moments of the run, now and then) Python's own exit
    # by SIGINT after the run closed itself: a shell's $? is 130 for both
    assert proc.returncode in (130, -signal.SIGINT), err
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    assert err.startswith("interrupted"), err


#: a SIGTERM that lands in a weakref callback, where Python cannot propagate it
SWALLOWED = """
import os, signal, sys, weakref
from framework.signals import interrupts_on_termination

class Thing:
    pass

def callback(_):
    os.kill(os.getpid(), signal.SIGTERM)
    for _ in range(100000):  # the handler runs here, inside the callback
        pass

try:
    with interrupts_on_termination():
        thing = Thing()
        ref = weakref.ref(thing, callback)
        del thing
        print("the block went on")
except KeyboardInterrupt as exc:
    print(f"interrupted: {exc}")
    sys.exit(130)
"""


def test_an_interrupt_swallowed_where_it_cannot_propagate_still_ends_the_run():
    """A SIGTERM that lands in a weakref callback (a sweep's job setting up) is only printed
    by Python ("Exception ignored in ..."); the run, and the sweep, went on to exit 0. It is
    raised again: at the next servo cycle, or at the end of the run's block, silently."""
    proc = subprocess.run(
        [sys.executable, "-c", SWALLOWED], cwd=ROOT, capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 130, (proc.stdout, proc.stderr)
    assert "interrupted: signal SIGTERM" in proc.stdout
    assert "Exception ignored" not in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.parametrize("gap", [0.05, 0.3])
def test_a_second_interrupt_while_closing_changes_nothing(cache_dir, tmp_path, gap):
    """A double Ctrl-C (the review's case 101): the first ends the run, the second, while the
    run closes its files, is ignored: no traceback from an exit hook, a complete result."""
    run_dir = tmp_path / "run"
    proc = start_run(cache_dir, run_dir)
    wait_servoing(proc, run_dir)
    proc.send_signal(signal.SIGINT)
    time.sleep(gap)
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "Exception ignored" not in err, err
    assert json.loads((run_dir / "result.json").read_text())["status"] == "interrupted"


def test_a_basic_sweep_interrupted_says_so_in_one_line(cache_dir, tmp_path):
    """The basic launcher runs the jobs one after another in this process: SIGTERM in the
    first ends the sweep with one line (the job, its partial result, the summary), exit 130;
    the jobs after it never start."""
    sweep = tmp_path / "sweep"
    proc = popen(
        [sys.executable, "-m", "framework", "run", "-m", *SLOW, "seed=0,1",
         f"cache_dir={cache_dir}", f"hydra.sweep.dir={sweep}"],
    )  # fmt: skip
    wait_servoing(proc, sweep / "0")
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.splitlines() == [
        f"sweep interrupted in job 0 (partial result in {sweep / '0' / 'result.json'}); "
        f"summary in {sweep / 'summary.md'}"
    ], err
    assert json.loads((sweep / "0" / "result.json").read_text())["status"] == "interrupted"
    assert not (sweep / "1" / "result.json").exists()


def test_a_killed_run_leaves_its_directory_marked_running(cache_dir, tmp_path):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "result.json").write_text(json.dumps({"status": "converged", "iterations": 7}))
    proc = start_run(cache_dir, run_dir, "recording.enabled=true", "overwrite=true")
    wait_servoing(proc, run_dir)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    assert json.loads((run_dir / "result.json").read_text())["status"] == "running"


def test_a_second_run_into_a_running_directory_is_one_line_and_the_first_goes_on(
    cache_dir, tmp_path
):
    """Two runs into one directory (``runs/<date>/<time>`` of the same second; here
    overwrite=true, which replaces an ended run, never a running one): the second is one line
    and exit 2, the first's result and log as they were; its marker goes when it ends."""
    run_dir = tmp_path / "run"
    first = start_run(cache_dir, run_dir)
    wait_servoing(first, run_dir)
    result, log = (run_dir / "result.json").read_bytes(), (run_dir / "run.log").read_text()
    second = subprocess.run(
        [sys.executable, "-m", "framework", "run", "+experiment=sphere_local",
         f"cache_dir={cache_dir}", f"hydra.run.dir={run_dir}", "overwrite=true"],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert second.returncode == 2
    assert second.stderr.splitlines() == [
        f"error: hydra.run.dir: another run (pid {first.pid}) is writing to {run_dir}; "
        "allowed: another hydra.run.dir, or wait until it ends"
    ]
    assert (run_dir / "result.json").read_bytes() == result
    assert (run_dir / "run.log").read_text().startswith(log)
    first.send_signal(signal.SIGINT)
    out, err = first.communicate(timeout=60)
    assert first.returncode == 130, err
    assert json.loads((run_dir / "result.json").read_text())["status"] == "interrupted"
    assert not (run_dir / ".running").exists()


def test_the_report_lists_a_job_without_result_as_missing(tmp_path):
    from framework.summary import find_jobs, method_statistics

    sweep = tmp_path / "sweep"
    for num, status in ((0, "converged"), (1, None)):
        job = sweep / str(num)
        (job / ".hydra").mkdir(parents=True)
        (job / ".hydra" / "overrides.yaml").write_text(f"- strategy=static\n- seed={num}\n")
        if status:
            result = {"status": status, "strategy": "static", "iterations": 10,
                      "overrides": ["strategy=static", f"seed={num}"]}  # fmt: skip
            (job / "result.json").write_text(json.dumps(result))
    jobs, warnings = find_jobs(sweep)
    assert [(j.name, j.status) for j in jobs] == [("0", "converged"), ("1", "missing")]
    assert any("no result.json" in w for w in warnings)
    (stats,) = method_statistics(jobs)
    # the killed job is no failed task: one task, converged
    assert (stats.tasks, stats.converged, stats.success.n, stats.not_run) == (2, 1, 1, 1)


WORKERS_SCRIPT = """
import os, sys, time
sys.path.insert(0, {tests!r})
from conftest import compose_config
from framework.schema import validate
from framework.workers import parallel_map

def work(rig, item):
    with open({pids!r}, "a") as fh:
        fh.write(f"{{os.getpid()}}\\n")
    time.sleep(60)

if __name__ == "__main__":
    cfg = validate(compose_config(["+experiment=sphere_local", "cache_dir=" + {cache!r}]))
    parallel_map(cfg, work, list(range(4)), 2, "work")
"""


def test_workers_end_with_a_parent_killed_outright(cache_dir, tmp_path):
    """SIGKILL runs no handler: the teach-in and training workers would go on writing to the
    cache for minutes (the review's case 95); they end with their parent instead."""
    pids = tmp_path / "pids"
    script = tmp_path / "pool.py"
    tests = str(Path(__file__).parent)
    script.write_text(WORKERS_SCRIPT.format(tests=tests, pids=str(pids), cache=str(cache_dir)))
    proc = subprocess.Popen([sys.executable, str(script)], cwd=ROOT)
    STARTED.append(proc)
    t0 = time.time()
    while not (pids.is_file() and len(pids.read_text().split()) >= 2):
        assert proc.poll() is None and time.time() - t0 < 120, "the workers did not start"
        time.sleep(0.2)
    workers = [int(p) for p in pids.read_text().split()]
    proc.kill()
    proc.wait(30)
    t0 = time.time()
    alive = workers
    while alive and time.time() - t0 < 10:
        time.sleep(0.2)
        alive = [w for w in workers if Path(f"/proc/{w}").exists() and _running(w)]
    assert not alive, f"workers {alive} outlived their parent"


def _running(pid: int) -> bool:
    """Not a zombie (an ended process its parent has not reaped yet)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


def test_a_signal_the_process_was_started_to_ignore_stays_ignored(cache_dir, tmp_path):
    """Under ``nohup`` SIGHUP is ignored from the start: neither before the run begins nor
    during it does it end the run."""
    run_dir = tmp_path / "run"
    proc = popen(
        [sys.executable, "-m", "framework", "run", "+experiment=sphere_local",
         "recording.enabled=false", f"cache_dir={cache_dir}", f"hydra.run.dir={run_dir}"],
        preexec_fn=lambda: signal.signal(signal.SIGHUP, signal.SIG_IGN),
    )  # fmt: skip
    for delay in (0.5, 1.5):
        time.sleep(delay)
        if proc.poll() is None:
            proc.send_signal(signal.SIGHUP)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert json.loads((run_dir / "result.json").read_text())["status"] == "converged"


def _nested_items(rig, item):
    return os.getpid(), item * 2


def _sweep_job(cache: str, item: int):
    from conftest import compose_config

    from framework.schema import validate
    from framework.workers import parallel_map

    cfg = validate(compose_config(["+experiment=sphere_local", "cache_dir=" + cache]))
    return os.getpid(), parallel_map(cfg, _nested_items, [item, item + 1], 2, "work")


def test_a_pool_asked_for_inside_a_sweeps_worker_runs_its_items(cache_dir):
    """A joblib sweep's job that teaches or trains asks for a pool of its own (workers=2):
    joblib runs it inside the sweep's worker process itself, which must not take itself for
    an orphaned worker (it ended itself: TerminatedWorkerError, the sweep lost)."""
    from joblib import Parallel, delayed

    done = Parallel(n_jobs=2)(delayed(_sweep_job)(str(cache_dir), k) for k in (0, 10))
    for (worker, results), k in zip(done, (0, 10), strict=True):
        assert [r[1] for r in results] == [2 * k, 2 * k + 2]
        assert worker != os.getpid()

"""An interrupt of a sweep whose jobs run in joblib's worker processes (``hydra/launcher=joblib``)
ends the whole sweep as one.

Ctrl-C reaches every process of the sweep at once; ``kill``, ``timeout`` or a container's stop
often only the process that launched it (the *launcher*). Either way:

* A **worker** (a process the launcher started, that runs jobs) closes the run it is in (its
  ``result.json`` says ``interrupted``), prints nothing, tells the launcher and then *parks*:
  it takes no further job and waits to be stopped (:func:`park`). A worker must not end on its
  own: loky would take the pool for broken and kill the other workers while they are still
  writing their results. Between jobs an interrupt parks it at once (:func:`park_between_jobs`).
* The **launcher** (:func:`stop_sweep`, from its signal handler) interrupts every worker, waits
  until the runs under way have written their results, kills the workers, marks what is left
  (a job whose worker was killed before it wrote its result; a job that never started) as
  ``interrupted``, writes the sweep's report once and exits 130.

A process knows it is a worker by :data:`LAUNCHER_PID`, which the launcher sets for the
processes it starts (:func:`mark_launcher`): the launcher's pid is then its parent's.
"""

from __future__ import annotations

import atexit
import logging
import multiprocessing
import os
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from types import FrameType
from typing import Any, NoReturn

log = logging.getLogger(__name__)

#: the pid of the command's process, in the environment its worker processes inherit
LAUNCHER_PID = "FRAMEWORK_LAUNCHER_PID"
#: the signals that interrupt a run (``framework.signals``)
INTERRUPTS = tuple(
    s for s in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s is not None
)
#: seconds the launcher waits for the runs under way to write their results
CLOSE_S = 10.0
#: seconds a parked worker waits to be stopped before it ends itself (its launcher could not
#: be told: it ignores the signal)
PARK_S = 30.0
NOT_STARTED = "not started: the sweep was interrupted"


def mark_launcher() -> None:
    """This process launches whatever it starts: its worker processes know it by its pid."""
    os.environ[LAUNCHER_PID] = str(os.getpid())


def in_worker() -> bool:
    """Whether this process is a worker of a sweep's launcher (started by it, running jobs)."""
    launcher = os.environ.get(LAUNCHER_PID, "")
    return launcher.isdigit() and int(launcher) == os.getppid() != os.getpid()


# ------------------------------------------------------------------------------ the workers


def park(result: Path | None = None) -> NoReturn:
    """In a worker whose run was interrupted and has written its ``result``: tell the launcher
    (the sweep stops, even if only this process was signalled) and wait to be stopped by it;
    nothing on the console (the launcher reports), a line in the job's log. Ends the process
    itself (exit code 130) when the launcher is gone, or after :data:`PARK_S`."""
    from framework.signals import ignore_further

    ignore_further()
    launcher = int(os.environ[LAUNCHER_PID])
    message = "interrupted; the sweep stops" + (f"; partial result in {result}" if result else "")
    record = log.makeRecord(log.name, logging.INFO, __file__, 0, message, None, None)
    for handler in logging.getLogger().handlers:  # the job's run.log, complete
        if isinstance(handler, logging.FileHandler):
            handler.handle(record)
        handler.flush()
    try:
        os.kill(launcher, signal.SIGTERM)
    except OSError:
        pass
    # what a normal exit would do now (the launcher's SIGKILL runs nothing): its locks
    # unregistered, lest their resource tracker warn of them as leaked on the console
    atexit._run_exitfuncs()
    deadline = time.monotonic() + PARK_S
    while os.getppid() == launcher and time.monotonic() < deadline:
        time.sleep(0.1)
    os._exit(130)


def _park_on_signal(signum: int, frame: FrameType | None) -> None:
    park()


def park_between_jobs() -> None:
    """In a worker, once its run is over: an interrupt before its next run parks it (a signal
    in loky's or Hydra's code between two jobs would start the next job, or break the pool).
    Signals the process ignores (``nohup``, an interrupt already handled) stay ignored."""
    for s in INTERRUPTS:
        if signal.getsignal(s) is not signal.SIG_IGN:
            signal.signal(s, _park_on_signal)


# ------------------------------------------------------------------------------ the launcher


def stop_sweep(frame: FrameType | None) -> bool:
    """In the launcher's signal handler (``frame``: where the interrupt came): when it is
    running a sweep's jobs in joblib's workers, stop them all, mark the jobs that did not end
    as ``interrupted``, write the report and print its one line. False (nothing done) when
    the interrupt came elsewhere."""
    launch = _joblib_launch(frame)
    if launch is None:
        return False
    sweep_dir = Path(str(launch["sweep_dir"]))
    workers = multiprocessing.active_children()
    for worker in workers:  # those that were not signalled with the launcher (kill PID)
        _signal(worker.pid, signal.SIGTERM)
    _wait_closed(sweep_dir, {w.pid for w in workers})
    kill_workers()
    launcher = launch["launcher"]
    _mark_unfinished(sweep_dir)
    _mark_not_started(sweep_dir, launcher, launch["job_overrides"], launch["initial_job_idx"])
    from framework.app import _report_interrupted_sweep

    _report_interrupted_sweep(sweep_dir, launcher.config.hydra)
    return True


def kill_workers() -> bool:
    """Kill this process's worker processes and wait for their end: the idle workers of a
    sweep whose jobs have all ended would otherwise outlive it (loky keeps them for reuse).
    Whether there were any."""
    workers = multiprocessing.active_children()
    for worker in workers:
        _signal(worker.pid, signal.SIGKILL)
    for worker in workers:
        _reap(worker.pid)
    return bool(workers)


def _joblib_launch(frame: FrameType | None) -> dict[str, Any] | None:
    """The locals of Hydra's joblib launcher's ``launch`` if ``frame`` is inside it (the
    sweep's directory, its jobs' overrides, the launcher): the launcher keeps them nowhere
    else."""
    core = sys.modules.get("hydra_plugins.hydra_joblib_launcher._core")
    if core is None:
        return None
    while frame is not None:
        if frame.f_code is core.launch.__code__:
            found = frame.f_locals
            keys = ("sweep_dir", "launcher", "job_overrides", "initial_job_idx")
            return found if all(k in found for k in keys) else None
        frame = frame.f_back
    return None


def _signal(pid: int | None, signum: int) -> None:
    if pid:
        try:
            os.kill(pid, signum)
        except OSError:  # gone already
            pass


def _reap(pid: int | None) -> None:
    """Wait for a killed worker's end (else it outlives the launcher as a zombie)."""
    try:
        if pid:
            os.waitpid(pid, 0)
    except ChildProcessError:  # reaped already (by loky's thread)
        pass


def _wait_closed(sweep_dir: Path, workers: set[int]) -> None:
    """Until no run of the sweep's workers is under way (their runs' markers gone: each has
    written its result), at most :data:`CLOSE_S`."""
    deadline = time.monotonic() + CLOSE_S
    while time.monotonic() < deadline:
        owners = {_owner(marker) for marker in sweep_dir.rglob(_running())}
        if not any(pid in workers and _alive(pid) for pid in owners):
            return
        time.sleep(0.1)


def _running() -> str:
    """The marker of a run under way in its directory (:data:`framework.app.RUNNING`)."""
    from framework.app import RUNNING  # framework.app imports this module's users

    return RUNNING


def _owner(marker: Path) -> int:
    try:
        return int(marker.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return 0


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (not a zombie: a worker that ended and is not reaped yet)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False
    except IndexError:
        return True


def _mark_unfinished(sweep_dir: Path) -> None:
    """Every job whose worker was killed before it wrote its result (``result.json`` says
    ``running``, or there is none yet): ``interrupted``, with what its run had written."""
    for hydra in sweep_dir.rglob(".hydra"):
        job_dir = hydra.parent
        if job_dir == sweep_dir:
            continue
        result = _read(job_dir / "result.json")
        if result is not None and result.get("status") != "running":
            continue
        mark_interrupted(
            job_dir / "result.json",
            "interrupted (its process was stopped before the run closed)",
            _overrides(hydra / "overrides.yaml"),
        )
        (job_dir / _running()).unlink(missing_ok=True)


def mark_interrupted(path: Path, reason: str, overrides: Sequence[str] = ()) -> None:
    """The ``result.json`` at ``path`` says ``interrupted`` (for ``reason``), with what the run
    had written there (its header: overrides, parts; else ``overrides``)."""
    result = _read(path) or {"overrides": list(overrides)}
    _write(path, {**_empty(), **result, "status": "interrupted", "reason": reason})


def _mark_not_started(
    sweep_dir: Path, launcher: Any, job_overrides: Sequence[Sequence[str]], first: int
) -> None:
    """A ``result.json`` saying ``interrupted`` (not started) for every job of the batch that
    had not begun, so the report counts it as not run. Its directory is the one Hydra would
    have given it."""
    for idx, overrides in enumerate(job_overrides, start=first):
        job_dir = _job_dir(sweep_dir, launcher, overrides, idx)
        if job_dir is None or (job_dir / "result.json").exists() or (job_dir / ".hydra").exists():
            continue
        result = {**_empty(), "overrides": list(overrides), "status": "interrupted"}
        _write(job_dir / "result.json", {**result, "reason": NOT_STARTED})


def _job_dir(sweep_dir: Path, launcher: Any, overrides: Sequence[str], idx: int) -> Path | None:
    """``hydra.sweep.dir`` / ``hydra.sweep.subdir`` of job ``idx`` (``${hydra.job.num}``
    without composing its config); None when it cannot be told."""
    from omegaconf import OmegaConf, open_dict

    raw = OmegaConf.to_container(launcher.config.hydra.sweep, resolve=False).get("subdir")
    if raw == "${hydra.job.num}":
        return sweep_dir / str(idx)
    try:
        cfg = launcher.hydra_context.config_loader.load_sweep_config(
            launcher.config, list(overrides)
        )
        with open_dict(cfg):
            cfg.hydra.job.num = idx
        return sweep_dir / str(cfg.hydra.sweep.subdir)
    except Exception as exc:  # its directory unknown: the report is still right about the rest
        log.warning("job %d: no directory for its result (%s)", idx, exc)
        return None


def _empty() -> dict[str, Any]:
    """The fields of a result a run that did nothing has (:func:`framework.app.failed_result`)."""
    from framework.app import failed_result  # framework.app imports this module's users

    result = failed_result({}, "interrupted", "interrupted", time.time())
    return {k: v for k, v in result.items() if k not in ("status", "reason")}


def _read(path: Path) -> dict[str, Any] | None:
    from framework.cache import read_json_object

    return read_json_object(path)


def _overrides(path: Path) -> list[str]:
    from framework.summary import overrides_of  # scipy: only once a sweep is interrupted

    return overrides_of(path)


def _write(path: Path, result: dict[str, Any]) -> None:
    """``result.json``, atomically, if the directory takes it (a warning in the log if not)."""
    from framework.cache import atomic_write_json

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_json(path, result)
    except OSError as exc:
        log.warning("cannot write %s (%s)", path, exc.strerror)

"""One run, from a composed config to ``result.json``: the Hydra application behind
``python -m framework run``. The jobs themselves are their modules' (``job=servo`` and
``scene``: :mod:`framework.navigate`; ``cost_study``: :mod:`framework.study`; ``edge_study``:
:mod:`framework.edge_study`; a shard of the training runs: :mod:`framework.shards`); this one
validates, dispatches and writes the result.

Everything a config names is checked before anything runs (schemas, plugin names and their
settings, the task's view ids); only then is the scene built, the reference views taught
(cached) and the loop started. ``result.json`` is written atomically at the end, and also when
the run fails, so a sweep always has one per job. While it runs, the directory is the run's
alone (:data:`RUNNING`): a second run there is refused, the first's result and log untouched.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import socket
import sys
import time
import traceback
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf
from threadpoolctl import threadpool_limits

from framework.cache import UNWRITABLE, atomic_write_json, read_json_object
from framework.errors import ConfigError, UnreachableGoal, UserError
from framework.registry import Registry, load_registry
from framework.schema import Config, validate
from framework.signals import ignore_further, interrupts_on_termination

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"
log = logging.getLogger(__name__)


#: in a run directory while its run is under way: the run's pid and host
RUNNING = ".running"
#: in a run directory that ``overwrite=true`` replaces: the earlier run, until the new one is
#: past its input (:func:`set_aside`)
REPLACED = ".replaced"


def execute(
    raw: DictConfig | dict,
    output_dir: Path,
    overrides: list[str] | None = None,
    registry: Registry | None = None,
) -> dict[str, Any]:
    """Run one task and write ``result.json``, ``views.json`` and ``run.rrd`` to
    ``output_dir``. Returns the result."""
    output_dir = Path(output_dir)
    overwrite = raw.get("overwrite", False) if isinstance(raw, DictConfig | dict) else False
    _claim(output_dir, str(overwrite).lower() in ("true", "yes", "on", "1"))
    try:
        return _execute(raw, output_dir, overrides, registry)
    finally:  # also on an error or an interrupt; a run killed outright leaves its marker
        with contextlib.suppress(OSError):
            (output_dir / RUNNING).unlink()


def _claim(output_dir: Path, overwrite: bool) -> None:
    """``output_dir`` for this run alone: its marker (:data:`RUNNING`), created atomically,
    refuses a second run there (two runs started within the same second share
    ``runs/<date>/<time>``); the marker of a run that is gone (killed) is taken over. An
    earlier run's ``result.json`` there is refused too, unless ``overwrite``: the directory
    may be one only Hydra resolves, or its run may have ended since the command line was
    checked. Nothing in the directory is touched when refused."""
    marker = output_dir / RUNNING
    try:
        output_dir.mkdir(parents=True, exist_ok=True)
        for _ in range(2):
            try:
                fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                owner = live_owner(marker)
                if owner:
                    raise UserError(
                        f"hydra.run.dir: another run ({owner}) is writing to {output_dir}; "
                        "allowed: another hydra.run.dir, or wait until it ends"
                    ) from None
                marker.unlink(missing_ok=True)  # its run was killed
                continue
            with os.fdopen(fd, "w") as fh:
                fh.write(f"{os.getpid()} {socket.gethostname()}\n")
            break
    except OSError as exc:
        raise UserError(
            f"hydra.run.dir: cannot write the run directory {output_dir} ({exc.strerror}: "
            f"{exc.filename}); allowed: a writable directory"
        ) from None
    earlier = output_dir / "result.json"
    if earlier.is_file() and not earlier_input_error(earlier):
        if not overwrite:
            marker.unlink(missing_ok=True)
            raise UserError(
                f"hydra.run.dir: '{output_dir}' holds an earlier run (result.json); allowed: "
                "another directory, or overwrite=true to replace that run"
            )
        _restart_log(output_dir)  # replaced: the earlier run's log lines go with it


def earlier_input_error(path: Path) -> bool:
    """Whether the ``result.json`` at ``path`` is only that of a run refused for its input
    (``input_error``): nothing ran, so nothing there needs keeping, and the run with the
    input corrected may have the directory."""
    result = read_json_object(path)
    return result is not None and result.get("input_error") is True


def set_aside(run_dir: Path) -> bool:
    """``overwrite=true`` over an earlier run in ``run_dir``: everything in it moves into
    ``run_dir/.replaced`` before Hydra writes the new run's config and log there, so that a
    run refused for its input (a typo, a view the scene lacks) leaves the earlier run as it
    was (:func:`settle`). True when there was an earlier run to set aside."""
    import shutil

    earlier = run_dir / "result.json"
    if not earlier.is_file() or earlier_input_error(earlier):
        return False
    aside = run_dir / REPLACED
    if aside.exists():  # a replacement killed outright: its earlier run was being replaced
        shutil.rmtree(aside)
    aside.mkdir()
    for entry in list(run_dir.iterdir()):
        if entry.name not in (REPLACED, RUNNING):
            entry.rename(aside / entry.name)
    return True


def settle(run_dir: Path) -> None:
    """After a run that :func:`set_aside` made room for: one that got past its input replaces
    the earlier run (which goes); one refused for its input (its result says
    ``input_error``, or it wrote none) is undone, and the earlier run comes back as it was."""
    import shutil

    aside = run_dir / REPLACED
    if not aside.is_dir():
        return
    result = run_dir / "result.json"
    if result.is_file() and not earlier_input_error(result):
        shutil.rmtree(aside)
        return
    for entry in list(run_dir.iterdir()):
        if entry.name in (REPLACED, RUNNING):
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()
    for entry in list(aside.iterdir()):
        entry.rename(run_dir / entry.name)
    aside.rmdir()


def _restart_log(output_dir: Path) -> None:
    """Empty the run's log file (Hydra's file handler, opened for appending) in
    ``output_dir``."""
    for handler in logging.getLogger().handlers:
        if not isinstance(handler, logging.FileHandler) or handler.stream is None:
            continue
        if Path(handler.baseFilename).parent == output_dir.resolve():
            with contextlib.suppress(OSError):
                handler.acquire()
                try:
                    handler.stream.seek(0)
                    handler.stream.truncate()
                finally:
                    handler.release()


def live_owner(marker: Path) -> str | None:
    """``pid N`` (``on HOST``) of the run whose marker this is while it lives; None when it
    is gone (its pid no longer runs here, or the marker is empty and seconds old: killed as
    it began). Another host's run is taken to live: its pid cannot be asked."""
    try:
        pid, host = marker.read_text().split()
        pid = int(pid)
    except ValueError:  # empty: being written this instant, or left so by a killed run
        try:
            return "just starting" if time.time() - marker.stat().st_mtime < 5 else None
        except OSError:
            return None
    except OSError:
        return None
    if host != socket.gethostname():
        return f"pid {pid} on {host}"
    if pid == os.getpid():
        return None
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return None
    except PermissionError:  # another user's
        pass
    return f"pid {pid}"


def _execute(
    raw: DictConfig | dict,
    output_dir: Path,
    overrides: list[str] | None,
    registry: Registry | None,
) -> dict[str, Any]:
    """:func:`execute` once the directory is the run's."""
    started = time.time()
    header: dict[str, Any] = {"overrides": list(overrides or [])}
    _mark_running(output_dir, header, started)
    try:
        if raw is not None and isinstance(raw, DictConfig | dict):
            cache_dir = Path(str(raw.get("cache_dir", "runs/cache")))
            if cache_dir.exists() and not cache_dir.is_dir():
                raise UserError(f"cache_dir: '{cache_dir}' is a file; allowed: a directory")
        cfg = validate(raw)
        header.update(seed=cfg.seed, experiment=cfg.experiment)
        registry = registry or load_registry(cfg.plugins)
        _check_plugin_groups(cfg, registry, header)
        # numpy's BLAS on one thread: its operations here are small (a frame's rays, a 6x6
        # law), and a BLAS pool that spins on a busy machine made rendering ten times slower
        with threadpool_limits(limits=1, user_api="blas"):
            result = _job(cfg, registry, output_dir, header)
    except UserError as exc:
        failed = {**failed_result(header, "error", str(exc), started), "input_error": True}
        if isinstance(exc, UnreachableGoal):  # sweeps count a task no chain reaches apart
            failed["goal_connected"] = exc.connected
        atomic_write_json(output_dir / "result.json", failed)
        raise
    except KeyboardInterrupt:
        atomic_write_json(
            output_dir / "result.json", failed_result(header, "interrupted", "interrupted", started)
        )
        raise
    except OSError as exc:
        if exc.errno not in UNWRITABLE:
            _write_failed(output_dir, failed_result(header, "error", f"OSError: {exc}", started))
            raise
        why = unwritable(output_dir, exc)
        _write_failed(output_dir, failed_result(header, "error", why, started))
        raise UserError(why) from None
    except Exception as exc:
        msg = f"{type(exc).__name__}: {exc}"
        failed = failed_result(header, "error", msg, started)
        done = getattr(exc, "partial_result", None)  # the cycles a run did before it failed
        if isinstance(done, dict):
            failed = {**failed, **done, "status": "error", "reason": msg}
        _write_failed(output_dir, failed)
        raise
    result = {**header, **result, "wall_time_s": time.time() - started}
    try:
        atomic_write_json(output_dir / "result.json", result)
    except OSError as exc:
        if exc.errno not in UNWRITABLE:
            raise
        raise UserError(unwritable(output_dir, exc)) from None
    if result.get("status") == "interrupted":  # the servo loop stopped on an interrupt
        raise KeyboardInterrupt
    return result


def _mark_running(output_dir: Path, header: dict, started: float) -> None:
    """The directory says a run is under way: a run killed outright never leaves an earlier
    run's result looking like its own (its trace, views and recording are removed)."""
    try:
        output_dir.mkdir(parents=True, exist_ok=True)
        marker = failed_result(header, "running", "running", started)
        atomic_write_json(output_dir / "result.json", marker)
        from framework.report import REPORT_FILES  # a report of the run this one replaces

        stale = ("trace.json", "views.json", "views.png", "run.rrd", "edge_report.json")
        for name in (*stale, *REPORT_FILES):
            (output_dir / name).unlink(missing_ok=True)
    except OSError as exc:
        # a rename names the file it replaces second (the first is its temporary file)
        why = (
            f"hydra.run.dir: cannot write the run directory {output_dir} ({exc.strerror}: "
            f"{exc.filename2 or exc.filename}); allowed: a writable directory"
        )
        with contextlib.suppress(OSError):  # never a result that says running
            failed = {**failed_result(header, "error", why, started), "input_error": True}
            atomic_write_json(output_dir / "result.json", failed)
        raise UserError(why) from None


def _check_plugin_groups(cfg: Config, registry: Registry, header: dict) -> None:
    """Every plugin group validated against its plugin's schema before anything is built;
    the header (result.json) names the parts."""
    for kind in ("simulator", "extractor", "controller", "strategy", "estimator", "perturbation"):
        group = getattr(cfg, kind)
        registry.settings(kind, group)
        header[kind] = group["name"]
    if cfg.perturbation["name"] != "none":  # what the live camera's images went through
        header["perturbation"] = dict(cfg.perturbation)


def _job(cfg: Config, registry: Registry, output_dir: Path, header: dict) -> dict[str, Any]:
    """The job ``cfg.job`` names (or only its share of the training runs, ``shard.count`` >
    0): its result."""
    if cfg.shard.count:
        from framework.shards import run_shard

        return run_shard(cfg, registry, header)
    if cfg.job in ("servo", "scene"):
        from framework.navigate import run_navigation

        return run_navigation(cfg, registry, output_dir, header)
    if cfg.job == "cost_study":
        from framework.study import run_cost_study  # scipy.stats: only for the study

        return run_cost_study(cfg, registry, output_dir)
    if cfg.job == "edge_study":
        from framework.edge_study import run_edge_study

        return run_edge_study(cfg, registry, output_dir)
    raise ConfigError(f"job: '{cfg.job}'; allowed: servo, scene, cost_study, edge_study")


def unwritable(output_dir: Path, exc: OSError) -> str:
    """The error line of a run directory that stopped taking files (a full disk)."""
    where = exc.filename or output_dir
    return (
        f"hydra.run.dir: cannot write {where} ({exc.strerror}); allowed: a writable "
        "directory with room for the run"
    )


def _write_failed(output_dir: Path, failed: dict[str, Any]) -> None:
    """``result.json`` of a run that failed, if the directory still takes it (the run's
    ``running`` marker stays otherwise)."""
    try:
        atomic_write_json(output_dir / "result.json", failed)
    except OSError as exc:
        log.warning("cannot write %s (%s)", output_dir / "result.json", exc.strerror)


def failed_result(header: dict, status: str, reason: str, started: float) -> dict[str, Any]:
    """The ``result.json`` of a run that ended (``status``, ``reason``) before servoing, or
    while it did: the result's fields, empty, after the run's ``header``."""
    return {
        **header,
        "status": status,
        "reason": reason,
        "iterations": 0,
        "view_sequence": [],
        "final_error": None,
        "timing_ms": {},
        "timing_mean_ms": {},
        "matches": {"min": 0, "median": 0.0, "final": 0},
        "wall_time_s": time.time() - started,
    }


def _report_interrupted_sweep(
    sweep_dir: Path, hydra_cfg: Any, job: int | None = None, out: Path | None = None
) -> None:
    """The report of a sweep stopped by an interrupt (Hydra's end-of-sweep callback does not
    run then), in one line; with ``job`` (and its directory ``out``), the job it stopped in
    (the basic launcher runs one at a time)."""
    from framework.report import build_report

    plots = bool(OmegaConf.select(hydra_cfg, "callbacks.sweep_report.plots", default=False))
    where = "sweep interrupted"
    if job is not None and out is not None:
        where += f" in job {job} (partial result in {out / 'result.json'})"
    try:
        report = build_report(sweep_dir, plots=plots)
        print(f"{where}; summary in {report.sweep_dir / 'summary.md'}", file=sys.stderr)
    except (UserError, OSError) as exc:
        print(f"{where}; no report ({exc})", file=sys.stderr)


def _log_to_file(message: str) -> None:
    """An ERROR record to the run's log file only (Hydra's file handler), not the console."""
    record = log.makeRecord(log.name, logging.ERROR, __file__, 0, message, None, None)
    for handler in logging.getLogger().handlers:
        if isinstance(handler, logging.FileHandler):
            handler.handle(record)


def hydra_main() -> None:
    """``python -m framework run [overrides]``: compose the config with Hydra and run."""
    from framework.overrides import check_arguments, replaced_run_dir

    args = sys.argv[1:]
    problem = check_arguments(CONF_DIR, args)
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        sys.exit(2)
    replaced = replaced_run_dir(args)
    if replaced is not None and set_aside(replaced):
        try:
            _hydra_run()
        finally:  # also on exit 2 (refused) or an interrupt
            settle(replaced)
        return
    _hydra_run()


def _hydra_run() -> None:
    """Hydra's application: compose, then :func:`execute` each job."""
    import hydra
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    @hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
    def _task(cfg: DictConfig) -> None:
        hc = HydraConfig.get()
        out = Path(hc.runtime.output_dir)
        sweep = hc.mode == RunMode.MULTIRUN
        try:
            with interrupts_on_termination():
                # as given: an override's ${...} is the config's to resolve (and to refuse)
                given = OmegaConf.to_container(hc.overrides.task, resolve=False)
                result = execute(cfg, out, given)
        except UserError as exc:
            if sweep:  # this job's result.json says so; the other jobs go on
                print(f"error: job {hc.job.num}: {exc}", file=sys.stderr)
                return
            print(f"error: {exc}", file=sys.stderr)
            sys.exit(2)
        except Exception as exc:
            # A bug (of the framework or a plugin), not a user mistake: its traceback goes to
            # the job's run.log, for whoever fixes it; the console has one line, a sweep goes on.
            _log_to_file(f"job failed with a bug; its result.json has status error\n"
                         f"{traceback.format_exc()}")  # fmt: skip
            what = f"{type(exc).__name__}: {exc}".splitlines()[0][:200]
            if sweep:
                print(f"error: job {hc.job.num} failed ({what}); see {out}", file=sys.stderr)
                return
            print(f"error: the run failed with a bug ({what}); traceback in "
                  f"{out / 'run.log'}", file=sys.stderr)  # fmt: skip
            sys.exit(1)
        except KeyboardInterrupt as exc:
            ignore_further()
            from framework.sweep_interrupt import in_worker, mark_interrupted, park

            if isinstance(exc.__cause__, Exception):  # came out as a library's error: no bug
                mark_interrupted(out / "result.json", "interrupted")
            if sweep and in_worker():  # its launcher stops the other jobs and reports, once
                park(out / "result.json")
            if sweep:  # the sweep stops here, with the report of the jobs that ran: one line
                _report_interrupted_sweep(Path(str(hc.sweep.dir)), hc, hc.job.num, out)
            else:
                print(f"interrupted; partial result in {out / 'result.json'}", file=sys.stderr)
            sys.exit(130)
        log.info("result: %s", json.dumps(result))
        if result["status"] == "completed":
            print(f"completed: {result['reason']}; {out}")
            return
        err = result["final_error"]
        print(
            f"{result['status']}: {result['iterations']} iterations, "
            f"final error {err['translation_m']:.4f} m / {err['rotation_deg']:.2f} deg, "
            f"views {' -> '.join(result['view_sequence'])}; {out}"
        )

    _task()

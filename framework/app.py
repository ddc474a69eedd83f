"""One run, from a composed config to ``result.json``: the Hydra application behind
``python -m framework run``.

Everything a config names is checked before anything runs (schemas, plugin names and their
settings, the task's view ids); only then is the scene built, the reference views taught
(cached) and the loop started. ``result.json`` is written atomically at the end, and also when
the run fails, so a sweep always has one per job.
"""

from __future__ import annotations

import json
import logging
import sys
import time
import traceback
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from framework.cache import UNWRITABLE, Cache, atomic_write, atomic_write_json
from framework.errors import ConfigError, UnreachableGoal, UserError
from framework.geometry import random_perturbation
from framework.graph import ViewGraph
from framework.perturbation import run_seed
from framework.planning import build_estimator, build_graph, check_reachable
from framework.registry import Registry, load_registry
from framework.rig import Rig
from framework.runner import RunInfo, Servo
from framework.scene import write_diagnostics
from framework.schema import Config, validate
from framework.signals import ignore_further, interrupts_on_termination
from framework.strategy import Navigation
from framework.tasks import random_pair
from framework.teach_in import teach
from framework.trace import Tracer
from framework.training import Training, ceiling_settings
from framework.types import Features, GridView

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"
log = logging.getLogger(__name__)


def _resolve(name: str, grid: dict[str, GridView], named: dict[str, np.ndarray], what: str):
    if name in grid:
        return grid[name].pose
    if name in named:
        return named[name]
    examples = ", ".join(dict.fromkeys(list(named)[:4] + list(grid)[:3]))  # each name once
    raise ConfigError(
        f"{what}: '{name}' is neither a reference-view id nor a named pose of this scene "
        f"(e.g. {examples}; see views.json of a run for all ids)"
    )


def execute(
    raw: DictConfig | dict,
    output_dir: Path,
    overrides: list[str] | None = None,
    registry: Registry | None = None,
) -> dict[str, Any]:
    """Run one task and write ``result.json``, ``views.json`` and ``run.rrd`` to
    ``output_dir``. Returns the result."""
    output_dir = Path(output_dir)
    started = time.time()
    header: dict[str, Any] = {"overrides": list(overrides or [])}
    _mark_running(output_dir, header, started)
    if raw is not None and isinstance(raw, DictConfig | dict):
        cache_dir = Path(str(raw.get("cache_dir", "runs/cache")))
        if cache_dir.exists() and not cache_dir.is_dir():
            raise UserError(f"cache_dir: '{cache_dir}' is a file; allowed: a directory")
    try:
        cfg = validate(raw)
        header.update(seed=cfg.seed, experiment=cfg.experiment)
        registry = registry or load_registry(cfg.plugins)
        _check_plugin_groups(cfg, registry, header)
        result = _job(cfg, registry, output_dir, header)
    except UserError as exc:
        failed = _failed(header, "error", str(exc), started)
        if isinstance(exc, UnreachableGoal):  # sweeps count a task no chain reaches apart
            failed["goal_connected"] = exc.connected
        atomic_write_json(output_dir / "result.json", failed)
        raise
    except KeyboardInterrupt:
        atomic_write_json(
            output_dir / "result.json", _failed(header, "interrupted", "interrupted", started)
        )
        raise
    except OSError as exc:
        if exc.errno not in UNWRITABLE:
            _write_failed(output_dir, _failed(header, "error", f"OSError: {exc}", started))
            raise
        _write_failed(output_dir, _failed(header, "error", unwritable(output_dir, exc), started))
        raise UserError(unwritable(output_dir, exc)) from None
    except Exception as exc:
        msg = f"{type(exc).__name__}: {exc}"
        _write_failed(output_dir, _failed(header, "error", msg, started))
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
        marker = _failed(header, "running", "running", started)
        atomic_write_json(output_dir / "result.json", marker)
        for stale in ("trace.json", "views.json", "views.png", "run.rrd"):
            (output_dir / stale).unlink(missing_ok=True)
    except OSError as exc:
        raise UserError(
            f"hydra.run.dir: cannot write the run directory {output_dir} ({exc.strerror}: "
            f"{exc.filename}); allowed: a writable directory"
        ) from None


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
    """The job ``cfg.job`` names: its result."""
    if cfg.job in ("servo", "scene"):
        return _run(cfg, registry, output_dir, header)
    if cfg.job == "cost_study":
        return _study(cfg, registry, output_dir)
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


def _failed(header: dict, status: str, reason: str, started: float) -> dict[str, Any]:
    return {
        **header,
        "status": status,
        "reason": reason,
        "iterations": 0,
        "view_sequence": [],
        "final_error": None,
        "timing_ms": {},
        "matches": {"min": 0, "median": 0.0, "final": 0},
        "wall_time_s": time.time() - started,
    }


def _run(cfg: Config, registry: Registry, output_dir: Path, header: dict) -> dict[str, Any]:
    """``job=servo`` (and ``job=scene``, which stops after the view graph): teach-in, the
    estimator and the graph, then the navigation run."""
    started = time.time()
    cache = Cache(cfg.cache_dir)
    strategy = registry.create("strategy", cfg.strategy)
    with Rig.build(cfg, registry) as rig:
        sim = rig.sim
        grid = {gv.id: gv for gv in sim.reference_grid()}
        start_pose = _task_poses(cfg, sim, grid, header)
        needed = (
            list(grid) if cfg.job == "scene" else strategy.views_needed(cfg.task.goal, list(grid))
        )
        views = teach(rig, [grid[v] for v in needed], cache, cfg.workers)
        if not np.all(np.isfinite(views[cfg.task.goal].interaction)):
            raise ConfigError(f"task.goal: view '{cfg.task.goal}' has too few features to servo to")
        log.info("teach-in: %d views ready after %.1f s", len(views), time.time() - started)
        graph, estimator = None, None
        if strategy.needs_graph or cfg.job == "scene":
            graph, estimator = _plan(cfg, registry, rig, views, cache, started)
        # before the reachability check: a scene whose goal is out of reach is what they show
        write_diagnostics(output_dir, views, graph, cfg.graph.min_shared)
        if cfg.job == "scene":
            return _scene_result(views, graph)
        if graph is not None:
            sim.set_pose(start_pose)
            start_features = rig.extractor.detect(sim.render())
            check_reachable(
                graph, start_features, rig, views, cfg.criteria.n_min, cfg.graph.min_shared
            )
        info = RunInfo(
            output_dir,
            OmegaConf.to_container(OmegaConf.structured(cfg)),
            sim,
            views,
            start_pose,
            cfg.task.goal,
            graph=graph,
        )
        nav = Navigation(
            views,
            cfg.task.goal,
            Features.empty(),
            lambda features, vid: rig.matcher.match(views[vid].features, features),
            sim.intrinsics,
            cfg.criteria,
            graph,
            estimator,
            sim.save_state,
            rig.max_points,
            min_success=cfg.navigation.min_success,
        )
        servo = Servo(
            rig.live or rig.loop,
            strategy,
            rig.stop,
            hook=registry.pm.hook,
            navigation=cfg.navigation,
            seed=run_seed(cfg.seed, cfg.task.pair),
        )
        result, tracer = _servo(cfg, registry, servo, info, nav, header)
    result["switches"] = tracer.switches
    result["path_length_m"] = tracer.path_length()
    _write_trace(output_dir / "trace.json", tracer.trace)
    result["start"] = cfg.task.start or f"{cfg.task.goal} perturbed (seed {cfg.seed})"
    result["goal"] = cfg.task.goal
    return result


def _task_poses(cfg: Config, sim, grid: dict[str, GridView], header: dict) -> np.ndarray:
    """The start pose of the task (``cfg.task``: a random pair of views, named poses, or the
    goal perturbed by the seed); the goal joins ``grid`` when it is a named pose."""
    named = sim.named_poses()
    if cfg.task.pairs:  # a random pair of distinct views replaces task.start / task.goal
        cfg.task.start, cfg.task.goal = random_pair(
            list(grid), cfg.task.pairs, cfg.task.pair, cfg.task.pair_seed
        )
        # in result.json also when the run fails (e.g. a goal the graph cannot reach)
        header.update(start=cfg.task.start, goal=cfg.task.goal, pair=cfg.task.pair)
    goal_pose = _resolve(cfg.task.goal, grid, named, "task.goal")
    if cfg.task.goal not in grid:
        grid[cfg.task.goal] = GridView(cfg.task.goal, goal_pose)
    if cfg.task.start:
        return _resolve(cfg.task.start, grid, named, "task.start")
    rng = np.random.default_rng(cfg.seed)
    wd = sim.working_distance
    return goal_pose @ random_perturbation(
        rng, cfg.task.perturb_translation * wd, cfg.task.perturb_rotation_deg
    )


def _plan(cfg: Config, registry: Registry, rig: Rig, views, cache: Cache, started: float):
    """The estimator and the view graph towards the goal (section III-C.1)."""
    estimator = build_estimator(cfg, registry, rig, views, cache)
    log.info("estimator %s ready after %.1f s", cfg.estimator["name"], time.time() - started)
    graph = build_graph(cfg, rig, views, estimator, cfg.task.goal, cache)
    log.info(
        "view graph: %d edges, %d of %d views reach the goal; after %.1f s",
        graph.n_edges(),
        len(graph.cost_to_go),
        len(graph.ids),
        time.time() - started,
    )
    return graph, estimator


def _servo(
    cfg: Config, registry: Registry, servo: Servo, info: RunInfo, nav: Navigation, header: dict
) -> tuple[dict[str, Any], Tracer]:
    """The navigation run with its tracer and (``recording.enabled``) its Rerun recorder
    listening; the recording is complete also when the loop raised."""
    pm = registry.pm
    tracer = Tracer()
    pm.register(tracer)
    recorder = _recorder(cfg, info, header)
    if recorder is not None:
        pm.register(recorder)
    try:
        return servo.run(info, nav), tracer
    finally:
        pm.unregister(tracer)
        if recorder is not None:
            pm.unregister(recorder)
            recorder.close()


def _recorder(cfg: Config, info: RunInfo, header: dict):
    """The run's Rerun recorder (``run.rrd``), or None without ``recording.enabled``."""
    if not cfg.recording.enabled:
        return None
    from framework.recording import RerunRecorder, recording_id_for

    overrides, output_dir = header["overrides"], info.output_dir
    recorder = RerunRecorder(
        output_dir / "run.rrd",
        cfg.recording,
        recording_id=recording_id_for(output_dir, info.config),
        properties={
            "overrides": " ".join(overrides) or "(none)",
            **{k: str(header[k]) for k in ("simulator", "extractor", "controller", "strategy")},
        },
        overrides=overrides,
        name=" ".join([output_dir.name, *overrides]),
    )
    header["recording_id"] = recorder.recording_id  # in result.json, also on failure
    return recorder


def _scene_result(views: dict, graph: ViewGraph) -> dict[str, Any]:
    """job=scene: the diagnostics are written; the result says what they show."""
    poor = sorted(views.values(), key=lambda v: len(v.features))[:3]
    return {
        "status": "completed",
        "reason": (
            f"{len(views)} views, {graph.n_edges()} edges, {len(graph.cost_to_go)} views reach "
            f"the goal; fewest features: "
            + ", ".join(f"{v.id} ({len(v.features)})" for v in poor)
            + "; views.json, views.png"
        ),
        "views": len(views),
        "edges": graph.n_edges(),
        "reach_goal": len(graph.cost_to_go),
    }


def _study(cfg: Config, registry: Registry, output_dir: Path) -> dict[str, Any]:
    from framework.study import check_models, run_study  # scipy.stats: only for the study

    cache = Cache(cfg.cache_dir)
    check_models(cfg.study.models, registry)
    if not 0.0 < cfg.training.test_fraction < 1.0:
        raise ConfigError(
            f"training.test_fraction: {cfg.training.test_fraction:g}; the study needs held-out "
            "runs (allowed: between 0 and 1)"
        )
    if cfg.study.folds == 1 or cfg.study.folds < 0:
        raise ConfigError(f"study.folds: {cfg.study.folds}; allowed: 0 (none) or 2 and more")
    ceiling_probes = ceiling_settings(cfg)  # a bad setting fails before any run is collected
    with Rig.build(cfg, registry) as rig:
        training = Training(cfg, rig, cache)
        data = training.data
        folds = None
        if cfg.study.folds:
            try:
                folds = data.cross_validation(
                    cfg.study.folds, cfg.training.validation_fraction, cfg.training.seed
                )
            except ValueError as exc:
                raise ConfigError(f"study.folds: {exc}") from None
        # after the checks: the replays take minutes
        ceiling = training.ceiling(ceiling_probes)
    report = run_study(
        registry,
        cfg.study.models,
        cfg.estimator,
        data,
        output_dir,
        {"cache": cache},
        folds,
        ceiling,
    )
    _print_report(report)
    return {
        "status": "completed",
        "reason": f"{len(report['table2'])} models evaluated on {report['runs']['test']} test runs",
        "report": "estimator_report.json",
        "table2": report["table2"],
    }


def _print_report(report: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    t1 = Table(title="Table I: Pearson r with the time to convergence")
    for name in report["table1"]:
        t1.add_column(name)
    t1.add_row(*(f"{r:.2f}" for r in report["table1"].values()))
    t2 = Table(title="Table II: estimators on held-out runs (costs normalised / in iterations)")
    cols = ("model", "inputs", "rmse_train", "rmse_test", "r_test", "rmse_test_iterations")
    cv = ("r_cv", "r_cv_folds") if report.get("folds") else ()
    for col in (*cols, *cv, "success_accuracy", "success_auc"):
        t2.add_column(col)
    for row in report["table2"]:
        folds = (
            (f"{row['r_cv']:.3f}", " ".join(f"{r:.2f}" for r in row["r_cv_folds"])) if cv else ()
        )
        t2.add_row(
            row["model"],
            row["inputs"],
            f"{row['rmse_train']:.4f}",
            f"{row['rmse_test']:.4f}",
            f"{row['r_test']:.3f}",
            f"{row['rmse_test_iterations']:.2f}",
            *folds,
            f"{row['success_accuracy']:.3f}",
            f"{row['success_auc']:.3f}",
        )
    console = Console(width=max(Console().width, 140))
    console.print(t1)
    console.print(t2)
    ceiling = report.get("ceiling")
    if ceiling and ceiling["r"] is None:
        console.print(
            f"label-noise ceiling of r: not measured ({ceiling['failed_probes']} of "
            f"{ceiling['probes']} replays did not converge, or the labels do not vary)"
        )
    elif ceiling:
        console.print(
            f"label-noise ceiling of r: {ceiling['r']:.3f} "
            f"(noise {ceiling['noise_std_iterations']:.1f}"
            f" iterations against a label spread of {ceiling['label_std_iterations']:.1f}; "
            f"{ceiling['probes']} replays of {ceiling['runs']} runs, "
            f"{ceiling['failed_probes']} did not converge)"
        )


def _write_trace(path: Path, trace: dict) -> None:
    """``trace.json`` (see :mod:`framework.trace`), compact: one line, written atomically."""
    atomic_write(path, lambda tmp: tmp.write_text(json.dumps(trace, separators=(",", ":"))))


def _report_interrupted_sweep(sweep_dir: Path, hydra_cfg: Any) -> None:
    """The report of a sweep stopped by an interrupt (Hydra's end-of-sweep callback does not
    run then)."""
    from framework.report import build_report

    plots = bool(OmegaConf.select(hydra_cfg, "callbacks.sweep_report.plots", default=False))
    try:
        report = build_report(sweep_dir, plots=plots)
        print(f"sweep interrupted; summary in {report.sweep_dir / 'summary.md'}", file=sys.stderr)
    except (UserError, OSError) as exc:
        print(f"sweep interrupted; no report ({exc})", file=sys.stderr)


def _log_to_file(message: str) -> None:
    """An ERROR record to the run's log file only (Hydra's file handler), not the console."""
    record = log.makeRecord(log.name, logging.ERROR, __file__, 0, message, None, None)
    for handler in logging.getLogger().handlers:
        if isinstance(handler, logging.FileHandler):
            handler.handle(record)


def hydra_main() -> None:
    """``python -m framework run [overrides]``: compose the config with Hydra and run."""
    from framework.overrides import check_dirs, check_groups, check_keys

    args = sys.argv[1:]
    problem = check_groups(CONF_DIR, args) or check_dirs(args) or check_keys(CONF_DIR, args)
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        sys.exit(2)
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
                result = execute(cfg, out, list(hc.overrides.task))
        except UserError as exc:
            print(f"error: {exc}", file=sys.stderr)
            if sweep:  # this job's result.json says so; the other jobs go on
                return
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
        except KeyboardInterrupt:
            ignore_further()
            print(f"interrupted; partial result in {out / 'result.json'}", file=sys.stderr)
            if sweep:  # the sweep stops here, with the report of the jobs that ran
                _report_interrupted_sweep(Path(str(hc.sweep.dir)), hc)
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

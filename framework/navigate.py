"""``job=servo`` (and ``job=scene``): a navigation task from a composed config to its result.

Teach-in of the views the strategy needs, the estimator and the view graph (when the strategy
navigates one), the scene's diagnostics (``views.json``, ``views.png``), the reachability
check, then the run (:class:`framework.runner.Servo`) with its tracer (``trace.json``) and, if
enabled, its Rerun recorder (``run.rrd``). :func:`framework.app.execute` writes the result.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import OmegaConf

from framework.cache import Cache, atomic_write
from framework.errors import ConfigError
from framework.geometry import random_perturbation
from framework.graph import ViewGraph
from framework.perturbation import run_seed
from framework.planning import build_graph, check_reachable, costing
from framework.registry import Registry
from framework.rig import Rig
from framework.runner import RunInfo, Servo
from framework.scene import write_diagnostics
from framework.schema import Config
from framework.strategy import Navigation
from framework.tasks import random_pair
from framework.teach_in import teach
from framework.trace import Tracer
from framework.types import GridView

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


def run_navigation(
    cfg: Config, registry: Registry, output_dir: Path, header: dict
) -> dict[str, Any]:
    """``job=servo`` (and ``job=scene``, which stops after the view graph): teach-in, the
    estimator and the graph, then the navigation run."""
    started = time.time()
    cache = Cache(cfg.cache_dir)
    strategy = registry.create("strategy", cfg.strategy)
    with Rig.build(cfg, registry) as rig:
        sim = rig.sim
        setup = {"teach_in": 0.0, "training": 0.0, "graph": 0.0}  # wall seconds of each
        t = time.time()
        views, start_pose = task_views(cfg, strategy, rig, cache, header)
        setup["teach_in"] = time.time() - t
        log.info("teach-in: %d views ready after %.1f s", len(views), time.time() - started)
        graph, estimator, rule = None, None, None
        if strategy.needs_graph or cfg.job == "scene":
            graph, estimator, rule = _costed_graph(cfg, registry, rig, views, cache, started, setup)
        # before the reachability check: a scene whose goal is out of reach is what they show
        write_diagnostics(output_dir, views, graph, cfg.graph.min_shared)
        if cfg.job == "scene":
            return {**_scene_result(views, graph), "setup_s": setup}
        servo = Servo(
            rig.live or rig.loop,
            strategy,
            rig.stop,
            hook=registry.pm.hook,
            navigation=cfg.navigation,
            seed=run_seed(cfg.seed, cfg.task.pair),
        )
        start_features = servo.start(start_pose)  # the camera's first image, as it sees it
        if graph is not None:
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
            start_features,
            lambda features, vid: rig.matcher.match(views[vid].features, features),
            sim.intrinsics,
            cfg.criteria,
            graph,
            estimator,
            sim.save_state,
            rig.max_points,
            min_success=cfg.navigation.min_success,
            most=cfg.navigation.candidates,
            transition=rule,
        )
        result, tracer = _servo(cfg, registry, servo, info, nav, header)
    result["switches"] = tracer.switches
    result["path_length_m"] = tracer.path_length()
    _write_trace(output_dir / "trace.json", tracer.trace)
    result["start"] = cfg.task.start or f"{cfg.task.goal} perturbed (seed {cfg.seed})"
    result["goal"] = cfg.task.goal
    result["setup_s"] = setup
    return result


def task_views(cfg: Config, strategy, rig: Rig, cache: Cache, header: dict):
    """The taught reference views the task's strategy needs (every view for ``job=scene``) and
    the task's start pose; the task's start and goal into ``header``."""
    grid = {gv.id: gv for gv in rig.sim.reference_grid()}
    start_pose = _task_poses(cfg, rig.sim, grid, header)
    needed = list(grid) if cfg.job == "scene" else strategy.views_needed(cfg.task.goal, list(grid))
    views = teach(rig, [grid[v] for v in needed], cache, cfg.workers)
    if not np.all(np.isfinite(views[cfg.task.goal].interaction)):
        raise ConfigError(f"task.goal: view '{cfg.task.goal}' has too few features to servo to")
    return views, start_pose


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


def _costed_graph(
    cfg: Config, registry: Registry, rig: Rig, views, cache: Cache, started: float, setup: dict
):
    """The estimator, the convergence rule its costs count to and the view graph towards the
    goal (section III-C.1); their wall seconds into ``setup`` (``training``: the estimator's,
    its training runs included)."""
    t = time.time()
    estimator, rule = costing(cfg, registry, rig, views, cache)
    setup["training"] = time.time() - t
    log.info("estimator %s ready after %.1f s", cfg.estimator["name"], time.time() - started)
    t = time.time()
    graph = build_graph(cfg, rig, views, estimator, cfg.task.goal, cache)
    setup["graph"] = time.time() - t
    log.info(
        "view graph: %d edges, %d of %d views reach the goal; after %.1f s",
        graph.n_edges(),
        len(graph.cost_to_go),
        len(graph.ids),
        time.time() - started,
    )
    return graph, estimator, rule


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
    except Exception as exc:  # a bug: keep what the run did for its result.json and a look
        views = tracer.trace["view"]
        exc.partial_result = {  # read by framework.app when it writes the failed result
            "iterations": int(tracer.trace["iteration"][-1]) if views else 0,
            "view_sequence": [v for k, v in enumerate(views) if k == 0 or v != views[k - 1]],
            "switches": tracer.switches,
            "path_length_m": tracer.path_length(),
        }
        try:
            _write_trace(info.output_dir / "trace.json", tracer.trace)
        except OSError as failed:
            log.warning("cannot write the trace of the failed run (%s)", failed)
        raise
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


def _write_trace(path: Path, trace: dict) -> None:
    """``trace.json`` (see :mod:`framework.trace`), compact: one line, written atomically."""
    atomic_write(path, lambda tmp: tmp.write_text(json.dumps(trace, separators=(",", ":"))))

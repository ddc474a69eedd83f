"""Figures of a sweep, like the paper's and beyond (matplotlib, no pyplot: Agg canvases only).

* ``routes.png`` (Fig. 5 and 8): the reference-view grid and each job's camera path and
  servoed views, one panel per task.
* ``error.png`` (Fig. 6 and 9): task-space error (translation, rotation) against iteration,
  switches marked.
* ``matches.png``: the match count along the route, switches marked.
* ``statistics.png`` (sweeps over several tasks): success rate and mean iterations per method
  with their 95% intervals.

Scene-agnostic: the views come from each job's ``views.json``, the camera path from its
``trace.json``. Positions are drawn as spherical angles about the point the reference views
look at (the least-squares meeting point of their optical axes): azimuth about the world z
axis and elevation, which for the globe are longitude and latitude.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from framework.cache import atomic_write
from framework.summary import Job, MethodStats

MAX_PANELS = 20
#: views.png names this many of the feature-poorest views
LABELLED = 6
COLUMNS = 5


def load_json(path: Path) -> Any:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


def job_views(job: Job) -> dict[str, np.ndarray]:
    """The job's reference view poses by id (``views.json``; entries that are no view with a
    4x4 pose are left out)."""
    data = load_json(job.path / "views.json")
    views = data.get("views") if isinstance(data, dict) else None
    out = {}
    for v in views if isinstance(views, list) else []:
        try:
            out[str(v["id"])] = np.asarray(v["pose"], float).reshape(4, 4)
        except (KeyError, TypeError, ValueError, IndexError):
            continue
    return out


def _trace(data: Any) -> tuple[dict[str, list] | None, str]:
    """A trace.json's content as the figures read it, or None and what is wrong with it."""
    from framework.trace import TRACE_KEYS

    if not isinstance(data, dict):
        return None, "not a JSON object"
    missing = [k for k in TRACE_KEYS if not isinstance(data.get(k), list)]
    if missing:
        return None, f"no list '{missing[0]}' (a trace has {', '.join(TRACE_KEYS)})"
    n = len(data["iteration"])
    if n == 0:  # a run that ended before its first cycle: nothing to draw, nothing wrong
        return None, ""
    if any(len(data[k]) != n for k in TRACE_KEYS):
        return None, "lists of different lengths"
    try:
        for k in ("iteration", "translation_m", "rotation_deg", "matches"):
            np.asarray(data[k], float)
        if np.asarray(data["position"], float).shape != (n, 3):
            raise ValueError("positions are no (x, y, z)")
    except (TypeError, ValueError) as exc:
        return None, f"not numbers ({exc})"
    return data, ""


def trace_problem(job: Job) -> str | None:
    """Why the job's trace.json, when it has one, cannot be drawn (None: it can, or it has
    none)."""
    path = job.path / "trace.json"
    if not path.exists():
        return None
    data = load_json(path)
    if data is None:
        return f"{path}: unreadable; the job is left out of the figures"
    problem = _trace(data)[1]
    return f"{path}: {problem}; the job is left out of the figures" if problem else None


def job_trace(job: Job) -> dict[str, list] | None:
    return _trace(load_json(job.path / "trace.json"))[0]


def scene_centre(poses: Sequence[np.ndarray]) -> np.ndarray:
    """The point nearest to every optical axis (least squares); the origin if the axes do not
    pin one down (fewer than two directions)."""
    a, b = np.zeros((3, 3)), np.zeros(3)
    for pose in poses:
        d = pose[:3, 2] / np.linalg.norm(pose[:3, 2])
        m = np.eye(3) - np.outer(d, d)
        a += m
        b += m @ pose[:3, 3]
    if len(poses) < 2 or np.linalg.cond(a) > 1e6:
        return np.zeros(3)
    return np.linalg.solve(a, b)


def angles(points: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """(n, 3) positions -> (n, 2) azimuth, elevation in degrees about ``centre``."""
    v = np.atleast_2d(np.asarray(points, float)) - centre
    r = np.maximum(np.linalg.norm(v, axis=1), 1e-12)
    return np.column_stack(
        (
            np.degrees(np.arctan2(v[:, 1], v[:, 0])),
            np.degrees(np.arcsin(np.clip(v[:, 2] / r, -1, 1))),
        )
    )


def _unwrapped_line(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Break the line where the azimuth wraps around +-180 degrees."""
    if len(xy) < 2:
        return xy[:, 0], xy[:, 1]
    jumps = np.where(np.abs(np.diff(xy[:, 0])) > 180.0)[0] + 1
    x = np.insert(xy[:, 0].astype(float), jumps, np.nan)
    y = np.insert(xy[:, 1].astype(float), jumps, np.nan)
    return x, y


def _grid(n: int, width: float = 3.6, height: float = 3.0, rows_per: int = 1, **subplot_kw):
    cols = min(n, COLUMNS)
    rows = math.ceil(n / cols)
    fig = Figure(figsize=(width * cols, height * rows * rows_per + 0.6), layout="constrained")
    axes = fig.subplots(rows * rows_per, cols, squeeze=False, subplot_kw=subplot_kw or None)
    return fig, axes, cols


def _save(fig: Figure, path: Path) -> None:
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))


def _tasks(jobs: Sequence[Job]) -> list[tuple[tuple, list[Job]]]:
    tasks: dict[tuple, list[Job]] = {}
    for j in jobs:
        tasks.setdefault(j.task, []).append(j)
    return list(tasks.items())[:MAX_PANELS]


def _task_title(task: tuple, jobs: Sequence[Job]) -> str:
    first = jobs[0].result
    start, goal = first.get("start"), first.get("goal")
    head = " ".join(task) if task else "task"
    if start and goal:
        return f"{head}\n{start} -> {goal}"
    return head


class Palette:
    """One colour per method, the same in every figure."""

    def __init__(self, labels: Sequence[str]):
        from matplotlib import colormaps

        cmap = colormaps["tab10"]
        self.colours = {label: cmap(i % 10) for i, label in enumerate(dict.fromkeys(labels))}

    def __call__(self, label: str):
        return self.colours[label]


def _switch_iterations(job: Job) -> list[int]:
    return [int(s["iteration"]) for s in job.result.get("switches") or []]


def _mark_switches(ax, trace: dict, key: str, switches: list[int], colour) -> None:
    its = np.asarray(trace["iteration"])
    vals = np.asarray(trace[key], float)
    for s in switches:
        i = int(np.searchsorted(its, s))
        if i < len(its):
            ax.plot(its[i], vals[i], marker="v", ms=7, color=colour, mec="black", mew=0.6, ls="")


def plot_routes(jobs: Sequence[Job], labels: dict[str, str], palette: Palette, path: Path) -> bool:
    views: dict[str, np.ndarray] = {}
    for j in jobs:
        views.update(job_views(j))
    if not views:
        return False
    centre = scene_centre(list(views.values()))
    ids = list(views)
    grid_xy = angles(np.array([views[v][:3, 3] for v in ids]), centre)
    # Views all around the scene: an equal-area world map (Hammer), on which the poles are
    # points, so paths over them stay continuous; a local grid: plain angles, zoomed in.
    world = np.ptp(grid_xy[:, 0]) > 270 or np.ptp(grid_xy[:, 1]) > 120
    # Cameras inside looking out (the semi-cylinder): azimuth grows to the left, so the grid
    # reads as the cameras see the wall (upper left is upper left).
    inside = np.mean([(p[:3, 3] - centre) @ p[:3, 2] for p in views.values()]) > 0
    unit = np.radians if world else np.asarray
    grid_xy = unit(grid_xy)
    where = dict(zip(ids, grid_xy, strict=True))
    tasks = _tasks(jobs)
    if world:
        fig, axes, cols = _grid(len(tasks), 4.6, 2.8, projection="hammer")
    else:
        fig, axes, cols = _grid(len(tasks), 4.4, 2.9)
    for k, (task, tjobs) in enumerate(tasks):
        ax = axes[k // cols][k % cols]
        ax.scatter(grid_xy[:, 0], grid_xy[:, 1], s=9, c="0.7", zorder=1)
        for j in tjobs:
            colour = palette(labels[j.name])
            trace = job_trace(j)
            if trace is not None:
                x, y = _unwrapped_line(angles(np.array(trace["position"]), centre))
                x, y = unit(x), unit(y)
                ax.plot(x, y, color=colour, lw=1.6, zorder=3, label=labels[j.name])
                ax.plot(x[0], y[0], marker="o", ms=6, color=colour, mec="black", zorder=4)
            seq = [where[v] for v in j.result.get("view_sequence") or [] if v in where]
            if seq:
                sx, sy = _unwrapped_line(np.degrees(seq) if world else np.array(seq))
                sx, sy = unit(sx), unit(sy)
                ax.plot(sx, sy, ls=":", lw=0.9, marker="s", ms=4, color=colour, zorder=2)
        goal = tjobs[0].result.get("goal")
        if goal in where:
            ax.plot(*where[goal], marker="*", ms=13, color="gold", mec="black", zorder=5)
        ax.set_title(_task_title(task, tjobs), fontsize=7, pad=14 if world else 6)
        if world:
            ax.grid(True, lw=0.3)
        else:
            ax.margins(0.08)
            if inside:
                ax.invert_xaxis()
        ax.tick_params(labelsize=6)
        if k % cols == 0:
            ax.set_ylabel("elevation (deg)", fontsize=8)
        ax.set_xlabel("azimuth (deg)", fontsize=8)
    _hide_unused(axes, len(tasks))
    _legend(fig, axes, "o start, * goal, squares: the views servoed to, in order")
    _save(fig, path)
    return True


def _hide_unused(axes, used: int, rows_per: int = 1) -> None:
    cols = len(axes[0])
    for k in range(used, len(axes) // rows_per * cols):
        for r in range(rows_per):
            axes[(k // cols) * rows_per + r][k % cols].set_visible(False)


def _legend(fig: Figure, axes, note: str = "") -> None:
    handles, names = {}, []
    for row in axes:
        for ax in row:
            for h, n in zip(*ax.get_legend_handles_labels(), strict=True):
                if n not in handles:
                    handles[n] = h
                    names.append(n)
    if handles:
        fig.legend(
            [handles[n] for n in names],
            names,
            loc="outside lower center",
            ncols=min(len(names), 4),
            fontsize=8,
            title=note or None,
            title_fontsize=7,
        )


def plot_errors(jobs: Sequence[Job], labels: dict[str, str], palette: Palette, path: Path) -> bool:
    tasks = [(t, js) for t, js in _tasks(jobs) if any(job_trace(j) for j in js)]
    if not tasks:
        return False
    fig, axes, cols = _grid(len(tasks), 3.8, 2.2, rows_per=2)
    for k, (task, tjobs) in enumerate(tasks):
        top = axes[(k // cols) * 2][k % cols]
        bottom = axes[(k // cols) * 2 + 1][k % cols]
        for j in tjobs:
            trace = job_trace(j)
            if trace is None:
                continue
            colour = palette(labels[j.name])
            for ax, key in ((top, "translation_m"), (bottom, "rotation_deg")):
                vals = np.maximum(np.asarray(trace[key], float), 1e-6)
                ax.plot(trace["iteration"], vals, color=colour, lw=1.3, label=labels[j.name])
                _mark_switches(ax, {**trace, key: vals}, key, _switch_iterations(j), colour)
        top.set_title(_task_title(task, tjobs), fontsize=7)
        top.set_yscale("log")
        bottom.set_yscale("log")
        top.set_ylabel("translation (m)", fontsize=8)
        bottom.set_ylabel("rotation (deg)", fontsize=8)
        bottom.set_xlabel("iteration", fontsize=8)
        for ax in (top, bottom):
            ax.tick_params(labelsize=7)
    _hide_unused(axes, len(tasks), rows_per=2)
    _legend(fig, axes, "task-space error to the goal; triangles: switches")
    _save(fig, path)
    return True


def plot_matches(jobs: Sequence[Job], labels: dict[str, str], palette: Palette, path: Path) -> bool:
    tasks = [(t, js) for t, js in _tasks(jobs) if any(job_trace(j) for j in js)]
    if not tasks:
        return False
    fig, axes, cols = _grid(len(tasks), 3.8, 2.6)
    for k, (task, tjobs) in enumerate(tasks):
        ax = axes[k // cols][k % cols]
        for j in tjobs:
            trace = job_trace(j)
            if trace is None:
                continue
            colour = palette(labels[j.name])
            ax.plot(
                trace["iteration"], trace["matches"], color=colour, lw=1.3, label=labels[j.name]
            )
            _mark_switches(ax, trace, "matches", _switch_iterations(j), colour)
        ax.set_title(_task_title(task, tjobs), fontsize=7)
        ax.set_xlabel("iteration", fontsize=8)
        ax.set_ylabel("matches", fontsize=8)
        ax.set_ylim(bottom=0)
        ax.tick_params(labelsize=7)
    _hide_unused(axes, len(tasks))
    _legend(fig, axes, "matches with the current reference view; triangles: switches")
    _save(fig, path)
    return True


def plot_statistics(methods: Sequence[MethodStats], palette: Palette, path: Path) -> bool:
    if not methods:
        return False
    fig = Figure(figsize=(max(6.0, 1.6 * len(methods) + 2), 3.4), layout="constrained")
    left, right = fig.subplots(1, 2)
    x = np.arange(len(methods))
    colours = [palette(m.label) for m in methods]

    def bars(ax, values, lows, highs, ylabel):
        v = np.asarray(values, float)
        err = np.array([v - np.asarray(lows, float), np.asarray(highs, float) - v])
        err = np.where(np.isfinite(err), err, 0.0)
        ax.bar(x, np.nan_to_num(v), color=colours, yerr=err, capsize=4)
        ax.set_xticks(x, [m.label for m in methods], rotation=20, ha="right", fontsize=7)
        ax.set_ylabel(ylabel, fontsize=8)
        ax.tick_params(labelsize=7)

    bars(
        left,
        [m.success.value for m in methods],
        [m.success.low for m in methods],
        [m.success.high for m in methods],
        "success rate (95% Wilson)",
    )
    left.set_ylim(0, 1.05)
    bars(
        right,
        [m.iterations.value for m in methods],
        [m.iterations.low for m in methods],
        [m.iterations.high for m in methods],
        "iterations, converged (mean, 95% t)",
    )
    right.set_ylim(bottom=0)
    _save(fig, path)
    return True


def _view_pairs(edges: list[dict], at: dict[str, np.ndarray]):
    """Per pair of views its better direction's estimated success and shared features, and
    the segments (azimuth, elevation) to draw with their colours' values and widths."""
    best: dict[tuple[str, str], tuple[float, int]] = {}
    for e in edges:
        key = tuple(sorted((e["from"], e["to"])))
        p = float(e["success"])
        if key not in best or p > best[key][0]:
            best[key] = (p, int(e["shared"]))
    segments, success, widths = [], [], []
    for (a, b), (p, shared) in best.items():
        if a not in at or b not in at:
            continue
        pa, pb = at[a].copy(), at[b].copy()
        # a view above a pole has no azimuth: its edges leave it straight up or down
        if abs(pa[1]) > 89.0:
            pa[0] = pb[0]
        if abs(pb[1]) > 89.0:
            pb[0] = pa[0]
        if abs(pb[0] - pa[0]) > 180.0:  # across the +-180 seam: the short way round
            pb[0] += -360.0 if pb[0] > pa[0] else 360.0
        segments.append([pa, pb])
        success.append(p)
        widths.append(0.4 + 0.6 * np.log1p(shared) / np.log1p(200))
    return best, segments, success, widths


def plot_views(data: dict[str, Any], path: Path) -> bool:
    """``views.png``: the reference views at their azimuth and elevation about the scene
    centre, coloured by feature count, and the view graph's candidate edges coloured by the
    estimated success of the better direction (``views.json``, :mod:`framework.scene`)."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize

    views = data.get("views") or []
    if not views:
        return False
    ids = [v["id"] for v in views]
    poses = [np.asarray(v["pose"], float).reshape(4, 4) for v in views]
    xy = angles(np.array([p[:3, 3] for p in poses]), scene_centre(poses))
    at = dict(zip(ids, xy, strict=True))
    best, segments, success, widths = _view_pairs(data.get("edges") or [], at)
    fig = Figure(figsize=(8.6, 5.0), layout="constrained")
    ax = fig.subplots()
    edge_map, view_map = colormaps["RdYlGn"], colormaps["viridis"]
    if segments:
        ax.add_collection(
            LineCollection(
                segments,
                colors=edge_map(np.clip(success, 0, 1)),
                linewidths=np.array(widths) * 2.0,
                alpha=0.7,
                zorder=1,
            )
        )
    counts = np.array([v["features"] for v in views], float)
    norm = Normalize(0, max(float(counts.max()), 1.0))
    ax.scatter(
        xy[:, 0],
        xy[:, 1],
        c=counts,
        cmap=view_map,
        norm=norm,
        s=70,
        zorder=2,
        edgecolors="black",
        linewidths=0.5,
    )
    # the goal named; the feature-poorest views' counts written (where a navigation is at risk)
    poorest = set(np.array(ids)[np.argsort(counts, kind="stable")[:LABELLED]])
    for vid, (x, y), n in zip(ids, xy, counts, strict=True):
        if vid == data.get("goal") or vid in poorest:
            text = f"goal {vid}" if vid == data.get("goal") else str(int(n))
            ax.annotate(
                text,
                (x, y),
                fontsize=6,
                ha="center",
                va="bottom",
                xytext=(0, 6),
                textcoords="offset points",
            )
    fig.colorbar(ScalarMappable(norm, view_map), ax=ax, label="features per view", pad=0.01)
    fig.colorbar(
        ScalarMappable(Normalize(0, 1), edge_map),
        ax=ax,
        pad=0.01,
        label=f"estimated success of an edge (>= {data.get('min_shared', '?')} shared)",
    )
    ax.set_xlabel("azimuth about the scene centre (deg)", fontsize=8)
    ax.set_ylabel("elevation (deg)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.set_title(
        f"{len(views)} reference views, {len(best)} view pairs sharing >= "
        f"{data.get('min_shared', '?')} features",
        fontsize=9,
    )
    ax.autoscale_view()
    if ax.get_xlim()[1] - ax.get_xlim()[0] > 360.0:
        ax.set_xlim(-190.0, 190.0)
    _save(fig, path)
    return True

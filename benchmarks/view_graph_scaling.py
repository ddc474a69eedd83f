"""How the view graph's matching grows with the number of reference views, for each way of
matching the pairs: one by one (:meth:`framework.matching.Matcher.match_both`, timed on
``--sample`` random pairs and extrapolated), every view against all others at once in this
process and in the run's worker processes (:meth:`~framework.matching.Matcher.match_many`,
``graph.index=all_pairs``), only the pairs the descriptor index votes for
(``graph.index=flann graph.shortlist=0``), all three verifying every pair with enough votes;
every pair voted on in the workers, RANSAC, f and c only for each view's ``graph.strongest``
partners of most votes; and the default (``graph.index=auto``): the same on grids of at most
:data:`framework.graph.INDEX_PAIRS` pairs, beyond them only each view's ``graph.shortlist``
partners of most index votes voted on, its queries in the workers, then the strongest verified.

For the globe of ``+experiment=sphere`` on grids of 30, 15 and 10 degrees (62, 266 and 614
views; taught first, from the cache, not timed) it builds the overlaps of the view graph
(:func:`framework.graph.overlaps`: the pairs matched, their shared features, f and c of every
edge) and prints per grid the views, the pairs, the directed edges, the seconds of each way,
whether the workers' graph is the one-process graph and how many edges flann misses; then the
growth exponent b of each way's seconds (seconds ~ views^b, least squares on log-log), all
measured in one run of this script. That is the matching alone; at the end a run of the
finest grid with a cold graph cache, pole to pole, gives ``setup_s.graph`` (result.json),
which adds costing the edges with the estimator and Dijkstra, and how the navigation ends.

    .venv/bin/python benchmarks/view_graph_scaling.py [--steps 30,15,10] [--sample 3000]
        [--cache-dir runs/cache]

Writes ``OUT/view_graph_scaling.csv`` (and ``.json``), OUT ``runs/results/view_graph_scaling``.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path
from unittest.mock import patch

import numpy as np
from hydra import compose, initialize_config_dir

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "runs" / "results" / "view_graph_scaling"
sys.path.insert(0, str(ROOT))

from benchmarks.arguments import argument_parser, at_least, child, directory, entry, numbers  # noqa: E402
from framework import graph  # noqa: E402
from framework.app import CONF_DIR  # noqa: E402
from framework.cache import Cache, atomic_write  # noqa: E402
from framework.graph import candidate_pairs, overlaps, resolve  # noqa: E402
from framework.rig import Rig  # noqa: E402
from framework.schema import validate  # noqa: E402
from framework.summary import csv_text  # noqa: E402
from framework.teach_in import teach  # noqa: E402
from framework.workers import parallel_map, resolve_workers  # noqa: E402


def taught(step: float, cache_dir: str):
    """The config, rig and taught views of the sphere experiment on a ``step``-degree grid."""
    overrides = [
        "+experiment=sphere",
        f"simulator.lat_step_deg={step:g}",
        f"simulator.lon_step_deg={step:g}",
        f"cache_dir={cache_dir}",
    ]
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        cfg = validate(compose("config", overrides=overrides))
    rig = Rig.build(cfg)
    views = teach(rig, list(rig.sim.reference_grid()), Cache(cfg.cache_dir), cfg.workers)
    return cfg, rig, views


def pair_by_pair(views, rig, min_shared: int, sample: int, seed: int = 0) -> float:
    """Seconds of matching all pairs one by one (:meth:`Matcher.match_both`), estimated from
    ``sample`` random pairs (the matching alone, without f and c)."""
    ids = list(views)
    i, j = np.triu_indices(len(ids), 1)
    chosen = np.random.default_rng(seed).choice(len(i), min(sample, len(i)), replace=False)
    t = time.perf_counter()
    for p in chosen:
        rig.matcher.match_both(views[ids[j[p]]].features, views[ids[i[p]]].features, min_shared)
    return (time.perf_counter() - t) * len(i) / len(chosen)


def measure(step: float, args) -> dict:
    """One grid: the pairs, edges and seconds of each way of matching."""
    cfg, rig, views = taught(step, args.cache_dir)
    n, g = len(views), cfg.graph
    settings = (rig.matcher, rig.sim.intrinsics, cfg.criteria, g.min_shared, rig.max_points)
    row: dict = {"step_deg": step, "views": n, "all_pairs": n * (n - 1) // 2}
    row["pair_by_pair_s"] = pair_by_pair(views, rig, g.min_shared, args.sample)
    t = time.perf_counter()
    every = overlaps(views, *settings, method="all_pairs", neighbours=g.neighbours)
    row["all_pairs_s"], row["all_pairs_edges"] = time.perf_counter() - t, len(every.edges)
    workers = resolve_workers(cfg.workers)

    def spread(fn, items):
        return parallel_map(cfg, fn, items, workers, "view graph", rig=rig)

    with patch.object(graph, "SPREAD_PAIRS", 0):  # spread even the smallest grid
        t = time.perf_counter()
        spread_out = overlaps(views, *settings, "all_pairs", g.neighbours, spread)
        row["workers"], row["all_pairs_workers_s"] = workers, time.perf_counter() - t
    row["workers_same"] = all(
        np.array_equal(getattr(every, k), getattr(spread_out, k)) for k in ("shared", "edges", "f")
    )
    t = time.perf_counter()  # the default: each view's strongest partners verified, in workers
    strong = overlaps(views, *settings, "all_pairs", g.neighbours, spread, g.strongest)
    row["strongest_s"], row["strongest_edges"] = time.perf_counter() - t, len(strong.edges)
    row["strongest"] = g.strongest
    t = time.perf_counter()  # the default: every pair or the index's shortlists, as auto says
    default = overlaps(views, *settings, "auto", g.neighbours, spread, g.strongest, g.shortlist)
    row["default_s"], row["default_edges"] = time.perf_counter() - t, len(default.edges)
    row["default_method"], row["shortlist"] = resolve("auto", n), g.shortlist
    row["index_pairs"] = graph.INDEX_PAIRS
    row["default_voted_pairs"] = len(
        candidate_pairs(views, rig.matcher.norm, "auto", g.min_shared, g.neighbours, g.shortlist)
    )
    row["default_common_edges"] = len(
        {(int(a), int(b)) for a, b in default.edges} & {(int(a), int(b)) for a, b in strong.edges}
    )
    t = time.perf_counter()
    pairs = candidate_pairs(views, rig.matcher.norm, "flann", g.min_shared, g.neighbours)
    row["index_s"], row["flann_pairs"] = time.perf_counter() - t, len(pairs)
    t = time.perf_counter()
    indexed = overlaps(views, *settings, method="flann", neighbours=g.neighbours)
    row["flann_s"], row["flann_edges"] = time.perf_counter() - t, len(indexed.edges)
    found = {(int(a), int(b)) for a, b in indexed.edges}
    row["flann_missed_edges"] = len({(int(a), int(b)) for a, b in every.edges} - found)
    rig.close()
    return row


def cold_graph_run(step: float, cache_dir: str) -> dict:
    """The result of ``+experiment=sphere`` (pole to pole) on a ``step``-degree grid whose
    view graph is not in the cache (its other artefacts are: a cache that links to them)."""
    with tempfile.TemporaryDirectory(prefix="cold-graph-") as tmp:
        cache = Path(tmp) / "cache"
        cache.mkdir()
        for part in Path(cache_dir).iterdir():
            if part.is_dir() and part.name != "graphs":
                (cache / part.name).symlink_to(part.resolve())
        command = [
            sys.executable, "-m", "framework", "run", "+experiment=sphere",
            f"simulator.lat_step_deg={step:g}", f"simulator.lon_step_deg={step:g}",
            "recording.enabled=false", f"cache_dir={cache}",
            f"hydra.run.dir={tmp}/run",
        ]  # fmt: skip
        proc = child(command, cwd=ROOT, capture_output=True, text=True)
        if proc.returncode != 0:
            raise SystemExit(f"error: {' '.join(command)} failed:\n{proc.stderr[-2000:]}")
        return json.loads((Path(tmp) / "run" / "result.json").read_text())


def exponent(views: list[int], seconds: list[float]) -> float:
    """b of seconds ~ views^b, least squares on log-log."""
    return float(np.polyfit(np.log(views), np.log(seconds), 1)[0])


def main() -> int:
    parser = argument_parser(__doc__.splitlines()[0])
    parser.add_argument(
        "--steps", type=numbers(1, 90), default="30,15,10", help="grid steps in degrees"
    )
    parser.add_argument("--sample", type=at_least(1), default=3000, help="pairs timed one by one")
    parser.add_argument("--cache-dir", type=directory, default=str(ROOT / "runs" / "cache"))
    parser.add_argument(
        "--out", type=directory, default=ROOT / "runs" / "results" / "view_graph_scaling"
    )
    args = parser.parse_args()
    rows = [measure(step, args) for step in args.steps]
    print(
        "views   pairs  edges | pair by pair s | all at once s | in workers s (n) | "
        "flann: pairs  s  missed edges | strongest: edges  s | default: voted, edges, common, s"
    )
    for r in rows:
        print(
            f"{r['views']:>5} {r['all_pairs']:>7} {r['all_pairs_edges']:>6} | "
            f"{r['pair_by_pair_s']:>14.1f} | {r['all_pairs_s']:>13.1f} | "
            f"{r['all_pairs_workers_s']:>8.1f} ({r['workers']})"
            f"{'' if r['workers_same'] else ' DIFFERENT'} | {r['flann_pairs']:>12} "
            f"{r['flann_s']:.1f} {r['flann_missed_edges']:>4} | "
            f"{r['strongest_edges']:>15} {r['strongest_s']:.1f} | {r['default_voted_pairs']} "
            f"{r['default_edges']} {r['default_common_edges']} {r['default_s']:.1f}"
        )
    views = [r["views"] for r in rows]
    methods = ("pair_by_pair", "all_pairs", "all_pairs_workers", "flann", "strongest", "default")
    growth = {m: exponent(views, [r[f"{m}_s"] for r in rows]) for m in methods}
    print(
        "\ngrowth exponent b (seconds ~ views^b): "
        + ", ".join(f"{m.replace('_', ' ')} {b:.2f}" for m, b in growth.items())
    )
    last = rows[-1]
    once, spread = (
        last["pair_by_pair_s"] / last["all_pairs_s"],
        last["all_pairs_s"] / last["all_pairs_workers_s"],
    )
    print(
        f"at {last['views']} views all at once is {once:.2f}x faster than pair by pair, "
        f"and {spread:.2f}x faster again in {last['workers']} workers"
    )
    run = cold_graph_run(args.steps[-1], args.cache_dir)
    print(
        f"pole to pole on that grid with a cold graph cache: setup_s.graph "
        f"{run['setup_s']['graph']:.1f}, {run['status']} in {run['iterations']} iterations "
        f"({len(run['recoveries'])} recoveries), loop_hz {run['loop_hz']:.1f}"
    )
    for r in rows:
        r.update({f"growth_{m}": round(b, 3) for m, b in growth.items()})
    last["run_setup_graph_s"] = round(run["setup_s"]["graph"], 2)
    last["run_status"], last["run_iterations"] = run["status"], run["iterations"]
    last["run_recoveries"], last["run_loop_hz"] = len(run["recoveries"]), round(run["loop_hz"], 1)
    args.out.mkdir(parents=True, exist_ok=True)
    columns = list(dict.fromkeys(k for r in rows for k in r))
    table = args.out / "view_graph_scaling.csv"
    atomic_write(table, lambda tmp: tmp.write_text(csv_text(rows, columns)))
    (args.out / "view_graph_scaling.json").write_text(json.dumps({"rows": rows}, indent=1))
    print(f"written: {table}")
    return 0


if __name__ == "__main__":
    sys.exit(entry(main))

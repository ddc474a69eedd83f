"""How the view graph's matching grows with the number of reference views: every pair against
the pairs the descriptor index votes for (``graph.index=all_pairs`` / ``flann``).

For the globe of ``+experiment=sphere`` on grids of 30, 15 and 10 degrees (62, 266 and 614
views; taught first, from the cache, not timed) it builds the overlaps of the view graph
(:func:`framework.graph.overlaps`: the pairs matched, their shared features, f and c of every
edge) with both methods, and prints per grid the views, the pairs matched, the directed edges,
the seconds, and whether both methods found the same edges; then the growth exponent b of each
method's seconds (seconds ~ views^b, least squares on log-log), all measured in one run of this
script. On a grid of more than ``--full-max`` views all pairs are timed on ``--sample`` random
pairs (each matched as the graph does, both directions where it is an edge, but without f and
c) and extrapolated; the flann edges are then compared with those of the sampled pairs. This
is the matching alone: a run's ``setup_s.graph`` (result.json) adds costing the edges with the
estimator and Dijkstra, and is this only on a cold graph cache.

    .venv/bin/python benchmarks/view_graph_scaling.py [--steps 30,15,10] [--full-max 1000]
        [--sample 3000] [--cache-dir runs/cache]

Writes ``OUT/view_graph_scaling.csv`` (and ``.json``), OUT ``runs/results/view_graph_scaling``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "runs" / "results" / "view_graph_scaling"
sys.path.insert(0, str(ROOT))

from framework.app import CONF_DIR  # noqa: E402
from framework.cache import Cache, atomic_write  # noqa: E402
from framework.graph import candidate_pairs, overlaps  # noqa: E402
from framework.rig import Rig  # noqa: E402
from framework.schema import validate  # noqa: E402
from framework.summary import csv_text  # noqa: E402
from framework.teach_in import teach  # noqa: E402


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


def sampled_all_pairs(views, rig, min_shared: int, sample: int, seed: int = 0):
    """All pairs estimated from ``sample`` random pairs: (seconds, the sampled pairs, which of
    them are edges)."""
    ids = list(views)
    n = len(ids)
    i, j = np.triu_indices(n, 1)
    chosen = np.random.default_rng(seed).choice(len(i), min(sample, len(i)), replace=False)
    t = time.perf_counter()
    edge = []
    for p in chosen:
        a, b = views[ids[j[p]]].features, views[ids[i[p]]].features
        edge.append(rig.matcher.match_both(a, b, min_shared)[1] is not None)
    seconds = (time.perf_counter() - t) * len(i) / len(chosen)
    return seconds, list(zip(i[chosen].tolist(), j[chosen].tolist(), strict=True)), edge


def measure(step: float, args) -> dict:
    """One grid: both methods' pairs, edges and seconds."""
    cfg, rig, views = taught(step, args.cache_dir)
    n, g = len(views), cfg.graph
    settings = (rig.matcher, rig.sim.intrinsics, cfg.criteria, g.min_shared, rig.max_points)
    row: dict = {"step_deg": step, "views": n, "all_pairs": n * (n - 1) // 2}
    t = time.perf_counter()
    pairs = candidate_pairs(views, rig.matcher.norm, "flann", g.min_shared, g.neighbours)
    row["index_s"], row["flann_pairs"] = time.perf_counter() - t, len(pairs)
    t = time.perf_counter()
    indexed = overlaps(views, *settings, method="flann", neighbours=g.neighbours)
    row["flann_s"], row["flann_edges"] = time.perf_counter() - t, len(indexed.edges)
    found = {(int(a), int(b)) for a, b in indexed.edges}
    if n <= args.full_max:
        t = time.perf_counter()
        every = overlaps(views, *settings, method="all_pairs", neighbours=g.neighbours)
        row["all_pairs_s"] = time.perf_counter() - t
        row["all_pairs_edges"] = len(every.edges)
        row["same_edges"] = bool(np.array_equal(indexed.edges, every.edges))
        row["flann_missed_edges"] = len({(int(a), int(b)) for a, b in every.edges} - found)
    else:
        seconds, pairs, edge = sampled_all_pairs(views, rig, g.min_shared, args.sample)
        row["all_pairs_s"], row["all_pairs_sampled"] = seconds, len(pairs)
        missed = [p for p, e in zip(pairs, edge, strict=True) if e and p not in found]
        row["sampled_edges"], row["sampled_edges_missed"] = int(sum(edge)), len(missed)
    rig.close()
    return row


def exponent(views: list[int], seconds: list[float]) -> float:
    """b of seconds ~ views^b, least squares on log-log."""
    return float(np.polyfit(np.log(views), np.log(seconds), 1)[0])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", default="30,15,10", help="grid steps in degrees")
    parser.add_argument("--full-max", type=int, default=1000, help="all pairs in full up to")
    parser.add_argument("--sample", type=int, default=3000, help="pairs timed beyond that")
    parser.add_argument("--cache-dir", default=str(ROOT / "runs" / "cache"))
    parser.add_argument(
        "--out", type=Path, default=ROOT / "runs" / "results" / "view_graph_scaling"
    )
    args = parser.parse_args()
    rows = [measure(float(s), args) for s in args.steps.split(",")]
    print("views   pairs | flann: pairs  index s  total s  edges | all pairs: s  edges | ratio")
    for r in rows:
        if "same_edges" in r:
            edges = f"{r['all_pairs_edges']:>6}"
            note = f"same edges: {r['same_edges']} (flann missed {r['flann_missed_edges']})"
        else:
            edges = "     -"
            note = (
                f"sampled {r['all_pairs_sampled']} pairs, {r['sampled_edges']} edges, "
                f"{r['sampled_edges_missed']} of them missed by flann"
            )
        print(
            f"{r['views']:>5} {r['all_pairs']:>7} | {r['flann_pairs']:>12} {r['index_s']:>8.1f} "
            f"{r['flann_s']:>8.1f} {r['flann_edges']:>6} | {r['all_pairs_s']:>12.1f} {edges} | "
            f"{r['flann_s'] / r['all_pairs_s']:>5.2f}  {note}"
        )
    views = [r["views"] for r in rows]
    growth = {m: exponent(views, [r[f"{m}_s"] for r in rows]) for m in ("flann", "all_pairs")}
    print(
        f"\ngrowth exponent b (seconds ~ views^b): flann {growth['flann']:.2f}, "
        f"all pairs {growth['all_pairs']:.2f}"
    )
    for r in rows:
        r.update(
            growth_flann=round(growth["flann"], 3), growth_all_pairs=round(growth["all_pairs"], 3)
        )
    args.out.mkdir(parents=True, exist_ok=True)
    columns = list(dict.fromkeys(k for r in rows for k in r))
    table = args.out / "view_graph_scaling.csv"
    atomic_write(table, lambda tmp: tmp.write_text(csv_text(rows, columns)))
    (args.out / "view_graph_scaling.json").write_text(json.dumps({"rows": rows}, indent=1))
    print(f"written: {table}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

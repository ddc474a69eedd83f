"""Regenerate ``docs/results.md``: the controllers measured on every scene.

Each measurement is an ordinary ``python -m framework run`` (its command is printed in the
page), run into ``runs/results/<name>/``; the tables are read back from the files every run
writes (``edge_report.json``, a sweep's ``summary.csv`` and ``statistics.csv``), so the page
never says more than the runs did. With a warm cache (``runs/cache/``) a second pass only
servoes; from an empty cache the whole page takes about an hour on two cores.

    .venv/bin/python benchmarks/results.py                 # everything
    .venv/bin/python benchmarks/results.py --only edges,local
"""

from __future__ import annotations

import csv
import json
import math
import os
import shlex
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.arguments import argument_parser, child, entry, run_arguments  # noqa: E402
from framework.summary import find_jobs, method_statistics, ratio_interval  # noqa: E402

OUT = ROOT / "runs" / "results"
PAGE = ROOT / "docs" / "results.md"
CONTROLLERS = ("epipolar", "moments")
STRATEGIES = ("cost_optimal", "distance", "static")
#: the strategies a switching comparison sets against each other
STRATEGY_PAIR = ("cost_optimal", "static")


def framework(args: list[str], name: str, sweep: bool, env: dict | None = None) -> Path:
    """Run ``python -m framework run`` into runs/results/NAME (its log beside it)."""
    where = OUT / name
    if REUSE and _finished(where, sweep):
        print(f"{name}: reused", flush=True)
        return where
    command = [sys.executable, "-m", "framework", "run", *run_arguments(args, where, sweep)]
    OUT.mkdir(parents=True, exist_ok=True)
    started = time.time()
    with open(OUT / f"{name}.log", "w") as log:
        proc = child(
            command,
            cwd=ROOT,
            stdout=log,
            stderr=subprocess.STDOUT,
            env={**os.environ, **(env or {})},
        )
    print(f"{name}: exit {proc.returncode} after {time.time() - started:.0f} s", flush=True)
    if proc.returncode != 0:
        raise SystemExit(f"error: {name} failed; see {OUT / f'{name}.log'}")
    return where


def _finished(where: Path, sweep: bool) -> bool:
    """Whether a run (or sweep) directory holds a finished run's results."""
    if sweep:
        return (where / "summary.csv").is_file()
    try:
        status = json.loads((where / "result.json").read_text()).get("status")
    except (OSError, ValueError):
        return False
    return status not in (None, "running", "error", "interrupted")


def shown(args: list[str], sweep: bool = False) -> str:
    """The command as a user types it."""
    words = ["python -m framework run", *(["-m"] if sweep else [])]
    words += [shlex.quote(a) for a in args]
    return "    " + " ".join(words)


def rows(sweep: Path) -> list[dict[str, str]]:
    with open(sweep / "summary.csv") as fh:
        return list(csv.DictReader(fh))


def override(row: dict[str, str], key: str) -> str:
    for word in row["overrides"].split():
        if word.startswith(f"{key}="):
            return word.split("=", 1)[1]
    return ""


#: the edge study's scenes: name, label, overrides
EDGE_SCENES = [
    ("sphere", "`sphere` (Blue Marble)", []),
    ("sphere_seed1", "`sphere`, other edges (`edge_study.seed=1`)", ["edge_study.seed=1"]),
    ("sphere_etopo", "`sphere`, the ETOPO1 relief map", ["simulator.texture=etopo1"]),
    ("cylinder", "`cylinder`", []),
    ("cylinder_pano1", "`cylinder`, another panorama", ["simulator.panorama_seed=1"]),
]


def edges() -> list[str]:
    out = [
        "## One transition: the edge study",
        "",
        "60 directed view-graph edges (seed 0 unless said), each servoed from the source view's",
        "pose within 80 iterations under the experiment's stop rule: converged / edges (Wilson",
        "95% interval), median iterations of the arrivals, median final error of the arrivals",
        "(working distances / degrees). The edges join views sharing 15 features or more",
        "(`edge_study.min_shared`: neighbours). The relief map and the second panorama are",
        "scenes nobody tuned anything on.",
        "",
        *controller_columns("scene"),
    ]
    commands = []
    for name, label, extra in EDGE_SCENES:
        experiment = "sphere" if name.startswith("sphere") else "cylinder"
        cells = []
        for c in CONTROLLERS:
            args = [f"+experiment={experiment}", "job=edge_study", f"controller={c}", *extra]
            report = json.loads(
                (framework(args, f"edges_{name}_{c}", False) / "edge_report.json").read_text()
            )
            done = [r for r in report["rows"] if r["status"] == "converged"]
            lo, hi = report["rate_ci"]
            t = median([r["final_error"]["translation_rel"] for r in done])
            r = median([r["final_error"]["rotation_deg"] for r in done])
            it = report["median_iterations"]
            cells.append(
                f"{report['converged']}/{report['edges']} ({lo:.2f}-{hi:.2f}), "
                f"{'-' if it is None else f'{it:.0f}'} it, {t:.4f} / {r:.2f}"
            )
            if c == CONTROLLERS[0]:
                commands.append(shown(args))
        out.append(f"| {label} | " + " | ".join(cells) + " |")
    return [
        *out,
        "",
        "Commands (for `epipolar`; `controller=moments` for the other):",
        "",
        *commands,
        "",
        *few_matches(),
    ]


#: the few-matches table's edges per scene, and its bins of shared features
FEW_EDGES = 200
FEW_BINS = ((5, 9), (10, 14), (15, None))


def few_matches() -> list[str]:
    """Edges of every strength, the view graph's floor of five shared features up: the
    epipolar controller with and without the PnP rotation where E has too few matches, and
    coasting through dropouts (``stop.coast``)."""
    scenes = [x for x in EDGE_SCENES if x[0] in ("sphere", "sphere_etopo", "cylinder")]
    variants = [
        ("on", "the defaults", []),
        ("off", "`controller.pnp_min_inliers=0`", ["controller.pnp_min_inliers=0"]),
        ("strict", "`stop.coast=0`", ["stop.coast=0"]),
        ("last", "`stop.coast_motion=last`", ["stop.coast_motion=last"]),
    ]
    bins = [f"{lo}-{hi}" if hi else f"{lo}+" for lo, hi in FEW_BINS]
    out = [
        "### Few matches",
        "",
        f"{FEW_EDGES} edges of every strength (`edge_study.min_shared=5`, the view graph's",
        "floor): with the defaults (the rotation from PnP on the taught depths where E has",
        "too few matches; the camera standing still through up to three frames with fewer",
        "than three matches before the view is lost); with the near law instead of PnP",
        "(`controller.pnp_min_inliers=0`); with the view lost at the first such frame",
        "(`stop.coast=0`, the paper's reading); and keeping the last twist through those",
        "frames (`stop.coast_motion=last`; docs/design.md, Dropouts). Converged / edges",
        "(Wilson 95% interval), and the rate over the edges sharing so many features.",
        "",
        "| scene | setting | converged / edges | " + " | ".join(f"shared {b}" for b in bins) + " |",
        "| --- | --- | --- | " + " | ".join("---:" for _ in bins) + " |",
    ]
    commands = []
    for name, label, extra in scenes:
        experiment = "sphere" if name.startswith("sphere") else "cylinder"
        for key, shown_as, setting in variants:
            args = [
                f"+experiment={experiment}",
                "job=edge_study",
                "edge_study.min_shared=5",
                f"edge_study.edges={FEW_EDGES}",
                *extra,
                *setting,
            ]
            report = json.loads(
                (framework(args, f"few_{name}_{key}", False) / "edge_report.json").read_text()
            )
            rows = report["rows"]
            cells = []
            for lo, hi in FEW_BINS:
                inside = [
                    r for r in rows if r["shared"] >= lo and (hi is None or r["shared"] <= hi)
                ]
                done = sum(r["status"] == "converged" for r in inside)
                cells.append(f"{done}/{len(inside)}" if inside else "-")
            lo, hi = report["rate_ci"]
            out.append(
                f"| {label} | {shown_as} | {report['converged']}/{report['edges']} "
                f"({lo:.2f}-{hi:.2f}) | " + " | ".join(cells) + " |"
            )
            if key == "on":
                commands.append(shown(args))
    return [*out, "", "Commands (with the settings above for the others):", "", *commands, ""]


def controller_columns(first: str) -> list[str]:
    """The header of a table with one column per controller."""
    return [
        f"| {first} | " + " | ".join(f"`{c}`" for c in CONTROLLERS) + " |",
        "| --- | " + " | ".join("---" for _ in CONTROLLERS) + " |",
    ]


def median(values: list[float]) -> float:
    return float(np.median(values)) if values else float("nan")


def local() -> list[str]:
    out = [
        "## Servoing to one view",
        "",
        "Seeds 0-9: starts 10% of the working distance and 10 degrees off the view in random",
        "directions. Converged / 10, median iterations (range), median final error (working",
        "distances / degrees).",
        "",
        *controller_columns("experiment"),
    ]
    commands = []
    for name, args in (
        ("sphere_local (`globe`)", ["+experiment=sphere_local", "simulator=globe"]),
        (
            "sphere_local (`globe_pybullet`)",
            ["+experiment=sphere_local", "simulator=globe_pybullet"],
        ),
        ("cylinder_local", ["+experiment=cylinder_local"]),
    ):
        full = [
            *args,
            "seed=range(10)",
            "controller=" + ",".join(CONTROLLERS),
            "recording.enabled=false",
        ]
        found = rows(framework(full, "local_" + args[-1].split("=")[-1], True))
        cells = []
        for c in CONTROLLERS:
            mine = [r for r in found if override(r, "controller") == c]
            done = [r for r in mine if r["status"] == "converged"]
            its = [int(r["iterations"]) for r in done]
            cells.append(
                f"{len(done)}/{len(mine)}, {median(its):.0f} ({min(its)}-{max(its)}), "
                f"{median([float(r['translation_rel']) for r in done]):.4f} / "
                f"{median([float(r['rotation_deg']) for r in done]):.2f}"
            )
        out.append(f"| {name} | " + " | ".join(cells) + " |")
        commands.append(shown(full, sweep=True))
    return [*out, "", *commands, ""]


def navigation(experiment: str, title: str, text: list[str]) -> list[str]:
    args = [
        f"+experiment={experiment}",
        "strategy=" + ",".join(STRATEGIES),
        "controller=" + ",".join(CONTROLLERS),
        "recording.enabled=false",
    ]
    found_dir = framework(args, f"navigation_{experiment}", True)
    found = rows(found_dir)
    out = [
        f"## {title}",
        "",
        *text,
        "",
        "| controller | strategy | status | iterations | final error (mm / deg) | views "
        "| matches min / median | path (m) | fewest cycles |",
        "| --- | --- | --- | ---: | --- | ---: | --- | ---: | ---: |",
    ]
    for c in CONTROLLERS:
        static = next(
            (r for r in found if override(r, "controller") == c and r["strategy"] == "static"), None
        )
        for s in STRATEGIES:
            r = next(r for r in found if override(r, "controller") == c and r["strategy"] == s)
            ok = r["status"] == "converged"
            least = fewest(found_dir / r["job"], r) if ok else ""
            err = (
                f"{float(r['translation_m']) * 1e3:.1f} / {float(r['rotation_deg']):.2f}"
                if ok
                else ""
            )
            ratio = ""
            if ok and static and static["status"] == "converged" and s != "static":
                ratio = f" ({int(r['iterations']) / int(static['iterations']):.2f}x static)"
            out.append(
                f"| `{c}` | `{s}` | {r['status']} | {r['iterations']}{ratio} | {err} | "
                f"{r['route_views']} | {r['matches_min']} / {float(r['matches_median']):.0f} | "
                f"{float(r['path_length_m']):.2f} | {least if ok else ''} |"
            )
    return [
        *out,
        "",
        "*fewest cycles*: the camera's path over the longest step the twist saturation allows",
        "(`controller.max_translation` x the working distance): no strategy on that path can",
        "arrive sooner.",
        "",
        shown(args, sweep=True),
        "",
        *(exact_costs(experiment) if experiment == "sphere" else []),
    ]


def exact_costs(experiment: str) -> list[str]:
    """``cost_optimal`` against ``static`` when both plan on the costs every edge really takes
    (``estimator=oracle``): how much of the ratio is the network's error."""
    args = [
        f"+experiment={experiment}",
        "strategy=cost_optimal,static",
        "estimator=oracle",
        "recording.enabled=false",
    ]
    found = {r["strategy"]: r for r in rows(framework(args, f"oracle_{experiment}", True))}
    co, st = found["cost_optimal"], found["static"]
    if co["status"] != "converged" or st["status"] != "converged":
        return [
            "With the oracle's costs: " + ", ".join(f"{k} {v['status']}" for k, v in found.items()),
            "",
        ]
    ratio = int(co["iterations"]) / int(st["iterations"])
    text = (
        "With the costs every edge really takes (`estimator=oracle`: each edge servoed in the "
        f"simulator), `cost_optimal` takes {co['iterations']} iterations ({co['route_views']} "
        f"views) and `static` {st['iterations']} ({st['route_views']} views): {ratio:.2f}x. "
        "Exact costs give static a better fixed route, and leave cost_optimal only the settling "
        'at the views it passes ("Where the cycles go", below).'
    )
    return [
        *textwrap.wrap(text, 90),
        "",
        shown(args, sweep=True),
        "",
    ]


def fewest(job: Path, row: dict[str, str]) -> int:
    """Cycles the camera's path needs at the saturated speed."""
    step = OmegaConf.load(job / ".hydra" / "config.yaml").controller.max_translation
    wd = float(row["translation_m"]) / float(row["translation_rel"])
    return math.ceil(float(row["path_length_m"]) / (step * wd))


def benchmark(name: str, stem: str) -> list[dict[str, str]]:
    """Run ``benchmarks/NAME.py`` into runs/results/NAME (unless --reuse finds its table), copy
    its figure to docs/NAME.png, and return the rows of its ``STEM.csv``."""
    out_dir = OUT / name
    table = out_dir / f"{stem}.csv"
    if not (REUSE and table.is_file()):
        started = time.time()
        script = ROOT / "benchmarks" / f"{name}.py"
        proc = child([sys.executable, str(script), "--out", str(out_dir)], cwd=ROOT)
        print(f"{name}: exit {proc.returncode} after {time.time() - started:.0f} s")
        if proc.returncode != 0:
            raise SystemExit(f"error: benchmarks/{name}.py failed")
    if (out_dir / f"{stem}.png").is_file():
        shutil.copyfile(out_dir / f"{stem}.png", PAGE.parent / f"{name}.png")
    with open(table) as fh:
        return list(csv.DictReader(fh))


def scenes() -> list[str]:
    """Random pairs in four scenes, every strategy: benchmarks/navigation.py."""
    found = benchmark("navigation", "statistics")
    out = [
        "## Navigation over scenes: random start/goal pairs",
        "",
        "Random pairs of distinct reference views (`task.pair_seed=0`) in the two experiments'",
        "scenes and in two nobody tuned anything on (`sphere_relief`: the ETOPO1 relief map on",
        "the globe; `cylinder_panorama1`: another panorama), every strategy, the default",
        "controller (`epipolar`), the same graph and navigation settings everywhere; and each",
        "scene's own task (pole to pole; upper left to lower right). Success over the pairs",
        "(a pair no chain of views sharing five features joins is counted apart: unconnected)",
        "with its Wilson 95% interval; mean iterations over the converged pairs (95% t); the",
        "ratio against `static`: geometric mean of the per-pair ratios over the pairs both",
        "converged on (95% t-interval of the mean log-ratio); recoveries per run.",
        "",
        "| scene | tasks | strategy | converged / pairs | success (95% CI) | mean iterations "
        "| vs static | recoveries | unconnected |",
        "| --- | --- | --- | --- | --- | ---: | --- | ---: | ---: |",
    ]
    for r in found:
        counted = int(r["tasks"]) - int(r["unconnected"])
        mean = f"{float(r['iterations_mean']):.0f}" if r["iterations_mean"] else ""
        ratio = ""
        if r["ratio_vs_baseline"] and r["ratio_vs_baseline"] != "nan":
            lo, hi = r["ratio_ci_low"], r["ratio_ci_high"]
            band = f" ({float(lo):.2f}-{float(hi):.2f})" if lo and lo != "nan" else ""
            ratio = f"{float(r['ratio_vs_baseline']):.2f}{band} over {r['ratio_pairs']}"
        kind = "random pairs" if r["tasks_kind"] == "pairs" else "the paper's task"
        out.append(
            f"| `{r['scene']}` | {kind} | `{r['strategy']}` | {r['converged']} / {counted} "
            f"| {float(r['success_rate']):.2f} ({float(r['success_ci_low']):.2f}-"
            f"{float(r['success_ci_high']):.2f}) | {mean} | {ratio} "
            f"| {float(r['recoveries_mean']):.2f} | {r['unconnected']} |"
        )
    return [
        *out,
        "",
        "![success and ratio per scene](navigation.png)",
        "",
        "    .venv/bin/python benchmarks/navigation.py    # statistics.csv, statistics.png",
        "",
        *where_the_cycles_go(list(dict.fromkeys(r["scene"] for r in found))),
    ]


def where_the_cycles_go(scenes: list[str]) -> list[str]:
    """Over the pairs both converged on: the cycles each spent in the controller's far phase
    (moving at its speed limits towards a view) and in the others (closing in, settling)."""
    co, st = STRATEGY_PAIR
    out = [
        f"Where the cycles go, over the pairs `{co}` and `{st}` both converged on:",
        "the far phase moves the camera at the controller's speed limits",
        "(`controller.max_translation`, `max_rotation_deg`), the other phases close in on a view",
        "and settle. Switching early saves the closing in on the views short of the goal, and",
        "cuts corners on the way (shorter travel); a shorter route saves travel too. Where the",
        "start already shares features with the goal, static servoes in one transition (column",
        '"one transition": such pairs), and switching has nothing to save. Column "static',
        "without closing in\": static's runs less every cycle of closing in on a view short of",
        "the goal, against static, per pair (geometric mean, 95% t): what switching alone saves",
        "on static's route; a strategy goes below it by cutting corners or by a shorter route",
        f'(column "below it": the pairs where `{co}` did).',
        "",
        "| scene | pairs | one transition | static: far phase share "
        f"| {co} / static: far cycles | {co} / static: other cycles "
        f"| static without closing in / static | below it | recoveries ({co}, static) |",
        "| --- | ---: | ---: | ---: | ---: | ---: | --- | ---: | --- |",
    ]
    for scene in scenes:
        _, both = pair_runs(OUT / "navigation" / scene / "pairs")
        if not both:
            continue
        far = {s: sum(x[s]["phases"].get("far", 0) for x in both) for s in STRATEGY_PAIR}
        its = {s: sum(x[s]["iterations"] for x in both) for s in STRATEGY_PAIR}
        rec = {s: sum(len(x[s].get("recoveries") or []) for x in both) for s in its}
        other = {s: its[s] - far[s] for s in its}
        single = sum(len(x[st].get("view_sequence") or []) == 1 for x in both)
        without = [without_closing_in(x[st]) for x in both]
        below = sum(x[co]["iterations"] < w for x, w in zip(both, without, strict=True))
        out.append(
            f"| `{scene}` | {len(both)} | {single} | {far[st] / its[st]:.2f} "
            f"| {far[co] / max(far[st], 1):.2f} | {other[co] / max(other[st], 1):.2f} "
            f"| {geometric([w / x[st]['iterations'] for x, w in zip(both, without, strict=True)])} "
            f"| {below} | {rec[co]}, {rec[st]} |"
        )
    return [*out, ""]


def pairs_sweep(experiment: str, pairs: int) -> list[str]:
    """The arguments of a sweep of ``cost_optimal`` and static over an experiment's first
    ``pairs`` random pairs (as the scenes section's benchmark runs them)."""
    return [
        f"+experiment={experiment}",
        "task=random_pairs",
        f"task.pairs={pairs}",
        f"task.pair=range({pairs})",
        "strategy=" + ",".join(STRATEGY_PAIR),
        "hydra/launcher=joblib",
        "recording.enabled=false",
        "workers=1",
    ]


def pair_runs(sweep: Path) -> tuple[list[dict[str, dict]], list[dict[str, dict]]]:
    """A random-pair sweep's results by pair and strategy (each with its job directory as
    ``job``), and those of the pairs both of :data:`STRATEGY_PAIR` converged on."""
    by: dict[int, dict[str, dict]] = {}
    for path in sweep.glob("*/result.json"):
        r = json.loads(path.read_text())
        if "pair" in r:
            r["job"] = path.parent
            by.setdefault(int(r["pair"]), {})[r.get("strategy", "")] = r
    both = [
        x for x in by.values()
        if all(x.get(s, {}).get("status") == "converged" for s in STRATEGY_PAIR)
    ]  # fmt: skip
    return list(by.values()), both


def closing_in(result: dict) -> int:
    """A run's cycles closing in on (or settling at) the views short of the one it ended at:
    every cycle of its trace there outside the far phase (the travel at the speed limits)."""
    trace = json.loads((result["job"] / "trace.json").read_text())
    views, phases = trace["view"], trace["phase"]
    last = len(views)
    while last > 0 and views[last - 1] == views[-1]:
        last -= 1
    return sum(p != "far" for p in phases[:last])


def without_closing_in(result: dict) -> int:
    """A run's iterations less its :func:`closing_in` (a recovery's cycle, which the trace has
    no row for, stays in)."""
    return result["iterations"] - closing_in(result)


def geometric(ratios: list[float]) -> str:
    """Geometric mean of ratios with the 95% t-interval (framework.summary.ratio_interval)."""
    iv = ratio_interval(ratios)
    if len(ratios) < 2:
        return f"{iv.value:.2f}"
    return f"{iv.value:.2f} ({iv.low:.2f}-{iv.high:.2f})"


#: the speed limits compared with the controllers' defaults (0.05, 4 degrees):
#: (controller.max_translation, controller.max_rotation_deg)
FASTER = (0.1, 8.0)
#: the scenes of the speed comparison (their pairs: the navigation benchmark's)
SPEED_SCENES = ("sphere", "cylinder")


def speed_limit() -> list[str]:
    """Random pairs with the controller's speed limits doubled: the cycles switching saves
    (closing in on the views passed) against those the speed limits set (the travel)."""
    from benchmarks.navigation import SCENES

    translation, rotation = FASTER
    co, st = STRATEGY_PAIR
    out = [
        "## How the speed limit moves the comparison",
        "",
        f"The random pairs of the two experiments' scenes (as above), `{co}` and `{st}`,",
        f"with the controller's speed limits doubled (`max_translation={translation:g}`,",
        f"`max_rotation_deg={rotation:g}`), against the same pairs at the default limits (the",
        'scenes table and "Where the cycles go"). Travel between views takes fewer cycles the',
        "faster the camera may move; closing in on a view need not. Per pair (geometric mean,",
        "95% t) unless said; closing in: static's mean cycles of closing in on views short of",
        "the goal, at the default limits and doubled.",
        "",
        f"| scene | converged ({co}, static) | mean iterations ({co}, static) "
        f"| {co} / static | static without closing in / static "
        "| static: closing in (default, doubled) "
        f"| {co}: vs default limits | static: vs default limits | recoveries per run ({co}, "
        "static) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    commands = []
    for scene in SPEED_SCENES:
        args = pairs_sweep(scene, SCENES[scene])
        limits = [
            f"controller.max_translation={translation}",
            f"controller.max_rotation_deg={rotation}",
        ]
        default = OUT / "navigation" / scene / "pairs"  # the scenes section's
        if not (default / "summary.csv").is_file():
            default = framework(args, f"speed_limit_{scene}_default", sweep=True)
        where = framework([*args, *limits], f"speed_limit_{scene}_1", sweep=True)
        commands.append(shown([*args, *limits], True))
        by, both = pair_runs(where)
        slow = {x[st]["pair"]: x for x in pair_runs(default)[1]}
        if not both or not slow:
            out.append(f"| `{scene}` | no pair converged with both | | | | | | | |")
            continue
        jobs, _ = find_jobs(where)
        ratio = {m.strategy: m.ratio for m in method_statistics(jobs, st)}[co]
        done = [sum(x.get(s, {}).get("status") == "converged" for x in by) for s in STRATEGY_PAIR]
        means = [np.mean([x[s]["iterations"] for x in both]) for s in STRATEGY_PAIR]
        rec = [sum(len(x.get(s, {}).get("recoveries") or []) for x in by) / len(by)
               for s in STRATEGY_PAIR]  # fmt: skip
        without = geometric([without_closing_in(x[st]) / x[st]["iterations"] for x in both])
        closing = [np.mean([closing_in(x[st]) for x in runs]) for runs in (slow.values(), both)]
        gains = [
            geometric([x[s]["iterations"] / slow[x[st]["pair"]][s]["iterations"]
                       for x in both if x[st]["pair"] in slow])
            for s in STRATEGY_PAIR
        ]  # fmt: skip
        out.append(
            f"| `{scene}` | {done[0]}/{len(by)}, {done[1]}/{len(by)} "
            f"| {means[0]:.0f}, {means[1]:.0f} "
            f"| {ratio.value:.2f} ({ratio.low:.2f}-{ratio.high:.2f}) | {without} "
            f"| {closing[0]:.1f}, {closing[1]:.1f} | {gains[0]} | {gains[1]} "
            f"| {rec[0]:.2f}, {rec[1]:.2f} |"
        )
    return [*out, "", *commands, ""]


#: training.seed values of the networks the globe's random pairs are repeated with
TRAINING_SEEDS = (1, 2)


def training_seeds() -> list[str]:
    """The globe's random pairs with networks trained on other training runs: how much of a
    ratio against static is the learned estimator's."""
    from benchmarks.navigation import SCENES

    pairs = SCENES["sphere"]
    base = pairs_sweep("sphere", pairs)
    sweeps = {}
    default = OUT / "navigation" / "sphere" / "pairs"  # the scenes section's, seed 0
    sweeps[0] = default if (default / "summary.csv").is_file() else None
    if sweeps[0] is None:
        sweeps[0] = framework([*base, "training.seed=0"], "training_seed0", sweep=True)
    for seed in TRAINING_SEEDS:
        sweeps[seed] = framework([*base, f"training.seed={seed}"], f"training_seed{seed}", True)
    seeds = ",".join(str(s) for s in (0, *TRAINING_SEEDS))
    task_args = [
        "+experiment=sphere",
        "strategy=" + ",".join(STRATEGY_PAIR),
        f"training.seed={seeds}",
        "recording.enabled=false",
    ]
    task: dict[tuple[int, str], dict] = {}
    for path in framework(task_args, "training_seeds_task", sweep=True).glob("*/result.json"):
        r = json.loads(path.read_text())
        seed = int(next(o for o in r["overrides"] if o.startswith("training.seed=")).split("=")[1])
        task[seed, r.get("strategy", "")] = r
    out = [
        "## How much the trained network moves the results",
        "",
        f"The globe's {pairs} random pairs (as above) with the network trained anew on other",
        "training runs (`training.seed`; the runs, their starts and the network's",
        "initialisation drawn anew), `cost_optimal` against `static`: the intervals above are",
        "over the pairs, for one network; this is the spread between networks. Both",
        "strategies plan on the network's edge costs, so a network moves static's routes too.",
        "Last column: pole to pole, iterations (or how it ended) of `cost_optimal` and `static`.",
        "",
        "| `training.seed` | `cost_optimal`: converged, mean iterations "
        "| `static`: converged, mean iterations | `cost_optimal` vs static | recoveries per run "
        "| pole to pole |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for seed, where in sweeps.items():
        jobs, _ = find_jobs(where)
        stats = {m.strategy: m for m in method_statistics(jobs, "static")}
        cells, recoveries = [], []
        for strategy in STRATEGY_PAIR:
            m = stats.get(strategy)
            runs = [len(j.result.get("recoveries") or []) for j in jobs if j.method[0] == strategy]
            counted = m.tasks - m.unconnected - m.not_run if m else 0
            mean = f"{m.iterations.value:.0f}" if m and m.converged else "-"
            cells.append(f"{m.converged if m else 0}/{counted}, {mean}")
            recoveries.append(f"{np.mean(runs):.2f}" if runs else "-")
        band = stats["cost_optimal"].ratio if "cost_optimal" in stats else None
        ratio = (
            f"{band.value:.2f} ({band.low:.2f}-{band.high:.2f}) over {band.n}"
            if band and band.n > 1
            else "-"
        )
        ends = [task.get((seed, s), {}) for s in STRATEGY_PAIR]
        said = [
            str(r["iterations"]) if r.get("status") == "converged" else r.get("status", "-")
            for r in ends
        ]
        pole = " / ".join(said)
        if all(r.get("status") == "converged" for r in ends):
            pole += f" ({ends[0]['iterations'] / ends[1]['iterations']:.2f}x)"
        out.append(
            f"| {seed} | {cells[0]} | {cells[1]} | {ratio} | {', '.join(recoveries)} | {pole} |"
        )
    return [
        *out,
        "",
        shown([*base, f"training.seed={seeds}"], True),
        shown(task_args, True),
        "",
    ]


def robustness() -> list[str]:
    """Success against image perturbation, losing a view at once or coasting through
    dropouts: benchmarks/robustness.py."""
    found = benchmark("robustness", "robustness")
    coasts = sorted({int(r["coast"]) for r in found})
    out = [
        "## Robustness: perturbed camera images",
        "",
        "The live camera's images occluded by six random blocks covering 10% x level of the",
        "image and with Gaussian noise of 5/3 x level grey levels, drawn anew every frame",
        "(`perturbation=image`); reference views and training runs clean. Converged / tasks",
        "(Wilson 95% interval), with the view lost at the first frame with fewer than",
        "`stop.lost_below` matches (`stop.coast=0`, the paper's reading) and with the camera",
        "standing still through up to three such frames (`stop.coast=3`, the default;",
        "docs/design.md, Dropouts).",
        "",
        "| level | occluded | noise sigma | measurement | "
        + " | ".join(f"`stop.coast={c}`" for c in coasts)
        + " |",
        "| ---: | ---: | ---: | --- |" + " --- |" * len(coasts),
    ]
    cells: dict[tuple, dict[int, str]] = {}
    for r in found:
        key = (float(r["level"]), float(r["occlusion"]), float(r["noise_sigma"]), r["measurement"])
        cells.setdefault(key, {})[int(r["coast"])] = (
            f"{r['converged']}/{r['tasks']}, {float(r['rate']):.2f} "
            f"({float(r['ci_low']):.2f}-{float(r['ci_high']):.2f})"
        )
    for (level, occluded, sigma, what), by in cells.items():
        out.append(
            f"| {level:g} | {occluded:.0%} | {sigma:.1f} | {what} | "
            + " | ".join(by.get(c, "") for c in coasts)
            + " |"
        )
    return [
        *out,
        "",
        "![success against the level of perturbation](robustness.png)",
        "",
        "    .venv/bin/python benchmarks/robustness.py    # robustness.csv, robustness.png",
        "",
    ]


def speed() -> list[str]:
    """How fast the loop runs and how the setup grows: benchmarks/tracking.py,
    recording_overhead.py and view_graph_scaling.py (ratios measured within one script run)."""
    tracking = benchmark("tracking", "tracking")
    hz = {r["extractor"]: float(r["loop_hz"]) for r in tracking if r["loop_hz"]}
    ceiling = {r["extractor"]: float(r["ceiling_hz"]) for r in tracking if r.get("ceiling_hz")}
    klt = OmegaConf.load(ROOT / "conf" / "extractor" / "sift_klt.yaml")
    out = [
        "## Speed: the loop and the recording",
        "",
        "Pole to pole (`+experiment=sphere recording.enabled=false`), `loop_hz` = servo cycles",
        "per second of the loop's wall clock, median of alternate runs. `extractor=sift_klt`",
        f"detects SIFT every {klt.detect_every}th frame and follows the keypoints with",
        f"Lucas-Kanade ({klt.window_px}-pixel window) in between",
        "(the estimator is trained on its own transitions, so its routes differ from SIFT's).",
        "*render + extract alone*: the rate those two stages allow (their mean per cycle in the",
        "same runs), the loop's ceiling on this machine, which moves with the machine's speed;",
        "*share*: `loop_hz` over it, the part of the loop's time that goes to them.",
        "",
        "| extractor | sphere_local | edge study | pole to pole | loop_hz "
        "| render + extract alone (Hz) | share |",
        "| --- | --- | --- | --- | ---: | ---: | ---: |",
    ]
    for e in hz:
        mine = {r["measurement"]: r for r in tracking if r["extractor"] == e}
        cells = [
            f"{mine[m]['converged']}/{mine[m]['tasks']} ({float(mine[m]['ci_low']):.2f}-"
            f"{float(mine[m]['ci_high']):.2f})"
            for m in ("sphere_local", "edge study")
        ]
        pole = mine["pole to pole"]
        arrived = f"converged in {pole['iterations']}" if pole["converged"] == "1" else "failed"
        out.append(
            f"| `{e}` | {' | '.join(cells)} | {arrived} | {hz[e]:.1f} | {ceiling[e]:.1f} "
            f"| {hz[e] / ceiling[e]:.2f} |"
        )
    recording = benchmark("recording_overhead", "recording")
    ratios = {r["recording"]: float(r["ratio_vs_off"]) for r in recording}
    spread = max(float(r.get("spread") or 0.0) for r in recording)
    out += [
        "",
        f"`sift_klt` runs the loop {hz['sift_klt'] / hz['sift']:.2f}x as fast as `sift`.",
        "The Rerun recording (every 2nd image; images, poses and scalars sent column-wise",
        f"every 50 steps) costs {1 - ratios['in the loop']:.1%} of the loop rate in the loop "
        "(the default) and",
        f"{1 - ratios['background']:.1%} on the recorder's own thread (`recording.background`):",
        "the median of each run's loop rate over the run without recording just before it,",
        f"over 10 runs each. Single runs of one mode spread over up to {spread:.0%} here, so",
        "differences of a few percent between the modes are within the machine's noise.",
        "",
        "![success and loop rate, SIFT against sift_klt](tracking.png)",
        "",
        "    .venv/bin/python benchmarks/tracking.py              # tracking.csv, tracking.png",
        "    .venv/bin/python benchmarks/recording_overhead.py    # recording.csv",
        "",
    ]
    return out


def graph_scaling() -> list[str]:
    """The view graph's matching at 62, 266 and 614 views: benchmarks/view_graph_scaling.py."""
    rows = benchmark("view_graph_scaling", "view_graph_scaling")
    last = rows[-1]
    workers, k = last["workers"], last["strongest"]
    out = [
        "## Scale: the view graph on finer grids",
        "",
        *textwrap.wrap(
            "The view graph on finer globe grids (`simulator.lat_step_deg=15 lon_step_deg=15`, "
            "`10`), seconds of its matching (f(I) and c(I) of every edge included) for each way "
            "of matching the pairs. Verifying every pair with enough votes: one by one; every "
            "view against all others at once (one exact matrix product per block of views, the "
            "descriptor stages of all pairs together), in one process and in the run's "
            f"{workers} worker processes; and only the pairs with enough votes of a FLANN index "
            "over all views' descriptors (`graph.index=flann graph.shortlist=0`). These give "
            "the same graph, except the edges FLANN misses. On the globe 27-30% of all pairs "
            "are edges at every density (the whole globe is in view from 2.75 radii), so they "
            "grow quadratically. *Strongest*: every pair voted on in the workers, RANSAC, f and "
            f"c only for each view's `graph.strongest` = {k} partners of most votes, as "
            "retrieval-based structure from motion verifies an image's best-ranked matches: the "
            "experiments' grids (at most 26 partners a view) keep every edge, the finer ones "
            "the strongest. The default (`graph.index=auto`) is that on grids of at most "
            f"{int(last['index_pairs'])} pairs; beyond, only each view's `graph.shortlist` = "
            f"{last['shortlist']} partners of most index votes are voted on (the index's "
            "queries split over the workers), as image retrieval shortlists before it "
            "verifies: neither stage compares every pair. *common*: its edges that *strongest* "
            "has too.",
            90,
            break_on_hyphens=False,
        ),
        "",
        f"| views | pairs | edges | one by one | all at once | in {workers} workers "
        "| `flann`: pairs, s, missed edges | strongest: edges, s "
        "| default: pairs voted, edges (common), s |",
        "| ---: | ---: | ---: | ---: | ---: | ---: | --- | --- | --- |",
    ]
    for r in rows:
        out.append(
            f"| {r['views']} | {r['all_pairs']} | {r['all_pairs_edges']} | "
            f"{float(r['pair_by_pair_s']):.1f} | {float(r['all_pairs_s']):.1f} | "
            f"{float(r['all_pairs_workers_s']):.1f} | {r['flann_pairs']}, "
            f"{float(r['flann_s']):.1f}, {r['flann_missed_edges']} | "
            f"{r['strongest_edges']}, {float(r['strongest_s']):.1f} | "
            f"{r['default_voted_pairs']}, {r['default_edges']} ({r['default_common_edges']}), "
            f"{float(r['default_s']):.1f} |"
        )
    methods = ("pair_by_pair", "all_pairs", "all_pairs_workers", "strongest", "default")
    b = {m: float(last[f"growth_{m}"]) for m in methods}
    a, z = rows[-2], rows[-1]

    def tail(m: str) -> float:
        return float(
            np.log(float(z[f"{m}_s"]) / float(a[f"{m}_s"]))
            / np.log(int(z["views"]) / int(a["views"]))
        )

    text = (
        f"Growth, seconds ~ views^b over the three grids: one by one b = {b['pair_by_pair']:.2f}, "
        f"all at once b = {b['all_pairs']:.2f}, in workers b = {b['all_pairs_workers']:.2f} "
        f"({tail('all_pairs_workers'):.2f} from {a['views']} to {z['views']} views: the fit "
        "over three grids is lower only by the workers' fixed start, which a run on 62 views "
        f"does not pay), strongest b = {b['strongest']:.2f} ({tail('strongest'):.2f} from "
        f"{a['views']} to {z['views']}), the default b = {b['default']:.2f} "
        f"({tail('default'):.2f} from {a['views']} to {z['views']}). By construction "
        "*strongest* verifies as many pairs as there are views but votes on every pair, and "
        "the default's shortlists make its vote and verification grow with the views too, "
        "with the index's queries (n log n) beside them. It takes "
        + ", ".join(
            f"{float(r['default_s']) / float(r['strongest_s']):.2f}x as long as *strongest* at "
            f"{r['views']} views"
            for r in rows
            if r.get("default_method") == "flann"
        )
        + ". A run on the "
        f"{z['views']}-view grid with a cold graph cache spends `setup_s.graph` = "
        f"{float(z['run_setup_graph_s']):.1f} s on the graph (the matching in the workers, the "
        f"edges' costs and Dijkstra), and pole to pole it ends {z['run_status']} after "
        f"{z['run_iterations']} iterations ({z['run_recoveries']} recoveries; `loop_hz` "
        f"{float(z['run_loop_hz']):.1f}: a cycle matches up to `navigation.candidates` = 32 "
        "views)."
    )
    return [
        *out,
        "",
        *textwrap.wrap(text, 90, break_on_hyphens=False),
        "",
        "    .venv/bin/python benchmarks/view_graph_scaling.py    # view_graph_scaling.csv",
        "",
    ]


def study() -> list[str]:
    """The estimation study (section III-B): Table II of each scene."""
    out = [
        "## The estimation study: Table II",
        "",
        "Pearson r of each estimator's predicted time to convergence with the measured one on",
        "held-out training runs (`r_test`) and over 5 folds by run (`r_cv`); the success model's",
        "AUC (converging against failing runs). `sphere_cost`: 800 runs from anywhere around the",
        "globe with the paper's law (`controller=moments`); `cylinder_cost`: the arm's 100",
        "training runs of the navigation.",
        "",
        "| study | model | inputs | r_test | r_cv (folds) | RMSE (iterations) | success AUC |",
        "| --- | --- | --- | ---: | --- | ---: | ---: |",
    ]
    commands = []
    for experiment in ("sphere_cost", "cylinder_cost"):
        args = [f"+experiment={experiment}"]
        report = json.loads(
            (framework(args, f"study_{experiment}", False) / "estimator_report.json").read_text()
        )
        for row in report["table2"]:
            folds = row.get("r_cv_folds") or []
            cv = (
                f"{row['r_cv']:.3f} ({min(folds):.2f}-{max(folds):.2f})"
                if row.get("r_cv") is not None and folds
                else ""
            )
            out.append(
                f"| `{experiment}` | {row['model']} | {row['inputs']} | {row['r_test']:.3f} | "
                f"{cv} | {row['rmse_test_iterations']:.1f} | {row['success_auc']:.2f} |"
            )
        commands.append(shown(args))
    return [*out, "", *commands, ""]


SECTIONS = {
    "edges": edges,
    "local": local,
    "sphere": lambda: navigation(
        "sphere",
        "Pole to pole on the globe",
        [
            "The paper's main experiment: north pole to south pole over a 30 degree grid (62",
            "views); the f+c network trained on the controller's own 200 training runs.",
        ],
    ),
    "cylinder": lambda: navigation(
        "cylinder",
        "Across the semi-cylinder",
        [
            "The robot experiment: the 5-DOF arm from the upper-left to the lower-right view of",
            "the 15 x 6 grid; the f+c network on the controller's own 100 training runs.",
        ],
    ),
    "scenes": scenes,
    "training_seeds": training_seeds,
    "speed_limit": speed_limit,
    "robustness": robustness,
    "speed": speed,
    "graph": graph_scaling,
    "study": study,
}
#: --reuse: read the runs already in runs/results/ instead of running them again
REUSE = False


README = ROOT / "README.md"
GLANCE = ("<!-- glance: written by benchmarks/results.py -->", "<!-- /glance -->")


def glance() -> list[str]:
    """The README's table: random pairs and the paper's task per scene and strategy."""
    stats = OUT / "navigation" / "statistics.csv"
    if not stats.is_file():
        return []
    with open(stats) as fh:
        found = list(csv.DictReader(fh))
    scenes = list(dict.fromkeys(r["scene"] for r in found))
    out = [
        "| scene | " + " | ".join(f"`{s}`: pairs converged, task" for s in STRATEGIES) + " |",
        "| --- | " + " | ".join("---" for _ in STRATEGIES) + " |",
    ]
    for scene in scenes:
        cells = []
        for strategy in STRATEGIES:
            pairs = next(
                (r for r in found if (r["scene"], r["tasks_kind"], r["strategy"])
                 == (scene, "pairs", strategy)), None,
            )  # fmt: skip
            task = next(
                (r for r in found if (r["scene"], r["tasks_kind"], r["strategy"])
                 == (scene, "task", strategy)), None,
            )  # fmt: skip
            cell = ""
            if pairs:
                n = int(pairs["tasks"]) - int(pairs["unconnected"]) - int(pairs.get("not_run") or 0)
                cell = f"{pairs['converged']}/{n} ({float(pairs['success_ci_low']):.2f}-"
                cell += f"{float(pairs['success_ci_high']):.2f})"
            if task:
                done = task["converged"] == task["tasks"]
                its = f" in {float(task['iterations_mean']):.0f}" if done else ""
                cell += f", {'converged' if done else task['statuses']}{its}"
            cells.append(cell)
        out.append(f"| `{scene}` | " + " | ".join(cells) + " |")
    return [
        *out,
        "",
        "Random pairs (95% Wilson interval), then the scene's own task; the default controller.",
    ]


def write_glance() -> None:
    lines = glance()
    text = README.read_text()
    start, end = GLANCE
    if not lines or start not in text or end not in text:
        return
    head, rest = text.split(start, 1)
    _, tail = rest.split(end, 1)
    README.write_text(head + start + "\n" + "\n".join(lines) + "\n" + end + tail)
    print(f"wrote the table of {README}")


def main() -> int:
    parser = argument_parser(__doc__.splitlines()[0])
    parser.add_argument("--only", default=",".join(SECTIONS), help="sections, comma-separated")
    parser.add_argument("--reuse", action="store_true", help="read the benchmarks' last statistics")
    args = parser.parse_args()
    global REUSE
    REUSE = args.reuse
    chosen = [s for s in args.only.split(",") if s]
    if not chosen:
        print(f"error: --only: no section; allowed: {', '.join(SECTIONS)}", file=sys.stderr)
        return 2
    unknown = [s for s in chosen if s not in SECTIONS]
    if unknown:
        print(
            f"error: unknown section {', '.join(unknown)}; allowed: {', '.join(SECTIONS)}",
            file=sys.stderr,
        )
        return 2
    parts = {}
    if PAGE.exists():  # sections not re-measured this time are kept as they were
        parts = _sections(PAGE.read_text())
    for name in chosen:
        parts[name] = "\n".join(SECTIONS[name]())
    body = [
        "# Results",
        "",
        "Measured on a 2-core machine by `benchmarks/results.py` (which writes this page; run",
        "`.venv/bin/python benchmarks/results.py --only SECTION` for one section). Every table",
        "says the command that reproduces it. These are this code's results, not the paper's.",
        f"Sections: {', '.join(f'`{name}`' for name in SECTIONS)}.",
        "",
    ]
    for name in SECTIONS:
        if name in parts:
            body += [f"<!-- section: {name} -->", parts[name].rstrip(), ""]
    PAGE.parent.mkdir(exist_ok=True)
    tmp = PAGE.with_suffix(".tmp")
    tmp.write_text("\n".join(body))
    tmp.replace(PAGE)
    print(f"wrote {PAGE}")
    write_glance()
    return 0


def _sections(text: str) -> dict[str, str]:
    out, name, lines = {}, None, []
    for line in text.splitlines():
        if line.startswith("<!-- section: "):
            if name:
                out[name] = "\n".join(lines)
            name, lines = line[len("<!-- section: ") : -len(" -->")], []
        elif name:
            lines.append(line)
    if name:
        out[name] = "\n".join(lines)
    return out


if __name__ == "__main__":
    sys.exit(entry(main))

"""The noise ceiling of the cost labels: how well *any* estimator could predict them.

A training sample's label is the iterations its run still needed (section III-B). Two states
that hardly any image tells apart (camera poses a few millimetres and a fraction of a degree
apart, about the arrival tolerance within which SIFT noise keeps a converged camera
wandering) can still converge after different numbers of iterations: the servo loop is
sensitive to the matched subset of every frame, and convergence waits for a frame in which
every error is within its threshold. That spread is noise in the label that no function of
f(I) and c(I) can explain, and it bounds Pearson's r (eq. 10) of every estimator.

The probes measure it: a converged training run is replayed and, at a random step ``t`` of it,
the camera is moved by ``translation`` (x the working distance) and ``rotation_deg`` in random
directions (on an arm: whatever the arm makes of that pose); the replay then servoes on with
the same controller and convergence rule. The replay's remaining iterations ``T' - t`` and the
run's own ``T - t`` are two draws of the label of the same state, so ``(T' - T)^2 / 2``
estimates the label's variance there. With the steps drawn uniformly over each run's samples
and each run weighted by its samples, the mean of those estimates is the noise variance
``E[Var(y | state)]`` of the samples, and the best possible estimator (the conditional mean)
reaches

    r_max = sqrt(1 - E[Var(y | state)] / Var(y)).

It is an estimate with two biases of opposite sign: where an image could tell the disturbed
state from the original, part of ``(T' - T)^2 / 2`` is explainable and ``r_max`` comes out
low; replays that do not converge within the budget have no label and are left out (counted
in ``failed_probes``; runs with no converged replay are left out entirely), and without their
flips ``r_max`` comes out high.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from framework.cache import Cache, digest
from framework.dataset import Dataset, worker_views
from framework.geometry import random_perturbation
from framework.rig import Rig
from framework.transition import TransitionSettings, run_transition
from framework.workers import parallel_map

FORMAT = 2
#: tags the probes' random stream apart from the training starts' (same seed and run)
_STREAM = 1


@dataclass(frozen=True)
class CeilingSettings:
    #: probes per converged run (0: no ceiling)
    probes: int = 0
    #: size of the disturbance, x the working distance, and in degrees
    translation: float = 0.005
    rotation_deg: float = 0.2
    #: probe only the first this many converged runs (0: every one)
    runs: int = 0
    seed: int = 0


@dataclass(frozen=True)
class Probe:
    run: int
    step: int  # the step at which the camera was disturbed
    iterations: int  # the run's own T
    replayed: int | None  # the disturbed replay's T' (None: it did not converge)


def _probe(
    rig: Rig, job: tuple[dict, TransitionSettings, dict[str, str], CeilingSettings, int]
) -> list[Probe]:
    start, transition, paths, settings, iterations = job
    view = worker_views(paths)[start["target"]]
    rng = np.random.default_rng([settings.seed, start["run"], _STREAM])
    rig.sim.set_pose(np.array(start["pose"]))
    state = rig.sim.save_state()
    wd = rig.sim.working_distance
    out = []
    for _ in range(settings.probes):
        step = int(rng.integers(0, iterations + 1))  # a sample of the run: steps 0..T
        delta = random_perturbation(rng, settings.translation * wd, settings.rotation_deg)
        trace = run_transition(rig, view, state, transition, disturbance=(step, delta))
        out.append(Probe(start["run"], step, iterations, trace.converged_at))
    return out


def probe_labels(
    rig: Rig,
    view_paths: dict[str, Path],
    starts: list[dict[str, Any]],
    transition: TransitionSettings,
    data: Dataset,
    key: str,
    settings: CeilingSettings,
    cache: Cache,
    workers: int,
) -> list[Probe]:
    """Replay the converged runs of ``data`` (its records in ``runs``) with a disturbance
    each probe (cached under the dataset ``key`` and the settings)."""
    converged = [r for r in data.runs if r.get("status") == "converged"]
    if settings.runs:
        converged = converged[: settings.runs]
    by_run = {s["run"]: s for s in starts}
    paths = {vid: str(p) for vid, p in view_paths.items()}
    jobs = [
        (by_run[r["run"]], transition, paths, settings, int(r["iterations"])) for r in converged
    ]
    cache_key = digest(FORMAT, key, asdict(settings), asdict(transition))

    def build(tmp: Path) -> None:
        saved = rig.sim.save_state()
        try:
            results = parallel_map(rig.cfg, _probe, jobs, workers, "label-noise probes", rig=rig)
        finally:
            rig.sim.restore_state(saved)
        tmp.write_text(json.dumps([asdict(p) for probes in results for p in probes]))

    def load(path: Path) -> list[Probe]:
        return [Probe(**p) for p in json.loads(path.read_text())]

    return cache.get_or_build("datasets", cache_key, ".probes.json", build, load)


def noise_ceiling(probes: list[Probe], data: Dataset) -> dict[str, Any]:
    """The ceiling of Pearson's r over the converged samples of the runs with at least one
    converged replay (module docstring), with the noise as a standard deviation in
    iterations; ``r`` is ``None`` when no replay converged or the labels do not vary."""
    done = [p for p in probes if p.replayed is not None]
    runs = sorted({p.run for p in done})
    samples = data.converged()
    labels = samples.label[np.isin(samples.run, runs)].astype(float)
    out: dict[str, Any] = {
        "r": None,
        "noise_std_iterations": None,
        "label_std_iterations": float(np.std(labels)) if len(labels) else None,
        "runs": len(runs),
        "probes": len(probes),
        "failed_probes": len(probes) - len(done),
    }
    if not done or np.var(labels) == 0:
        return out
    # each probe stands for its run's samples: weight (T + 1) / converged replays of that run
    per_run = Counter(p.run for p in done)
    weights = np.array([(p.iterations + 1) / per_run[p.run] for p in done])
    halves = np.array([(p.replayed - p.iterations) ** 2 / 2.0 for p in done])
    noise = float(np.sum(weights * halves) / np.sum(weights))
    out["noise_std_iterations"] = float(np.sqrt(noise))
    out["r"] = float(np.sqrt(max(0.0, 1.0 - noise / float(np.var(labels)))))
    return out

"""Training data for the time-to-convergence estimators (paper, section III-B).

Runs start from random poses spread over the task space (:meth:`Simulator.random_pose`); each
servos to a reference view that shares at least ``n_min`` features with the start image,
chosen at random among the views that do. Every control step is a sample: the raw
feature error f(I) and the criteria c(I), labelled with the iterations still needed until the
transition converged (:mod:`framework.transition`). A run that does not converge within the
budget (lost, or timed out) is kept and marked censored: the time models learn from the
converged runs (exact labels), the success models from all of them, so that a hopeless
transition is not called cheap (see :mod:`framework.estimator`). Scores (Table II) use the
converged runs only. Runs execute in
worker processes, reproducibly from their seed, and the dataset is cached under
``runs/cache/datasets/``, keyed by every setting that changes it. The runs may also be split
over the jobs of a multirun (:mod:`framework.shards`), whose blocks are then joined into the
same dataset.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from framework.cache import Cache, digest
from framework.errors import ConfigError
from framework.geometry import random_perturbation
from framework.moments import feature_error
from framework.rig import Rig
from framework.teach_in import load_view
from framework.transition import Trace, TransitionSettings, run_transition
from framework.types import ReferenceView
from framework.workers import parallel_map

FORMAT = 2


@dataclass(frozen=True)
class TrainingDesign:
    """The design of the training runs (section III-B): how many, from which starts, to which
    views, and the transition rule that labels their cycles."""

    runs: int = 150
    seed: int = 0
    #: nearest reference views (by camera position) tried as targets of a run; 0: every
    #: view, so that the data covers every transition the view graph may ask about
    candidates: int = 0
    attempts: int = 20
    #: "scene": anywhere in the task space (Simulator.random_pose); "views": a random
    #: reference view displaced by up to ``spread_translation`` (x working distance) and
    #: ``spread_rotation_deg``: the situations a navigation meets between its views
    starts: str = "views"
    spread_translation: float = 0.4
    spread_rotation_deg: float = 8.0
    transition: TransitionSettings = TransitionSettings()


@dataclass
class Dataset:
    """Samples of all converged training runs, plus one record per run (converged or not)."""

    run: np.ndarray  # (m,) run index of each sample
    step: np.ndarray  # (m,)
    f: np.ndarray  # (m, 6) raw feature error
    c: np.ndarray  # (m, 7) control criteria
    n: np.ndarray  # (m,) matches
    label: np.ndarray  # (m,) iterations still needed
    runs: list[dict[str, Any]]
    #: (m,) True for samples of runs that did not converge within the budget: their label is
    #: the budget left, a lower bound (right-censored)
    censored: np.ndarray = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.censored is None:
            self.censored = np.zeros(len(self.label), dtype=bool)

    def __len__(self) -> int:
        return len(self.label)

    def subset(self, keep: np.ndarray) -> Dataset:
        return Dataset(
            self.run[keep],
            self.step[keep],
            self.f[keep],
            self.c[keep],
            self.n[keep],
            self.label[keep],
            self.runs,
            self.censored[keep],
        )

    def converged(self) -> Dataset:
        """Only the samples of runs that converged (exact labels)."""
        return self.subset(~self.censored)

    @classmethod
    def concat(cls, parts: list[Dataset]) -> Dataset:
        keys = ("run", "step", "f", "c", "n", "label")
        arrays = [np.concatenate([getattr(p, k) for p in parts]) for k in keys]
        censored = np.concatenate([p.censored for p in parts])
        return cls(*arrays, parts[0].runs, censored)

    def split(self, validation: float, test: float, seed: int) -> tuple[Dataset, ...]:
        """(train, validation, test), split by run, never by sample; converged and failed runs
        are split separately, so every part has both in the same proportion."""
        rng = np.random.default_rng(seed)
        parts: tuple[list, list, list] = ([], [], [])
        for failed in (False, True):
            ids = np.unique(self.run[self.censored == failed])
            ids = ids[rng.permutation(len(ids))]
            n_test = round(test * len(ids))
            n_val = round(validation * len(ids))
            few = n_val < 1 or (test > 0 and n_test < 1) or n_test + n_val >= len(ids)
            if not failed and few:
                raise ValueError(f"{len(ids)} converged runs are too few to split")
            for part, chosen in zip(
                parts,
                (ids[n_test + n_val :], ids[n_test : n_test + n_val], ids[:n_test]),
                strict=True,
            ):
                part.extend(chosen.tolist())
        return tuple(self.subset(np.isin(self.run, p)) for p in parts)

    def folds(self, k: int, seed: int) -> list[np.ndarray]:
        """``k`` disjoint sets of run ids that together hold every run with samples, for
        cross-validation by run; converged and failed runs are dealt out separately, so every
        fold has both in nearly the same proportion."""
        rng = np.random.default_rng(seed)
        out: list[list[int]] = [[] for _ in range(k)]
        dealt = 0  # the failed runs go on where the converged ones stopped: even fold sizes
        for failed in (False, True):
            ids = np.unique(self.run[self.censored == failed])
            for run in ids[rng.permutation(len(ids))]:
                out[dealt % k].append(int(run))
                dealt += 1
        return [np.array(sorted(fold), dtype=int) for fold in out]

    def save(self, path: Path) -> None:
        with open(path, "wb") as fh:
            np.savez_compressed(
                fh,
                format=FORMAT,
                run=self.run,
                step=self.step,
                f=self.f,
                c=self.c,
                n=self.n,
                label=self.label,
                censored=self.censored,
                runs=json.dumps(self.runs),
            )

    @classmethod
    def load(cls, path: Path) -> Dataset:
        with np.load(path) as z:
            if int(z["format"]) != FORMAT:
                raise ValueError(f"{path}: dataset format {int(z['format'])}, expected {FORMAT}")
            return cls(
                z["run"],
                z["step"],
                z["f"],
                z["c"],
                z["n"],
                z["label"],
                json.loads(str(z["runs"])),
                z["censored"],
            )

    @classmethod
    def of_runs(cls, traces: list[tuple[int, Trace | None]], budget: int) -> Dataset:
        """Samples of every run: a converged run's label counts down to its convergence; a run
        that did not converge (lost, timeout) counts down from ``budget``, censored. Any share
        of the runs (a shard, :mod:`framework.shards`), even one without a sample."""
        cols: dict[str, list] = {k: [] for k in ("run", "step", "f", "c", "n", "label", "censored")}
        runs = []
        for run_id, trace in traces:
            if trace is None:
                runs.append({"run": run_id, "status": "no target", "target": None})
                continue
            runs.append(
                {
                    "run": run_id,
                    "status": trace.status,
                    "target": trace.target,
                    "iterations": trace.converged_at,
                }
            )
            if trace.converged_at is None:
                end, last = len(trace.f), budget
            else:
                end, last = trace.converged_at + 1, trace.converged_at
            # a coasting step (a dropout, framework.loop) has no observation: no sample, but
            # it counts in the labels of the steps before it
            seen = np.flatnonzero(np.isfinite(trace.f[:end]).all(axis=1))
            if len(seen) == 0:
                continue
            cols["run"].append(np.full(len(seen), run_id))
            cols["step"].append(seen)
            cols["f"].append(trace.f[seen])
            cols["c"].append(trace.c[seen])
            cols["n"].append(trace.n[seen])
            cols["label"].append(last - seen)
            cols["censored"].append(np.full(len(seen), trace.converged_at is None))
        if not cols["run"]:  # no run with a sample: empty columns of the usual shapes
            return cls(*_empty_columns(), runs, np.zeros(0, dtype=bool))
        arrays = {k: np.concatenate(v) for k, v in cols.items()}
        return cls(runs=runs, **arrays)

    @classmethod
    def join(cls, parts: list[Dataset]) -> Dataset:
        """The datasets of consecutive shares of the runs as one, in their order: samples and
        run records as :meth:`of_runs` gives them for all the runs at once."""
        full = [p for p in parts if len(p)]  # an empty share adds its run records only
        runs = [r for p in parts for r in p.runs]
        if not full:
            return cls(*_empty_columns(), runs, np.zeros(0, dtype=bool))
        keys = ("run", "step", "f", "c", "n", "label", "censored")
        arrays = {k: np.concatenate([getattr(p, k) for p in full]) for k in keys}
        return cls(runs=runs, **arrays)

    def checked(self) -> Dataset:
        """This dataset, if any of its runs converged (else there is nothing to learn)."""
        if not any(r.get("iterations") is not None for r in self.runs):
            raise RuntimeError("no training run converged: nothing to learn from")
        return self


def _empty_columns() -> tuple[np.ndarray, ...]:
    """Columns run, step, f, c, n, label of a dataset without samples."""
    ints = np.zeros(0, dtype=np.int64)
    return ints, ints, np.zeros((0, 6)), np.zeros((0, 7)), ints, ints


@dataclass
class TrainingData:
    """The training runs, split by run; ``key`` identifies the dataset in the cache, ``split``
    how it was divided (:attr:`models_key`, for the caches of models trained on it)."""

    train: Dataset
    validation: Dataset
    test: Dataset
    key: str
    #: convergence thresholds of the labels (see :func:`thresholds`)
    thresholds: np.ndarray
    #: iteration budget of a training run: what a failed transition is known to waste
    budget: int = 0
    split: str = ""

    @property
    def models_key(self) -> str:
        """The dataset and its split: what a model trained on ``train`` depends on."""
        return f"{self.key} ({self.split})" if self.split else self.key

    def cross_validation(self, k: int, validation: float, seed: int) -> list[TrainingData]:
        """The ``k`` folds of a cross-validation by run: each holds out one fold of the runs
        as its test set and splits the others into train and validation (``validation`` of
        all runs); each has its own cache key, so its models are cached like the main ones."""
        if k < 2:
            raise ValueError(f"{k} folds; allowed: 2 or more")
        every = Dataset.concat([self.train, self.validation, self.test])
        converged = len(np.unique(every.run[~every.censored]))
        if converged < 3 * k:
            raise ValueError(
                f"{k} folds need at least {3 * k} converged training runs and the data has "
                f"{converged}; use fewer folds (at least 2) or more training.runs"
            )
        rest_validation = validation * k / (k - 1)
        out = []
        for i, fold in enumerate(every.folds(k, seed)):
            held = np.isin(every.run, fold)
            try:
                train, val, _ = every.subset(~held).split(rest_validation, 0.0, seed)
            except ValueError:
                raise ValueError(
                    f"{k} folds leave too few converged runs outside a fold for a validation "
                    f"fraction of {validation:g}; use fewer folds or more training.runs"
                ) from None
            split = f"fold {i + 1} of {k}, validation {validation:g}, seed {seed}"
            out.append(
                TrainingData(
                    train, val, every.subset(held), self.key, self.thresholds, self.budget, split
                )
            )
        return out

    @property
    def ranges(self) -> np.ndarray:
        """Maximum |f_i| over the training samples: the normalisation of eq. 4."""
        return np.maximum(np.abs(self.train.f).max(axis=0), 1e-12)


_VIEWS: dict[str, dict[str, ReferenceView]] = {}


def worker_views(paths: dict[str, str]) -> dict[str, ReferenceView]:
    """The reference views of ``paths`` (id -> cache file), loaded once per process."""
    key = digest(paths)
    if key not in _VIEWS:
        _VIEWS[key] = {vid: load_view(Path(p)) for vid, p in paths.items()}
    return _VIEWS[key]


def _draw_start(rig: Rig, job: tuple[int, TrainingDesign, dict[str, str]]) -> dict[str, Any]:
    """A random start and a target view sharing >= n_min features with it."""
    run_id, design, paths = job
    usable = [v for v in worker_views(paths).values() if np.all(np.isfinite(v.interaction))]
    positions = np.array([v.pose[:3, 3] for v in usable])
    rng = np.random.default_rng([design.seed, run_id])
    n_min = design.transition.criteria.n_min
    sim = rig.sim
    grid = sim.reference_grid()
    wd = sim.working_distance
    for _ in range(design.attempts):
        if design.starts == "views":
            view = grid[int(rng.integers(len(grid)))]
            pose = view.pose @ random_perturbation(
                rng,
                rng.uniform(0.0, design.spread_translation) * wd,
                rng.uniform(0.0, design.spread_rotation_deg),
            )
        else:
            pose = sim.random_pose(rng)
        sim.set_pose(pose)
        features = rig.extractor.detect(sim.render())
        near = np.argsort(np.linalg.norm(positions - pose[:3, 3], axis=1))
        near = near[: design.candidates] if design.candidates > 0 else near
        matched = [rig.matcher.match(usable[i].features, features) for i in near]
        ok = [(usable[i], m) for i, m in zip(near, matched, strict=True) if len(m) >= n_min]
        if ok:
            target, m = ok[int(rng.integers(len(ok)))]
            e0 = feature_error(m, rig.max_points)
            return {"run": run_id, "pose": pose.tolist(), "target": target.id, "e0": e0.tolist()}
    return {"run": run_id, "pose": None, "target": None, "e0": None}


def design_key(design: TrainingDesign) -> dict[str, Any]:
    """The settings of ``design`` that change its runs: the spread about a view only matters
    for starts near the views."""
    key = asdict(design)
    if design.starts == "scene":
        del key["spread_translation"], key["spread_rotation_deg"]
    return key


def draw_starts(
    rig: Rig, view_paths: dict[str, Path], design: TrainingDesign, cache: Cache, workers: int
) -> list[dict[str, Any]]:
    """The start pose, target view and initial feature error of every training run (cached)."""
    key = digest(FORMAT, rig.view_key(), design_key(design), sorted(view_paths))
    paths = {vid: str(p) for vid, p in view_paths.items()}

    def build(tmp: Path) -> None:
        jobs = [(i, design, paths) for i in range(design.runs)]
        starts = parallel_map(rig.cfg, _draw_start, jobs, workers, "training starts", rig=rig)
        tmp.write_text(json.dumps(starts))

    return cache.get_or_build("datasets", key, ".starts.json", build, read_starts)


#: the keys of one training start in ``.starts.json``
START_KEYS = frozenset({"run", "pose", "target", "e0"})


def read_starts(path: Path) -> list[dict[str, Any]]:
    """The training starts of a ``.starts.json``; ``ValueError`` for any other layout (a
    foreign or older file is then a cache miss, not a traceback later)."""
    starts = json.loads(path.read_text())
    if not isinstance(starts, list) or not all(
        isinstance(s, dict) and set(s) == START_KEYS for s in starts
    ):
        raise ValueError(
            f"{path.name}: not a list of training starts ({', '.join(sorted(START_KEYS))})"
        )
    return starts


def thresholds(starts: list[dict[str, Any]], ratio: float) -> np.ndarray:
    """Convergence thresholds of the training transitions (section III-B): ``ratio`` (10%) of
    the average initial value of each feature error over the runs. One threshold per feature
    for all runs, so the iterations still needed depend on the current error alone, not on
    where a run happened to start."""
    e0 = np.array([s["e0"] for s in starts if s["e0"] is not None])
    if len(e0) == 0:
        raise RuntimeError("no training run found a target view with enough shared features")
    return ratio * np.abs(e0).mean(axis=0)


def _one_run(rig: Rig, job: tuple[dict, TransitionSettings, dict[str, str]]) -> tuple[int, Any]:
    start, transition, paths = job
    if start["target"] is None:
        return start["run"], None
    rig.sim.set_pose(np.array(start["pose"]))
    view = worker_views(paths)[start["target"]]
    return start["run"], run_transition(rig, view, rig.sim.save_state(), transition)


def dataset_key(rig: Rig, view_paths: dict[str, Path], design: TrainingDesign) -> str:
    """Every setting that changes the dataset: the views (scene, extractor, matcher), the
    controller, the parts of the stop rule a transition uses, the training design."""
    used = rig.stop.transition_key()
    return digest(
        FORMAT, rig.view_key(), rig.controller_key(), used, design_key(design), sorted(view_paths)
    )


def labelled_transition(starts: list[dict[str, Any]], design: TrainingDesign) -> TransitionSettings:
    """The transition rule of ``design``'s runs: convergence at the thresholds of all its
    ``starts`` (so every run, and every shard of the runs, labels by the same rule)."""
    tau = thresholds(starts, design.transition.ratio)
    return replace(design.transition, thresholds=tuple(tau.tolist()))


def run_all(
    rig: Rig,
    view_paths: dict[str, Path],
    starts: list[dict[str, Any]],
    transition: TransitionSettings,
    workers: int,
) -> Dataset:
    """The samples of the training runs from ``starts`` (any share of them), over
    ``workers`` processes; the rig's simulator is left as it was."""
    paths = {vid: str(p) for vid, p in view_paths.items()}
    jobs = [(start, transition, paths) for start in starts]
    saved = rig.sim.save_state()
    traces = parallel_map(rig.cfg, _one_run, jobs, workers, "training runs", rig=rig)
    rig.sim.restore_state(saved)
    return Dataset.of_runs(traces, transition.max_iterations + 1)


def collect(
    rig: Rig,
    view_paths: dict[str, Path],
    design: TrainingDesign,
    cache: Cache,
    workers: int,
) -> tuple[Dataset, str, np.ndarray]:
    """The dataset of ``design`` (from the cache when its settings match), its cache key and the
    convergence thresholds its labels were computed with. When the cache holds shards of it
    (:mod:`framework.shards`), they are joined instead of running the training runs here."""
    from framework.shards import stored_shards  # shards are built from this module's parts

    starts = draw_starts(rig, view_paths, design, cache, workers)
    transition = labelled_transition(starts, design)
    key = dataset_key(rig, view_paths, design)

    built = False

    def build(tmp: Path) -> None:
        nonlocal built
        dataset = stored_shards(cache, key, design.runs)
        if dataset is None:
            dataset = _in_blocks(
                starts, cache, key, lambda mine: run_all(rig, view_paths, mine, transition, workers)
            )
        dataset.checked().save(tmp)
        built = True

    dataset = cache.get_or_build("datasets", key, ".npz", build, Dataset.load)
    if built:  # the whole is cached now: its blocks are not needed
        for block in cache.path("datasets", key, ".npz").parent.glob(f"{key}.block-*"):
            block.unlink(missing_ok=True)
    return dataset, key, np.array(transition.thresholds)


#: training runs collected (and cached) at a time, so that an interrupted collection goes on
#: from its last complete block when it is run again
BLOCK_RUNS = 100


def _in_blocks(
    starts: list[dict[str, Any]], cache: Cache, key: str, run: Callable[[list], Dataset]
) -> Dataset:
    """The samples of every run from ``starts`` by ``run`` (a share of them at a time),
    :data:`BLOCK_RUNS` at a time, each block cached as it completes (``KEY.block-k-of-K``):
    the 800 runs of a study stopped after 430 keep 400 of them. Joined in run order, the
    blocks are the dataset one collection makes."""
    from framework.shards import share  # the blocks are contiguous, as shards are

    count = max(1, -(-len(starts) // BLOCK_RUNS))
    parts = []
    for k in range(count):
        ids = share(len(starts), k, count)

        def build(tmp: Path, mine: list[dict[str, Any]] = starts[ids.start : ids.stop]) -> None:
            run(mine).save(tmp)

        name = f"{key}.block-{k}-of-{count}"
        parts.append(cache.get_or_build("datasets", name, ".npz", build, Dataset.load))
    return parts[0] if count == 1 else Dataset.join(parts)


def training_data(
    rig: Rig,
    view_paths: dict[str, Path],
    design: TrainingDesign,
    split: tuple[float, float],
    cache: Cache,
    workers: int,
) -> TrainingData:
    """The dataset of ``design``, split by run into train / validation / test with the
    ``split`` fractions (validation, test)."""
    dataset, key, tau = collect(rig, view_paths, design, cache, workers)
    try:
        train, validation, test = dataset.split(split[0], split[1], design.seed)
    except ValueError as exc:  # the user's number of runs: one line, the runs stay cached
        raise ConfigError(
            f"training.runs: {design.runs} ({exc} into training, validation "
            f"{split[0]:g} and test {split[1]:g}); allowed: more runs"
        ) from None
    how = f"validation {split[0]:g}, test {split[1]:g}, seed {design.seed}"
    return TrainingData(train, validation, test, key, tau, design.transition.max_iterations, how)

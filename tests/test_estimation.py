"""Time-to-convergence estimation on small real data: training runs on a coarse globe grid,
the split by run, the cache, the learned models, their safe storage, and the oracle."""

from __future__ import annotations

import json
import pickle
import re

import numpy as np
import pytest
import torch
from conftest import compose_config

import framework.dataset as dataset_module
from framework.cache import Cache
from framework.dataset import Dataset, draw_starts
from framework.errors import ConfigError, UserError
from framework.estimator import Start
from framework.noise_ceiling import CeilingSettings, Probe, noise_ceiling, probe_labels
from framework.planning import build_estimator, build_graph
from framework.registry import load_registry
from framework.rig import Rig
from framework.schema import validate
from framework.strategy import Navigation
from framework.study import figure_model
from framework.teach_in import load_view, teach, teach_paths
from framework.training import Training, training_design
from framework.transition import Trace, run_transition
from plugins.estimators.mlp import FORMAT, MLPConfig, MLPEstimator, create

SMALL = [
    "+experiment=sphere_cost",
    "simulator.lat_step_deg=45",
    "simulator.lon_step_deg=45",
    "training.runs=16",
    "workers=2",
    # on a few hundred samples early stopping rarely fires: cap the study's 12 network fits
    "estimator.max_epochs=200",
]


@pytest.fixture(scope="module")
def small(cache_dir):
    cfg = validate(compose_config([*SMALL, f"cache_dir={cache_dir}"]))
    rig = Rig.build(cfg)
    data = Training(cfg, rig, Cache(cache_dir)).data
    yield cfg, rig, data
    rig.close()


def test_split_is_by_run(small):
    _, _, data = small
    parts = [set(np.unique(d.run)) for d in (data.train, data.validation, data.test)]
    assert all(parts)
    assert not (parts[0] & parts[1] or parts[0] & parts[2] or parts[1] & parts[2])


def test_labels_count_down_to_convergence_or_to_the_end_of_the_budget(small):
    cfg, _, data = small
    budget = cfg.training.max_iterations + 1
    for d in (data.train, data.test):
        for run in np.unique(d.run):
            mine = d.run == run
            labels, steps = d.label[mine], d.step[mine]
            if d.censored[mine].all():
                np.testing.assert_array_equal(labels, budget - steps)  # a lower bound
            else:
                np.testing.assert_array_equal(labels, labels[0] - steps)
                assert labels[-1] == 0
    assert (~data.train.censored).any()


def test_split_keeps_the_share_of_failed_runs():
    runs = np.repeat(np.arange(40), 3)
    failed = np.repeat(np.arange(40) % 4 == 0, 3)  # 10 of 40 runs fail
    ds = Dataset(
        runs,
        np.tile(np.arange(3), 40),
        np.zeros((120, 6)),
        np.zeros((120, 7)),
        np.full(120, 9),
        np.ones(120),
        [],
        failed,
    )
    train, validation, test = ds.split(0.2, 0.2, seed=1)
    for part, n_runs, n_failed in ((train, 24, 6), (validation, 8, 2), (test, 8, 2)):
        assert len(np.unique(part.run)) == n_runs
        assert len(np.unique(part.run[part.censored])) == n_failed


def test_too_few_training_runs_are_one_line_naming_the_setting(monkeypatch):
    """training.runs=10 with three of them converging: no traceback after the runs, a
    ConfigError that says which setting to raise (the runs stay cached)."""
    from framework import dataset as dataset_module
    from framework.dataset import TrainingDesign, training_data
    from framework.errors import ConfigError

    three = Dataset(
        np.repeat(np.arange(10), 2),
        np.tile(np.arange(2), 10),
        np.zeros((20, 6)),
        np.zeros((20, 7)),
        np.full(20, 9),
        np.ones(20),
        [],
        np.repeat(np.arange(10) >= 3, 2),  # 3 of 10 runs converge
    )
    monkeypatch.setattr(dataset_module, "collect", lambda *a, **k: (three, "key", np.ones(6)))
    with pytest.raises(ConfigError, match=r"^training\.runs: 10 \(3 converged runs are too few"):
        training_data(None, {}, TrainingDesign(runs=10), (0.15, 0.25), None, 1)


def test_second_collection_comes_from_the_cache_and_keys_follow_the_settings(
    small, cache_dir, monkeypatch
):
    cfg, rig, data = small

    def no_work(*args, **kwargs):
        raise AssertionError("the cached dataset was built again")

    monkeypatch.setattr(dataset_module, "parallel_map", no_work)
    again = Training(cfg, rig, Cache(cache_dir)).data
    assert again.key == data.key
    np.testing.assert_array_equal(again.train.label, data.train.label)
    paths = {v.id: None for v in rig.sim.reference_grid()}
    dataset_key = dataset_module.dataset_key(rig, paths, training_design(cfg))
    assert dataset_key == data.key
    for change in ("training.seed=7", "training.runs=17", "training.convergence_ratio=0.2"):
        other = validate(compose_config([*SMALL, f"cache_dir={cache_dir}", change]))
        assert dataset_module.dataset_key(rig, paths, training_design(other)) != dataset_key, change
    assert cfg.training.starts == "scene"  # then the spread about a view changes nothing
    same = validate(compose_config([*SMALL, "training.spread_translation=0.1"]))
    assert dataset_module.dataset_key(rig, paths, training_design(same)) == dataset_key
    near = validate(compose_config([*SMALL, "training.starts=views"]))
    assert dataset_module.dataset_key(rig, paths, training_design(near)) != dataset_key
    slower = validate(compose_config([*SMALL, f"cache_dir={cache_dir}", "controller.gain=0.2"]))
    with Rig.build(slower) as other_rig:
        assert dataset_module.dataset_key(other_rig, paths, training_design(cfg)) != dataset_key


def test_mlp_beats_a_constant_predictor_on_held_out_runs(small, cache_dir):
    _, _, data = small
    registry = load_registry()
    mlp = registry.create(
        "estimator", {"name": "mlp", "inputs": "f+c"}, training=lambda: data, cache=None
    )
    train, test = data.train.converged(), data.test.converged()
    constant = train.label.mean()
    rmse_mlp = np.sqrt(np.mean((mlp.estimate(test.f, test.c).time - test.label) ** 2))
    rmse_constant = np.sqrt(np.mean((constant - test.label) ** 2))
    assert rmse_mlp < 0.9 * rmse_constant


def test_at_a_views_pose_the_online_estimate_is_the_edges_estimate(small, cache_dir):
    """Section III-C.2: the potential reference views' time to convergence is estimated "in
    the same way as for the initial generation of the graph": a camera at view a's pose costs
    the candidate b as the view graph costs its edge a -> b, so cost-to-go and online costs
    are one currency."""
    cfg, rig, _ = small
    registry, cache = load_registry(), Cache(cache_dir)
    grid = rig.sim.reference_grid()
    cfg.task.goal = grid[len(grid) // 2].id
    views = teach(rig, grid, cache)
    estimator = build_estimator(cfg, registry, rig, views, cache)
    graph = build_graph(cfg, rig, views, estimator, cfg.task.goal, cache)
    nav = Navigation(
        views,
        cfg.task.goal,
        rig.extractor.detect(rig.loop.camera()),
        lambda features, vid: rig.matcher.match(views[vid].features, features),
        rig.sim.intrinsics,
        cfg.criteria,
        graph,
        estimator,
        rig.sim.save_state,
        rig.max_points,
    )
    edges = list(graph.estimates)[:: max(len(graph.estimates) // 12, 1)]
    assert len(edges) >= 6
    online, costed = [], []
    for a, b in edges:  # every candidate edge, those the estimator rules out (inf) too
        rig.sim.set_pose(views[a].pose)
        (candidate,) = nav.candidates(rig.extractor.detect(rig.loop.camera()), [b])
        online.append(candidate.cost)
        costed.append(graph.estimates[a, b][2])
    np.testing.assert_allclose(online, costed, rtol=1e-6)


def test_a_coasting_step_is_no_sample_but_counts_in_the_labels():
    f, c = np.arange(30, dtype=float).reshape(5, 6), np.zeros((5, 7))
    f[2] = c[2] = np.nan  # step 2: a dropout the camera coasted through (stop.coast)
    trace = Trace("v", f, c, np.array([20, 20, 1, 20, 20]), 4, "converged")
    data = Dataset.of_runs([(0, trace)], 80)
    assert data.step.tolist() == [0, 1, 3, 4]
    assert data.label.tolist() == [4, 3, 1, 0]  # the iterations still to go, dropout included
    assert np.isfinite(data.f).all() and np.isfinite(data.c).all()


def synthetic_data(seed: int = 0, runs: int = 100):
    """Runs whose time is set by f_x and whose success by the match-count criterion C_n:
    runs with C_n below 0.3 are lost."""
    from framework.dataset import TrainingData

    rng = np.random.default_rng(seed)
    parts = []
    for run in range(runs):
        steps = np.arange(10)
        fx = rng.uniform(0.2, 1.0) * 0.8**steps
        c = np.tile(rng.uniform(0, 1, size=7), (10, 1))
        f = np.zeros((10, 6))
        f[:, 0] = fx
        label = np.ceil(np.log(fx / 0.02) / -np.log(0.8))
        failed = np.full(10, c[0, 0] < 0.3)
        parts.append(Dataset(np.full(10, run), steps, f, c, np.full(10, 20), label, [], failed))
    ds = Dataset.concat(parts)
    return TrainingData(*ds.split(0.15, 0.25, seed), "synthetic", np.full(6, 0.02), 30)


@pytest.mark.parametrize("name", ["mlp", "linear"])
def test_success_model_tells_failing_transitions_and_makes_them_expensive(name):
    data = synthetic_data()
    model = load_registry().create(
        "estimator", {"name": name, "inputs": "f+c"}, training=lambda: data, cache=None
    )
    test = data.test
    est = model.estimate(test.f, test.c)
    assert np.mean((est.success >= 0.5) == ~test.censored) > 0.85  # 72% converge
    cost = model.predict(test.f, test.c)
    # a transition predicted to fail costs more than one predicted to converge, at equal time
    assert np.median(cost[test.censored]) > 2 * np.median(cost[~test.censored])


def test_cross_validation_holds_every_run_out_exactly_once():
    data = synthetic_data(runs=40)
    folds = data.cross_validation(4, 0.15, seed=0)
    every = set(
        np.unique(np.concatenate([d.run for d in (data.train, data.validation, data.test)]))
    )
    held = [set(np.unique(fold.test.run)) for fold in folds]
    assert set().union(*held) == every and sum(map(len, held)) == len(every)
    for fold, test_runs in zip(folds, held, strict=True):
        train, val = set(np.unique(fold.train.run)), set(np.unique(fold.validation.run))
        assert train and val and not (train & val or train & test_runs or val & test_runs)
        assert fold.test.censored.any() and (~fold.test.censored).any()  # both kinds held out
    # each fold's models are cached apart, and apart from the main split's; the same folds
    # again have the same keys, another validation fraction other ones
    keys = [fold.models_key for fold in folds]
    assert len({*keys, data.models_key}) == 5
    assert [f.models_key for f in data.cross_validation(4, 0.15, seed=0)] == keys
    assert not {f.models_key for f in data.cross_validation(4, 0.3, seed=0)} & set(keys)
    sizes = [len(np.unique(fold.test.run)) for fold in folds]
    assert max(sizes) - min(sizes) <= 1
    with pytest.raises(ValueError, match="4 folds need at least 12 converged training runs"):
        synthetic_data(runs=10).cross_validation(4, 0.15, seed=0)


def test_cross_validated_r_predicts_every_held_out_run(tmp_path):
    from framework.study import run_study

    data = synthetic_data(runs=60)
    folds = data.cross_validation(3, 0.15, seed=0)
    report = run_study(
        load_registry(), ["linear:f", "mlp:f"], {"name": "mlp"}, data, tmp_path, {}, folds
    )
    assert report["folds"] == 3
    for row in report["table2"]:
        # the cost is a function of f_x: predicted on every held-out fold, not one lucky split
        assert len(row["r_cv_folds"]) == 3 and min(row["r_cv_folds"]) > 0.8
        assert row["r_cv"] > 0.85 and row["rmse_cv_iterations"] < 3.0
    # without folds: the one held-out split only
    single = run_study(load_registry(), ["linear:f"], {"name": "mlp"}, data, tmp_path, {})
    assert single["folds"] == 0 and "r_cv" not in single["table2"][0]
    assert single["table2"][0]["r_test"] == report["table2"][0]["r_test"]


def test_expected_cost_counts_the_failed_attempts():
    from framework.estimator import Estimate

    est = Estimate(np.array([10.0, 10.0, 10.0]), np.array([1.0, 0.5, 0.0]), failure_cost=80.0)
    # p = 0.5: one failed attempt (80 iterations) expected before the success (10)
    np.testing.assert_array_equal(est.expected, [10.0, 90.0, np.inf])


@pytest.mark.parametrize(("target", "activation"), [("iterations", "relu"), ("log1p", "tanh")])
def test_model_file_round_trip_and_safe_loading(small, tmp_path, target, activation):
    _, _, data = small
    model = MLPEstimator.fit(MLPConfig(max_epochs=300, target=target, activation=activation), data)
    path = tmp_path / "model.pt"
    model.save(path)
    loaded = MLPEstimator.load(path)
    assert loaded.target == target and loaded.activation == activation
    assert type(loaded.net[1]).__name__ == {"relu": "ReLU", "tanh": "Tanh"}[activation]
    a, b = loaded.estimate(data.test.f, data.test.c), model.estimate(data.test.f, data.test.c)
    np.testing.assert_allclose(a.time, b.time)
    np.testing.assert_allclose(a.success, b.success)
    # another format version: a clear error, not a crash
    state = torch.load(path, weights_only=True)
    state["format"] = 99
    torch.save(state, tmp_path / "future.pt")
    with pytest.raises(UserError, match=rf"has format 99, this version reads format {FORMAT}"):
        MLPEstimator.load(tmp_path / "future.pt")
    # a file that would run code when unpickled is refused
    (tmp_path / "evil.pt").write_bytes(pickle.dumps(Evil()))
    with pytest.raises(UserError, match="cannot be read safely"):
        MLPEstimator.load(tmp_path / "evil.pt")


@pytest.mark.parametrize(
    ("setting", "message"),
    [
        ({"target": "log"}, "estimator.target: 'log'; allowed: iterations, log1p"),
        ({"activation": "gelu"}, "estimator.activation: 'gelu'; allowed: relu, tanh, sigmoid"),
        ({"batch_size": -1}, "estimator.batch_size: -1; allowed: 0 (every sample) or more"),
        ({"hidden": 0}, "estimator.hidden: 0; allowed: 1 or more"),
        ({"learning_rate": 0.0}, "estimator.learning_rate: 0.0; allowed: a finite number > 0"),
        ({"learning_rate": float("inf")}, "estimator.learning_rate: inf; allowed: a finite"),
        ({"weight_decay": float("nan")}, "estimator.weight_decay: nan; allowed: a finite"),
        ({"weight_decay": -1.0}, "estimator.weight_decay: -1.0; allowed: a finite number >= 0"),
        ({"inputs": "c"}, "estimator.inputs: 'c'; allowed: f, f+c"),
    ],
)
def test_mlp_refuses_a_bad_setting_before_training(setting, message):
    def training():
        raise AssertionError("no training data may be needed to refuse the config")

    with pytest.raises(ConfigError, match=re.escape(message)):
        create(MLPConfig(**setting), training)


def test_bad_estimator_setting_is_one_line_before_anything_is_built(cli, tmp_path):
    out = tmp_path / "run"
    proc = cli(
        "run", "+experiment=sphere_local", "estimator.activation=gelu", f"hydra.run.dir={out}"
    )
    assert proc.returncode == 2
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("error: estimator.activation: 'gelu'; allowed: relu"), proc.stderr
    assert "Traceback" not in proc.stderr and "teach-in" not in proc.stderr
    assert json.loads((out / "result.json").read_text())["status"] == "error"


def test_mlp_training_is_reproducible_by_seed_and_batches_change_it():
    data = synthetic_data(runs=40)
    test = data.test

    def fit(seed=0, batch_size=16):
        cfg = MLPConfig(batch_size=batch_size, max_epochs=20, seed=seed)
        return MLPEstimator.fit(cfg, data).estimate(test.f, test.c).time

    first = fit()
    np.testing.assert_array_equal(first, fit())
    assert not np.array_equal(first, fit(seed=1))
    assert not np.array_equal(first, fit(batch_size=0))  # one step per epoch: another model


class Evil:
    def __reduce__(self):
        return (print, ("this must never run",))


def test_oracle_equals_the_iterations_of_running_the_transition(small, cache_dir):
    cfg, rig, data = small
    cache = Cache(cache_dir)
    grid = rig.sim.reference_grid()
    views = teach(rig, grid, cache)
    transition = Training(cfg, rig, cache).transition()
    assert transition.thresholds is not None
    # the training runs' own starts, and the iterations their recorded transitions took
    starts = draw_starts(rig, teach_paths(rig, grid, cache, 1), training_design(cfg), cache, 1)
    run = next(r for r in data.train.runs if r["status"] == "converged" and r["iterations"] > 1)
    start = next(s for s in starts if s["run"] == run["run"])
    rig.sim.set_pose(np.array(start["pose"]))
    state = rig.sim.save_state()
    rig.sim.set_pose(views[start["target"]].pose)  # somewhere else: the oracle must restore it
    before = rig.sim.get_pose()
    for inputs in ("f", "f+c"):  # a sweep may set inputs for every estimator: same answer
        oracle = load_registry().create(
            "estimator",
            {"name": "oracle", "inputs": inputs},
            rig=rig,
            views=views,
            transition=transition,
        )
        estimate = oracle.estimate(
            np.zeros((1, 6)), np.zeros((1, 7)), [Start(state, start["target"])]
        )
        np.testing.assert_array_equal(rig.sim.get_pose(), before)
        assert estimate.time[0] == run["iterations"] and estimate.success[0] == 1.0
    # a transition that fails (here: within a budget of one iteration) costs inf
    short = load_registry().create(
        "estimator",
        {"name": "oracle", "max_iterations": 1},
        rig=rig,
        views=views,
        transition=transition,
    )
    cost = short.predict(np.zeros((1, 6)), np.zeros((1, 7)), [Start(state, start["target"])])
    assert cost[0] == np.inf


@pytest.mark.parametrize(
    "setting, allowed",
    [({"inputs": "c"}, r"allowed: f, f\+c"), ({"max_iterations": -1}, "allowed: 0")],
)
def test_oracle_refuses_bad_settings(setting, allowed):
    with pytest.raises(ConfigError, match=allowed):
        load_registry().settings("estimator", {"name": "oracle", **setting})


def test_study_writes_tables_and_figure_and_reuses_the_cache(cli, cache_dir, tmp_path, small):
    out = tmp_path / "study"
    proc = cli("run", *SMALL, "study.folds=2", f"cache_dir={cache_dir}", f"hydra.run.dir={out}")
    assert proc.returncode == 0, proc.stderr
    assert "training runs" not in proc.stderr  # the module fixture collected them already
    report = json.loads((out / "estimator_report.json").read_text())
    assert {"df_x", "f_hat", "C", "C_n", "E_u", "sigma_v"} <= set(report["table1"])
    rows = {(r["model"], r["inputs"]): r for r in report["table2"]}
    assert set(rows) == {("mlp", "f"), ("mlp", "f+c"), ("linear", "f"), ("linear", "f+c")}
    for row in rows.values():
        assert {"rmse_train", "rmse_test", "r_test", "success_accuracy", "success_auc"} <= set(row)
        assert len(row["r_cv_folds"]) == 2 and -1.0 <= row["r_cv"] <= 1.0
    assert (out / "fig3_estimates.png").stat().st_size > 10_000
    assert json.loads((out / "result.json").read_text())["status"] == "completed"
    # a second study reads every network (main split and folds) from the cache
    models = {p: p.stat().st_mtime_ns for p in (cache_dir / "models").glob("*.pt")}
    again = tmp_path / "again"
    proc = cli("run", *SMALL, "study.folds=2", f"cache_dir={cache_dir}", f"hydra.run.dir={again}")
    assert proc.returncode == 0, proc.stderr
    assert {p: p.stat().st_mtime_ns for p in (cache_dir / "models").glob("*.pt")} == models
    assert json.loads((again / "estimator_report.json").read_text())["table2"] == report["table2"]


def test_cached_network_is_keyed_by_its_settings(small, tmp_path):
    _, _, data = small
    cache = Cache(tmp_path / "cache")
    fast = MLPConfig(max_epochs=30)
    first = create(fast, lambda: data, cache)
    (stored,) = (tmp_path / "cache" / "models").glob("*.pt")
    again = create(fast, lambda: data, cache)  # read back, not retrained
    assert list((tmp_path / "cache" / "models").glob("*.pt")) == [stored]
    test = data.test.converged()
    np.testing.assert_array_equal(
        first.estimate(test.f, test.c).time, again.estimate(test.f, test.c).time
    )
    create(MLPConfig(max_epochs=30, hidden=8), lambda: data, cache)  # another network, another file
    assert len(list((tmp_path / "cache" / "models").glob("*.pt"))) == 2


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("study.folds=1", "error: study.folds: 1; allowed: 0 (none) or 2 and more"),
        ("study.folds=50", "error: study.folds: 50 folds need at least 150 converged training"),
        ("training.test_fraction=0", "error: training.test_fraction: 0; the study needs held-out"),
        ("study.ceiling.probes=-1", "error: study.ceiling.probes: -1; allowed: 0 (no ceiling) or"),
        ("study.ceiling.runs=-2", "error: study.ceiling.runs: -2; allowed: 0 (every converged"),
        ("study.ceiling.rotation_deg=nan", "error: study.ceiling.rotation_deg: nan; allowed: a"),
    ],
)
def test_bad_study_split_is_one_clear_line(cli, cache_dir, tmp_path, small, override, message):
    out = tmp_path / "study"
    proc = cli("run", *SMALL, override, f"cache_dir={cache_dir}", f"hydra.run.dir={out}")
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1].startswith(message), proc.stderr
    assert "Traceback" not in proc.stderr
    assert json.loads((out / "result.json").read_text())["status"] == "error"


def test_noise_ceiling_is_one_for_exact_labels_and_falls_with_their_noise():
    """r_max = sqrt(1 - E[Var(y | state)] / Var(y)), the variance from pairs (T' - T)^2 / 2,
    each probe weighted by its run's samples."""
    runs = [{"run": 0, "status": "converged", "iterations": 3}]
    runs += [{"run": 1, "status": "converged", "iterations": 7}]
    label = np.concatenate([3 - np.arange(4), 7 - np.arange(8)])
    run = np.concatenate([np.zeros(4, int), np.ones(8, int)])
    data = Dataset(run, np.zeros(12, int), np.zeros((12, 6)), np.zeros((12, 7)), run, label, runs)
    exact = [Probe(0, 1, 3, 3), Probe(1, 5, 7, 7)]
    assert noise_ceiling(exact, data)["r"] == 1.0
    noisy = [Probe(0, 1, 3, 5), Probe(1, 5, 7, 6), Probe(1, 2, 7, None)]
    out = noise_ceiling(noisy, data)
    noise = (4 * 4 / 2 + 8 * 1 / 2) / 12  # run 0: (5-3)^2/2, 4 samples; run 1: 8 samples
    assert out["r"] == pytest.approx(np.sqrt(1 - noise / np.var(label)))
    assert (out["failed_probes"], out["probes"], out["runs"]) == (1, 3, 2)


def test_replays_without_a_disturbance_repeat_the_run_exactly(small, cache_dir):
    """The probes replay the recorded transition: with a zero disturbance every replay takes
    the run's own iterations (the simulator and the loop are deterministic), so r_max is 1."""
    cfg, rig, data = small
    cache = Cache(cache_dir)
    paths = teach_paths(rig, rig.sim.reference_grid(), cache)
    starts = draw_starts(rig, paths, training_design(cfg), cache, 1)
    every = Dataset.concat([data.train, data.validation, data.test])
    settings = CeilingSettings(probes=1, translation=0.0, rotation_deg=0.0, runs=2)
    transition = Training(cfg, rig, cache).transition()
    probes = probe_labels(rig, paths, starts, transition, every, "zero", settings, cache, 1)
    assert len(probes) == 2 and all(p.replayed == p.iterations for p in probes)
    assert noise_ceiling(probes, every)["r"] == 1.0


def test_a_disturbance_moves_the_camera_at_its_step_and_not_before(small, cache_dir):
    cfg, rig, data = small
    cache = Cache(cache_dir)
    paths = teach_paths(rig, rig.sim.reference_grid(), cache)
    starts = draw_starts(rig, paths, training_design(cfg), cache, 1)
    transition = Training(cfg, rig, cache).transition()
    run = next(r for r in data.train.runs if r["status"] == "converged" and r["iterations"] > 2)
    start = next(s for s in starts if s["run"] == run["run"])
    view = load_view(paths[start["target"]])
    rig.sim.set_pose(np.array(start["pose"]))
    state = rig.sim.save_state()
    plain = run_transition(rig, view, state, transition)
    shift = np.eye(4)
    shift[0, 3] = 0.05 * rig.sim.working_distance
    moved = run_transition(rig, view, state, transition, disturbance=(2, shift))
    np.testing.assert_array_equal(moved.f[:2], plain.f[:2])
    assert not np.allclose(moved.f[2], plain.f[2])


def test_study_reports_the_label_noise_ceiling_and_reuses_its_replays(
    cli, cache_dir, tmp_path, small
):
    args = (*SMALL, "study.folds=0", "study.ceiling.probes=1", "study.ceiling.runs=2")
    reports = []
    for name in ("first", "second"):
        out = tmp_path / name
        proc = cli("run", *args, f"cache_dir={cache_dir}", f"hydra.run.dir={out}")
        assert proc.returncode == 0, proc.stderr
        assert "label-noise ceiling of r" in proc.stdout
        reports.append(json.loads((out / "estimator_report.json").read_text())["ceiling"])
        stored = sorted((cache_dir / "datasets").glob("*.probes.json"))
        if name == "first":
            first_stored = [(p, p.stat().st_mtime_ns) for p in stored]
    assert [(p, p.stat().st_mtime_ns) for p in stored] == first_stored  # read, not replayed
    assert reports[0] == reports[1]
    assert reports[0]["probes"] == 2 and reports[0]["settings"]["translation"] == 0.005


def test_fig3_shows_the_first_model_listed_with_both_inputs():
    assert figure_model(["mlp:f", "mlp:f+c", "linear:f", "linear:f+c"]) == "mlp"  # the default
    assert figure_model(["linear:f+c", "linear:f", "mlp:f", "mlp:f+c"]) == "linear"
    assert figure_model(["mlp:f", "linear:f"]) is None


def test_a_study_of_an_estimator_that_simulates_is_refused_by_what_it_requires():
    """The core asks the plugin what it needs (``requires``), never its name: the oracle, and
    any estimator of a user's that needs a simulator, cannot be scored on stored samples."""
    from framework.errors import ConfigError
    from framework.study import check_models

    registry = load_registry()
    check_models(["mlp:f+c", "linear:f"], registry)
    with pytest.raises(ConfigError, match=r"^study\.models: 'oracle:f': estimator 'oracle' simu"):
        check_models(["mlp:f", "oracle:f"], registry)
    with pytest.raises(ConfigError, match=r"^study\.models: empty; allowed: one or more"):
        check_models([], registry)


@pytest.mark.parametrize(
    ("time", "success", "failure_cost", "message"),
    [
        ([1.0, np.nan], [0.5, 0.5], 80.0, "a negative or NaN time for 1 of 2 transitions"),
        ([1.0, -3.0], [0.5, 0.5], 80.0, "a negative or NaN time for 1 of 2 transitions"),
        ([1.0, 2.0], [np.nan, 1.5], 80.0, "a success outside [0, 1] (or NaN) for 2 of 2"),
        ([1.0], [0.5], 80.0, "shapes (1,) and (1,) for 2 transitions"),
        ([1.0, 2.0], [0.5, 0.5], -1.0, "failure_cost -1.0"),
    ],
)
def test_an_estimate_no_planner_can_use_names_the_estimator(time, success, failure_cost, message):
    """NaN costs made every edge 'ruled out' (the user's goal 'cannot be reached'), and
    negative ones planned silently; both are the estimator's bug, said as such."""
    from framework.estimator import Estimate, EstimateError, checked

    class Broken:
        pass

    with pytest.raises(EstimateError, match=r"^estimator Broken returned .*" + re.escape(message)):
        checked(Estimate(np.array(time), np.array(success), failure_cost), 2, Broken())
    fine = Estimate(np.array([0.0, np.inf]), np.array([1.0, 0.0]), 80.0)
    assert checked(fine, 2, Broken()) is fine

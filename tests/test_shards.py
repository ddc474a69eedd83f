"""Training runs split into shards (framework/shards.py): the shards joined are the dataset one
process collects, the study on them gives the same numbers, and a missing shard or a bad
setting is one clear line."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import compose_config

import framework.dataset as dataset_module
from framework import planning
from framework.cache import Cache
from framework.dataset import Dataset
from framework.errors import ConfigError, UserError
from framework.navigate import task_views
from framework.planning import build_estimator, scene_overlaps
from framework.registry import load_registry
from framework.rig import Rig
from framework.schema import validate
from framework.shards import (
    EDGES,
    check_shardable,
    edges_key,
    shard_key,
    share,
    stored_edge_shards,
    stored_shards,
)
from framework.training import Training
from framework.transition import Trace

SMALL = [
    "+experiment=sphere_cost",
    "simulator.lat_step_deg=45",
    "simulator.lon_step_deg=45",
    "training.runs=8",
    "workers=2",
    "study.models=[linear:f,linear:f+c]",
    "study.folds=0",
]
COLUMNS = ("run", "step", "f", "c", "n", "label", "censored")


def _dataset(cfg, cache_dir):
    """The dataset of ``cfg`` as collected (in run order), and its split."""
    with Rig.build(cfg) as rig:
        data = Training(cfg, rig, Cache(cache_dir)).data
    return Dataset.load(cache_dir / "datasets" / f"{data.key}.npz"), data


def _forget(cache_dir, key: str, name: str = "") -> None:
    """Remove the dataset ``key`` (or its file ``key + name``) from the cache."""
    for path in (cache_dir / "datasets").glob(f"{key}{name or '.npz'}*"):
        path.unlink()


def test_joined_shards_are_the_one_process_dataset_and_give_its_study(
    run_task, cache_dir, monkeypatch
):
    cfg = validate(compose_config([*SMALL, f"cache_dir={cache_dir}"]))
    whole, data = _dataset(cfg, cache_dir)
    study, _ = run_task(SMALL, name="one_process")
    _forget(cache_dir, data.key)
    for index in (0, 1):
        result, _ = run_task([*SMALL, "shard.count=2", f"shard.index={index}"], f"shard{index}")
        ids = share(8, index, 2)
        assert result["shard"]["items"] == [ids.start, ids.stop], result
    assert not (cache_dir / "datasets" / f"{data.key}.npz").exists()  # shards only

    def no_runs(*args, **kwargs):
        raise AssertionError("training runs were collected again instead of joined")

    monkeypatch.setattr(dataset_module, "parallel_map", no_runs)
    joined, again = _dataset(cfg, cache_dir)
    assert again.key == data.key and (cache_dir / "datasets" / f"{data.key}.npz").is_file()
    assert joined.runs == whole.runs
    for column in COLUMNS:
        np.testing.assert_array_equal(getattr(joined, column), getattr(whole, column))
        assert getattr(joined, column).dtype == getattr(whole, column).dtype
    np.testing.assert_array_equal(again.thresholds, data.thresholds)
    joined_study, _ = run_task(SMALL, name="joined")
    assert json.dumps(joined_study["table2"]) == json.dumps(study["table2"])  # NaN == NaN

    # a missing shard: one line naming it, nothing collected in its place
    _forget(cache_dir, data.key)
    _forget(cache_dir, data.key, ".shard-1-of-2.npz")
    with pytest.raises(UserError, match=r"^training runs: shard\.index 1 of shard\.count 2 miss"):
        _dataset(cfg, cache_dir)
    assert not (cache_dir / "datasets" / f"{data.key}.npz").exists()


def test_an_interrupted_collection_goes_on_from_its_last_complete_block(cache_dir, monkeypatch):
    """Training runs are collected (and cached) a block at a time: stopped in its last
    block, a collection run again does only that block's runs, and the whole it joins is
    the dataset of one uninterrupted collection; the blocks go once the whole is cached."""
    cfg = validate(compose_config([*SMALL, f"cache_dir={cache_dir}"]))
    for shard in (cache_dir / "datasets").glob("*.shard-*"):
        shard.unlink()  # a test above leaves one of its shards (a missing one is its case)
    whole, data = _dataset(cfg, cache_dir)
    _forget(cache_dir, data.key)
    monkeypatch.setattr(dataset_module, "BLOCK_RUNS", 3)  # 8 runs: blocks of 2, 3 and 3
    real = dataset_module.run_all
    done: list[int] = []

    def stopped_in_the_last_block(rig, paths, starts, transition, workers):
        if len(done) == 2:
            raise KeyboardInterrupt
        done.append(len(starts))
        return real(rig, paths, starts, transition, workers)

    monkeypatch.setattr(dataset_module, "run_all", stopped_in_the_last_block)
    with pytest.raises(KeyboardInterrupt):
        _dataset(cfg, cache_dir)
    assert done == [2, 3] and not (cache_dir / "datasets" / f"{data.key}.npz").exists()
    done.clear()
    monkeypatch.setattr(dataset_module, "run_all", lambda *a: (done.append(len(a[2])), real(*a))[1])
    resumed, again = _dataset(cfg, cache_dir)
    assert done == [3]  # only the last block's runs
    assert again.key == data.key and resumed.runs == whole.runs
    for column in COLUMNS:
        np.testing.assert_array_equal(getattr(resumed, column), getattr(whole, column))
    assert not list((cache_dir / "datasets").glob(f"{data.key}.block-*"))


def _trace(run: int, steps: int, converged: bool) -> Trace:
    """A run of ``steps`` cycles whose feature errors are its id."""
    end, status = (steps - 1, "converged") if converged else (None, "lost")
    f = np.full((steps, 6), float(run))
    return Trace("v", f, np.zeros((steps, 7)), np.full(steps, 10), end, status)


def test_shards_join_from_the_complete_set_and_refuse_parts_that_do_not_add_up(tmp_path):
    traces = [(i, _trace(i, 2 + i % 3, i % 2 == 0)) for i in range(6)] + [(6, None)]
    whole = Dataset.of_runs(traces, 9)
    cache = Cache(tmp_path)

    def store(index: int, count: int) -> None:
        ids = share(len(traces), index, count)
        part = Dataset.of_runs(traces[ids.start : ids.stop], 9)
        key = shard_key("KEY", index, count)
        cache.get_or_build("datasets", key, ".npz", part.save, Dataset.load)

    for index in range(7):  # one run each; the last has no sample (no target)
        store(index, 7)
    store(1, 3)  # a partial set of another count: the complete one is joined
    joined = stored_shards(cache, "KEY", 7)
    assert joined.runs == whole.runs
    for column in COLUMNS:
        np.testing.assert_array_equal(getattr(joined, column), getattr(whole, column))
    assert stored_shards(cache, "OTHER", 7) is None  # no shards: the job collects them
    with pytest.raises(UserError, match=r"^training runs: the 7 shards of KEY .* do not add up"):
        stored_shards(cache, "KEY", 8)
    (tmp_path / "datasets" / f"{shard_key('KEY', 3, 7)}.npz").write_bytes(b"garbled")
    with pytest.raises(UserError, match=r"shard\.index 3 of shard\.count 7 missing"):
        stored_shards(cache, "KEY", 7)


def test_shards_are_contiguous_blocks_covering_every_run_once():
    blocks = [share(10, k, 4) for k in range(4)]
    assert [list(b) for b in blocks] == [[0, 1], [2, 3, 4], [5, 6], [7, 8, 9]]


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["shard.count=2", "shard.index=2"], r"^shard\.index: 2; allowed: 0 to 1 \(shard\.count 2"),
        (["shard.count=2", "shard.index=-1"], r"^shard\.index: -1; allowed: 0 to 1"),
        (["shard.index=1"], r"^shard\.index: 1; allowed: 0 \(shard\.count is 0\)$"),
        (["shard.count=-1"], r"^shard\.count: -1; allowed: 0 \(no shards\) or more$"),
    ],
)
def test_bad_shard_setting_is_one_line(overrides, message):
    with pytest.raises(ConfigError, match=message):
        validate(compose_config(overrides))


def test_a_job_without_shardable_work_refuses_shards():
    cfg = validate(compose_config(["job=edge_study", "shard.count=2"]))
    with pytest.raises(ConfigError, match=r"^shard\.count: 2; allowed: 0 with job=edge_study \("):
        check_shardable(cfg)
    # a navigation that plans on no graph trains nothing: its shards would be work no job uses
    registry = load_registry()
    cfg = validate(compose_config(["+experiment=sphere_local", "shard.count=2"]))
    with pytest.raises(ConfigError, match=r"^shard\.count: 2; allowed: 0 with strategy=fixed,"):
        check_shardable(cfg, registry)
    cfg = validate(compose_config(["+experiment=sphere", "shard.count=2"]))
    check_shardable(cfg, registry)  # cost_optimal plans: its training runs are shardable


ORACLE = [
    "+experiment=sphere",
    "simulator.lat_step_deg=45",
    "simulator.lon_step_deg=45",
    "training.runs=8",
    "workers=2",
    "estimator=oracle",
    "estimator.max_iterations=22",  # short transitions: most edges converge, some do not
    "graph.min_shared=45",  # a few edges (6)
    "recording.enabled=false",
]


def test_the_oracles_edges_joined_from_shards_are_its_edges_in_one_process(
    run_task, cache_dir, monkeypatch
):
    for index in (0, 1):
        result, _ = run_task([*ORACLE, "shard.count=2", f"shard.index={index}"], f"edges{index}")
        assert result["shard"]["of"] == "view-graph edges" and result["shard"]["count"] == 2
    cfg = validate(compose_config([*ORACLE, f"cache_dir={cache_dir}"]))
    registry, cache = load_registry(), Cache(cache_dir)
    with Rig.build(cfg, registry) as rig:
        views, _ = task_views(cfg, registry.create("strategy", cfg.strategy), rig, cache, {})
        estimator = build_estimator(cfg, registry, rig, views, cache)
        overlaps = scene_overlaps(cfg, rig, views, cache)
        whole = planning.edge_costs(rig, views, estimator, overlaps)
        assert len(whole.time) >= 4 and 0 < whole.success.sum() < len(whole.time)
        joined = stored_edge_shards(cache, rig, estimator, overlaps)
        np.testing.assert_array_equal(joined.time, whole.time)
        np.testing.assert_array_equal(joined.success, whole.success)
        assert joined.failure_cost == whole.failure_cost

        def no_edges(*args, **kwargs):
            raise AssertionError("the edges were servoed again instead of joined")

        monkeypatch.setattr(planning, "edge_costs", no_edges)
        graph = planning.build_graph(cfg, rig, views, estimator, cfg.task.goal, cache)
        costs = whole.expected
        for (i, j), cost in zip(overlaps.edges, costs, strict=True):
            a, b = overlaps.ids[i], overlaps.ids[j]
            assert (
                graph.edge_cost(a, b) == cost if np.isfinite(cost) else not graph.g.has_edge(a, b)
            )
        (stored,) = (cache_dir / EDGES).glob(f"{edges_key(rig, estimator, overlaps)}.shard-0-*.npz")
        stored.unlink()
        with pytest.raises(UserError, match=r"^view-graph edges: shard\.index 0 of shard\.count 2"):
            stored_edge_shards(cache, rig, estimator, overlaps)


def test_bad_shard_setting_on_the_command_line_exits_with_one_line(cli, cache_dir, tmp_path):
    out = tmp_path / "bad"
    proc = cli(
        "run", "shard.count=2", "shard.index=5", f"cache_dir={cache_dir}", f"hydra.run.dir={out}"
    )
    assert proc.returncode == 2
    assert proc.stderr.strip() == "error: shard.index: 5; allowed: 0 to 1 (shard.count 2)"
    result = json.loads((out / "result.json").read_text())
    assert result["status"] == "error" and result["reason"].startswith("shard.index: 5")


def test_the_oracles_edges_are_servoed_once_for_every_later_run(cache_dir, monkeypatch):
    """Without shards the oracle servoes the edges in the run that needs them, and the cache
    keeps them (the one shard of one): a second run of the scene servoes none."""
    oracle = [*ORACLE, "graph.min_shared=50", f"cache_dir={cache_dir}"]
    cfg = validate(compose_config(oracle))
    registry, cache = load_registry(), Cache(cache_dir)
    calls = []
    real = planning.edge_costs

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(planning, "edge_costs", counted)
    with Rig.build(cfg, registry) as rig:
        views, _ = task_views(cfg, registry.create("strategy", cfg.strategy), rig, cache, {})
        estimator = build_estimator(cfg, registry, rig, views, cache)
        first = planning.build_graph(cfg, rig, views, estimator, cfg.task.goal, cache)
        assert len(calls) == 1
        again = planning.build_graph(cfg, rig, views, estimator, cfg.task.goal, cache)
        assert len(calls) == 1  # read back, not servoed again
    assert sorted(first.g.edges(data="weight")) == sorted(again.g.edges(data="weight"))

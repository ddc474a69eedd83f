"""The navigation benchmark (benchmarks/navigation.py) end to end on a small sweep: the scene
diagnostics, a joblib sweep over random pairs and strategies, statistics.csv and the figure."""

from __future__ import annotations

import csv
import importlib.util
from pathlib import Path

import pytest

#: end to end through real runs: `make test-fast` leaves them out
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]


def load_benchmark():
    spec = importlib.util.spec_from_file_location("navigation", ROOT / "benchmarks/navigation.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_benchmark_writes_statistics_per_scene_and_strategy(cache_dir, tmp_path):
    bench = load_benchmark()
    out = tmp_path / "bench"
    code = bench.main(
        [
            "--scenes", "sphere", "--pairs", "2", "--strategies", "cost_optimal,static",
            "--no-task", "--out", str(out),
            f"cache_dir={cache_dir}", "training.runs=40", "stop.max_iterations=400",
        ]
    )  # fmt: skip
    assert code == 0
    rows = list(csv.DictReader(open(out / "statistics.csv", newline="")))
    assert [(r["scene"], r["tasks_kind"], r["strategy"]) for r in rows] == [
        ("sphere", "pairs", "cost_optimal"),
        ("sphere", "pairs", "static"),
    ]
    for r in rows:
        assert r["tasks"] == "2"
        low, rate, high = (
            float(r[k]) for k in ("success_ci_low", "success_rate", "success_ci_high")
        )
        assert 0.0 <= low <= rate <= high <= 1.0
    assert (out / "statistics.png").stat().st_size > 10_000
    assert (out / "sphere" / "scene" / "views.png").is_file()
    assert len(list((out / "sphere" / "pairs").glob("*/result.json"))) == 4


def test_benchmark_refuses_an_unknown_scene(tmp_path, capsys):
    assert load_benchmark().main(["--scenes", "atlantis", "--out", str(tmp_path)]) == 2
    assert "--scenes: no experiment 'atlantis'" in capsys.readouterr().err

"""Shared fixtures: composing configs the way the CLI does, and one artefact cache per test run
(the prefiltered texture and taught views are reused across tests)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from framework.app import CONF_DIR, execute
from framework.registry import load_registry

ROOT = Path(__file__).resolve().parents[1]


def pytest_configure(config):
    """The processes the tests start get SIGINT, SIGTERM and SIGHUP as a terminal's command
    does, however the suite was started: a shell's background job (``make test &``) ignores
    SIGINT and ``nohup`` SIGHUP, and a process inherits both (and a blocked mask), so a test's
    Ctrl-C would reach a run that, rightly, ignores it."""
    terminal = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: signal.SIG_DFL}
    if hasattr(signal, "SIGHUP"):
        terminal[signal.SIGHUP] = signal.SIG_DFL
    for s, handler in terminal.items():
        signal.signal(s, handler)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, set(terminal))


@pytest.fixture(scope="session")
def cache_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("cache")


def compose_config(overrides: list[str]):
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=overrides)


@pytest.fixture
def run_task(cache_dir, tmp_path):
    """Run one task in-process from CLI-style overrides; returns (result, run_dir)."""

    def _run(overrides: list[str], name: str = "run", registry=None):
        overrides = [f"cache_dir={cache_dir}", *overrides]
        out = tmp_path / name
        return execute(compose_config(overrides), out, overrides, registry=registry), out

    return _run


@pytest.fixture
def cli(cache_dir, tmp_path):
    """Run ``python -m framework ...`` as a user would; returns the CompletedProcess."""

    def _cli(*args: str, timeout: float = 300, env: dict | None = None):
        full_env = {**os.environ, **(env or {})}
        return subprocess.run(
            [sys.executable, "-m", "framework", *args],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=timeout,
            env=full_env,
        )

    return _cli


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """The plugins and the globe's camera at view lat+30_lon+015 (extractor tests)."""
    registry = load_registry()
    sim = registry.create("simulator", {"name": "globe"}, cache_dir=tmp_path_factory.mktemp("c"))
    sim.set_pose(next(v.pose for v in sim.reference_grid() if v.id == "lat+30_lon+015"))
    return registry, sim

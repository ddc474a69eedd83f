"""Plugins: in-tree parts come through the entry-point group, a user's plugin module is
selected by config, and the CLI lists what is registered."""

from __future__ import annotations

import plugin_for_tests
import pytest

from framework import hookimpl
from framework.errors import PluginNotFound
from framework.registry import PLURAL, Registry, load_registry, plugin_manager


def test_in_tree_plugins_are_registered_by_kind():
    registry = load_registry()
    assert registry.names("simulator") == ["cylinder", "globe", "globe_pybullet"]
    assert registry.names("extractor") == ["orb", "sift"]
    assert "fixed" in registry.names("strategy")
    for spec in registry.specs():
        assert spec.source.startswith("in-tree (plugins.")


def test_plugin_from_a_test_module_is_selected_by_config(run_task):
    plugin_for_tests.EVENTS.clear()
    result, _ = run_task(
        [
            "+experiment=sphere_local",
            "recording.enabled=false",
            "plugins=[plugin_for_tests]",
            "strategy.name=patient",
            "+strategy.note=configured",
        ]
    )
    events = plugin_for_tests.EVENTS
    assert result["status"] == "converged"
    assert events[0] == "start:lat+30_lon+015:configured"  # its own setting arrived
    assert events[1] == "run_start" and events[-1] == "run_end:converged"
    steps = [e for e in events if e.startswith("step:")]
    selects = [e for e in events if e.startswith("select:")]
    assert len(steps) == result["iterations"]
    assert len(selects) == result["iterations"] - 1  # the converging step needs no choice


def test_registry_names_the_source_of_a_runtime_plugin():
    registry = Registry(plugin_manager([plugin_for_tests]))
    spec = registry.get("strategy", "patient")
    assert spec.source == "registered at run time (plugin_for_tests)"
    assert spec.description == "Servo to the goal, remembering every observation it was shown."


def test_a_name_registered_twice_is_refused():
    class Clash:
        @hookimpl
        def register_extractors(self, register):
            register("sift", lambda cfg: None)

    with pytest.raises(PluginNotFound, match="extractor 'sift' is registered twice"):
        Registry(plugin_manager([Clash()]))


def test_unknown_names_list_what_is_available():
    registry = load_registry()
    for kind in PLURAL:
        with pytest.raises(
            PluginNotFound, match=f"unknown {kind} 'nope'; available {PLURAL[kind]}"
        ):
            registry.get(kind, "nope")


def test_cli_lists_every_plugin_with_kind_name_and_source(cli):
    proc = cli("plugins")
    assert proc.returncode == 0, proc.stderr
    rows = [line for line in proc.stdout.splitlines() if "in-tree" in line]
    names = {(row.split("│")[1].strip(), row.split("│")[2].strip()) for row in rows}
    assert {
        ("simulator", "globe"),
        ("simulator", "globe_pybullet"),
        ("extractor", "sift"),
        ("extractor", "orb"),
        ("strategy", "fixed"),
    } <= names
    assert "pybullet build time" not in proc.stdout + proc.stderr


def test_the_readme_plugin_example_registers_and_validates(monkeypatch):
    import re
    import sys
    import types
    from types import SimpleNamespace

    from conftest import ROOT

    block = re.search(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S).group(1)
    module = types.ModuleType("readme_example")
    monkeypatch.setitem(sys.modules, "readme_example", module)
    exec(compile(block, "README.md", "exec"), module.__dict__)
    registry = Registry(plugin_manager([module]))
    strategy = registry.create("strategy", {"name": "mine", "patience": 3})
    assert strategy.cfg.patience == 3
    assert strategy.start(SimpleNamespace(goal="goal")) == "goal"

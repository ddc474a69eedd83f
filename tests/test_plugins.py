"""Plugins: the built-in parts are registered directly (installed or not), a user's plugin
module is selected by config, and the CLI lists what is registered."""

from __future__ import annotations

import json
import re

import plugin_for_tests
import pytest

from framework import hookimpl
from framework.errors import PluginNotFound
from framework.registry import PLURAL, PluginSpec, Registry, build, load_registry, plugin_manager


def test_in_tree_plugins_are_registered_by_kind():
    registry = load_registry()
    assert registry.names("simulator") == ["cylinder", "globe", "globe_pybullet"]
    assert registry.names("extractor") == ["orb", "sift", "sift_klt"]
    assert "fixed" in registry.names("strategy")
    for spec in registry.specs():
        assert spec.source.startswith("in-tree (plugins.")


def test_a_factory_gets_the_keywords_it_takes():
    """What the core gives a part of a kind (a controller: the working distance and the
    intrinsics) reaches a factory as far as it takes it: a class taking only its settings is
    a factory of any kind, one taking ``**kwargs`` gets everything."""

    class OnlySettings:
        def __init__(self, cfg):
            self.cfg = cfg

    def named(cfg, working_distance):
        return cfg, working_distance

    def everything(cfg, **context):
        return cfg, context

    def spec(factory):
        return PluginSpec("controller", "mine", factory, None, "test")

    given = {"working_distance": 1.75, "intrinsics": "K"}
    assert build(spec(OnlySettings), "settings", **given).cfg == "settings"
    assert build(spec(named), "settings", **given) == ("settings", 1.75)
    assert build(spec(everything), "settings", **given) == ("settings", given)


def test_the_built_ins_need_no_installed_package(monkeypatch):
    """A checkout that was never installed (no package metadata, no entry points) has every
    built-in part; an entry point of an older install naming a built-in adds nothing twice."""
    import importlib.metadata

    from framework.registry import BUILTINS

    installed = load_registry()
    monkeypatch.setattr(importlib.metadata, "entry_points", lambda **kwargs: [])
    bare = load_registry()
    for kind in PLURAL:
        assert bare.names(kind) == installed.names(kind) and bare.names(kind)
    assert len(BUILTINS) == len(set(BUILTINS))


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


def test_a_module_listed_twice_or_a_built_in_listed_is_loaded_once():
    registry = load_registry(
        ["plugin_for_tests", "plugin_for_tests", "plugins.strategies.distance"]
    )
    assert registry.get("strategy", "patient").source == "registered at run time (plugin_for_tests)"
    assert registry.get("strategy", "distance").name == "distance"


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


def test_another_plugins_settings_say_how_to_swap_the_plugin(monkeypatch):
    """``strategy.name=mine`` with an experiment that selects cost_optimal keeps that YAML's
    keys: one line that names them and says what to do, not OmegaConf's message."""
    from framework.errors import ConfigError

    registry = Registry(plugin_manager([_readme_module(monkeypatch)]))
    with pytest.raises(ConfigError) as err:
        registry.settings("strategy", {"name": "mine", "patience": 3, "every": 5, "progress": 1})
    message = str(err.value)
    assert message.startswith("strategy.every, strategy.progress: not a setting of strategy")
    assert "(allowed keys: patience)" in message and "~strategy.every" in message
    assert "\n" not in message


def test_cli_lists_the_plugins_of_a_module_given_to_it(cli, tmp_path):
    import re

    from conftest import ROOT

    block = re.search(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S).group(1)
    (tmp_path / "readme_example.py").write_text(block)
    proc = cli("plugins", "--plugin", "readme_example", env={"PYTHONPATH": str(tmp_path)})
    assert proc.returncode == 0, proc.stderr
    assert any("mine" in line and "readme_example" in line for line in proc.stdout.splitlines())
    proc = cli("plugins", "--plugin", "no_such_module_here")
    assert proc.returncode == 2 and proc.stderr.startswith("error: plugins: cannot import")


def _readme_module(monkeypatch):
    import re
    import sys
    import types

    from conftest import ROOT

    block = re.search(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S).group(1)
    module = types.ModuleType("readme_example")
    monkeypatch.setitem(sys.modules, "readme_example", module)
    exec(compile(block, "README.md", "exec"), module.__dict__)
    return module


PLUGIN_FAULTS = {
    "plug_raises": ('raise RuntimeError("broken on purpose")\n', "RuntimeError: broken on purpose"),
    "plug_syntax": ("def f(:\n    pass\n", "SyntaxError: invalid syntax"),
    "plug_hookraises": (
        "from framework import hookimpl\n\n@hookimpl\ndef register_strategies(register):\n"
        "    raise ValueError('registration blew up')\n",
        "its register_strategies hook failed (ValueError: registration blew up)",
    ),
    "plug_misspelt": (
        "from framework import hookimpl\n\n@hookimpl\ndef register_strategy(register):\n    pass\n",
        "unknown hook 'register_strategy'",
    ),
    "plug_badconfig": (
        "from framework import hookimpl\n\n@hookimpl\ndef register_strategies(register):\n"
        "    register('mine', object, config=dict)\n",
        "registers a config that is not a dataclass type",
    ),
    "plug_exits": ("import sys\nsys.exit(3)\n", "it called sys.exit(3)"),
    "plug_signature": (
        "from framework import hookimpl\n\n@hookimpl\ndef register_strategies(reg):\n    pass\n",
        "allowed: register_strategies(register)",
    ),
    "plug_number_name": (
        "from framework import hookimpl\n\n@hookimpl\ndef register_strategies(register):\n"
        "    register(42, object)\n",
        "registers the strategy name 42; allowed: a string of letters, digits, '_', '-' and '.'",
    ),
    "plug_config_instance": (
        "from dataclasses import dataclass\nfrom framework import hookimpl\n\n@dataclass\n"
        "class C:\n    a: int = 1\n\n@hookimpl\ndef register_strategies(register):\n"
        "    register('mine', object, config=C())\n",
        "registers a config that is not a dataclass type",
    ),
    "plug_field_type": (
        "from dataclasses import dataclass\nfrom framework import hookimpl\n\nclass Weird:\n"
        "    pass\n\n@dataclass\nclass C:\n    a: Weird = None\n\n@hookimpl\n"
        "def register_strategies(register):\n    register('mine', object, config=C)\n",
        "registers a config OmegaConf cannot hold (Unexpected type annotation: Weird)",
    ),
    "plug_nothing": ("import json\n", "implements no hook of the framework"),
}


@pytest.mark.parametrize("module", sorted(PLUGIN_FAULTS))
def test_a_faulty_plugin_module_is_one_line(tmp_path, monkeypatch, module):
    from framework.errors import UserError
    from framework.registry import load_registry

    source, message = PLUGIN_FAULTS[module]
    (tmp_path / f"{module}.py").write_text(source)
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(UserError) as err:
        load_registry([module])
    assert message in str(err.value) and "\n" not in str(err.value)


def test_a_broken_installed_plugin_is_left_out_and_named_when_needed(monkeypatch, caplog):
    import importlib.metadata

    from framework.errors import PluginNotFound
    from framework.registry import load_registry

    real = importlib.metadata.entry_points

    class Broken:
        name, value, dist = "bad", "no_such_module_xyz", None

        def load(self):
            raise RuntimeError("broken on purpose")

    def entry_points(**kwargs):
        return [*real(**kwargs), Broken()]

    monkeypatch.setattr(importlib.metadata, "entry_points", entry_points)
    with caplog.at_level("WARNING", logger="framework.registry"):
        registry = load_registry()
    # every other plugin works: a run that does not need the broken one is not stopped
    assert "cost_optimal" in registry.names("strategy")
    assert any("plugin 'bad' failed to import" in r.getMessage() for r in caplog.records)
    with pytest.raises(PluginNotFound, match="plugin 'bad' failed to import"):
        registry.get("strategy", "what_bad_would_register")


def test_a_settings_check_that_raises_valueerror_is_a_config_error(tmp_path, monkeypatch):
    from framework.errors import ConfigError
    from framework.registry import load_registry

    (tmp_path / "plug_check.py").write_text(
        "from dataclasses import dataclass\nfrom framework import hookimpl\n\n@dataclass\n"
        "class C:\n    a: int = 1\n\n    def check(self):\n"
        "        raise ValueError('a must be even')\n\n@hookimpl\n"
        "def register_strategies(register):\n    register('checked', object, config=C)\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ConfigError, match="strategy 'checked': a must be even"):
        load_registry(["plug_check"]).settings("strategy", {"name": "checked"})


def test_a_plugin_fault_every_job_shares_is_one_line_before_the_sweep(cli, tmp_path):
    """A name registered twice by a module every job loads: said once, before any job."""
    (tmp_path / "plug_twice.py").write_text(
        "from framework import hookimpl\n\n@hookimpl\ndef register_strategies(register):\n"
        "    register('static', object)\n"
    )
    sweep = tmp_path / "sweep"
    proc = cli("run", "-m", "+experiment=sphere_local", "seed=0,1", "plugins=[plug_twice]",
               f"hydra.sweep.dir={sweep}", env={"PYTHONPATH": str(tmp_path)})  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.splitlines() == [
        "error: strategy 'static' is registered twice (in-tree (plugins.strategies.static); "
        "registered at run time (plug_twice)) (shared by every job of the sweep)"
    ]
    assert not sweep.exists()


def test_a_plugin_name_with_a_hyphen_or_a_dot_is_a_name(tmp_path, monkeypatch):
    from framework.registry import load_registry

    (tmp_path / "plug_hyphen.py").write_text(
        "from framework import hookimpl\n\n@hookimpl\ndef register_strategies(register):\n"
        "    register('goal-only', object)\n    register('v1.2', object)\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    names = load_registry(["plug_hyphen"]).names("strategy")
    assert "goal-only" in names and "v1.2" in names


@pytest.mark.parametrize(
    ("hook", "kind", "requires", "message"),
    [
        ("register_estimators", "estimator", ("rgi",),
         "estimator 'needy' requires 'rgi'; allowed: rig, views, transition"),
        ("register_strategies", "strategy", ("views",),
         "strategy 'needy' requires 'views'; allowed: no requires (a strategy is built from its "
         "settings alone)"),
    ],
)  # fmt: skip
def test_a_requirement_the_core_cannot_meet_is_refused_at_registration(
    hook, kind, requires, message
):
    from framework.errors import PluginError

    class Needy:
        pass

    def register_hook(register):
        register("needy", lambda cfg, **_: None, requires=requires)

    setattr(Needy, hook, staticmethod(hookimpl(register_hook)))
    with pytest.raises(PluginError, match=re.escape(message)):
        Registry(plugin_manager([Needy()]))
    ok = Needy()
    setattr(Needy, hook, staticmethod(hookimpl(lambda register: register("fine", object))))
    assert "fine" in Registry(plugin_manager([ok])).names(kind)


BREAKS_AT_5 = """
from framework import hookimpl
from framework.strategy import Strategy


class Breaks(Strategy):
    needs_graph = False

    def views_needed(self, goal, grid):
        return [goal]

    def start(self, nav):
        return nav.goal

    def select(self, observation):
        if observation.iteration == 5:
            raise ValueError("a bug at cycle 5")
        return observation.current_view


@hookimpl
def register_strategies(register):
    register("breaks", lambda cfg, **_: Breaks())
"""


def test_a_plugin_that_fails_mid_run_keeps_what_the_run_did(cli, tmp_path, cache_dir):
    """The bug is one line and exit 1; the cycles before it stay in result.json and trace.json
    (not iterations 0 and no trace)."""
    (tmp_path / "plug_breaks.py").write_text(BREAKS_AT_5)
    out = tmp_path / "run"
    proc = cli(
        "run", "+experiment=sphere_local", "plugins=[plug_breaks]", "strategy.name=breaks",
        "recording.enabled=false", f"cache_dir={cache_dir}", f"hydra.run.dir={out}",
        env={"PYTHONPATH": str(tmp_path)},
    )  # fmt: skip
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    result = json.loads((out / "result.json").read_text())
    assert result["status"] == "error" and "a bug at cycle 5" in result["reason"]
    assert result["iterations"] == 4 and result["view_sequence"] == ["lat+30_lon+015"]
    trace = json.loads((out / "trace.json").read_text())
    assert trace["iteration"] == [1, 2, 3, 4]

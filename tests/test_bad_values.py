"""Out-of-range values are one line before anything runs (the bad-input review's cases 19-41):
every number of the core's schema and of the plugins' settings is checked for its range."""

from __future__ import annotations

import pytest
from conftest import compose_config

from framework.app import CONF_DIR
from framework.errors import ConfigError
from framework.registry import load_registry
from framework.schema import validate

KINDS = ("simulator", "extractor", "controller", "strategy", "estimator")


def check(overrides: list[str]) -> None:
    """What ``execute`` checks before it builds anything."""
    cfg = validate(compose_config(["+experiment=sphere_local", *overrides]))
    registry = load_registry(cfg.plugins)
    for kind in KINDS:
        registry.settings(kind, getattr(cfg, kind))


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("controller.gain=0", "controller.gain: 0; allowed: a finite number > 0"),
        ("controller.gain=-0.3", "controller.gain: -0.3; allowed"),
        ("controller.gain=nan", "controller.gain: nan; allowed"),
        ("controller.gain=inf", "controller.gain: inf; allowed"),
        ("controller.gain=2", "controller.gain: 2; allowed: less than 2 (the error of a control"),
        ("controller=moments controller.gain=1e308", "controller.gain: 1e+308; allowed: less"),
        ("stop.max_iterations=0", "stop.max_iterations: 0; allowed: 1 or more"),
        ("stop.max_iterations=-5", "stop.max_iterations: -5; allowed: 1 or more"),
        ("simulator.texture_width=0", "simulator.texture_width: 0; allowed: an integer >= 64"),
        ("simulator.texture_width=-2048", "simulator.texture_width: -2048; allowed"),
        ("simulator.distance=inf", "simulator.distance: inf; allowed: a finite number > 1"),
        ("simulator.radius=nan", "simulator.radius: nan; allowed: a finite number > 0"),
        ("simulator.width=20000", "simulator.width: 20000; allowed: an integer >= 16 and <= 4096"),
        ("simulator.hfov_deg=nan", "simulator.hfov_deg: nan; allowed"),
        ("simulator.lat_step_deg=0", "simulator.lat_step_deg: 0; allowed"),
        ("task.perturb_translation=nan", "task.perturb_translation: nan; allowed"),
        ("seed=-1", "seed: -1; allowed: an integer >= 0"),
        ("recording.jpeg_quality=500", "recording.jpeg_quality: 500; allowed: an integer >= 1"),
        ("criteria.bins=0", "criteria.bins: 0; allowed: an integer >= 1"),
        ("criteria.n_max=3", "criteria.n_max: 3; allowed: an integer >= 4"),
        ("criteria.n_max=5", "criteria.n_max: 5; allowed: more than criteria.n_min (5)"),
        ("matcher.ratio=nan", "matcher.ratio: nan; allowed: a finite number > 0 and <= 1"),
        ("matcher.ratio=1.5", "matcher.ratio: 1.5; allowed"),
        ("matcher.consistency_scale=0.5", "matcher.consistency_scale: 0.5; allowed: 0 (off)"),
        ("workers=-3", "workers: -3; allowed: an integer >= 0"),
        ("graph.min_shared=0", "graph.min_shared: 0; allowed: an integer >= 3"),
        ("graph.index=kdtree", "graph.index: 'kdtree'; allowed: auto, all_pairs, flann"),
        ("graph.neighbours=0", "graph.neighbours: 0; allowed: an integer >= 1"),
        ("graph.strongest=-1", "graph.strongest: -1; allowed: an integer >= 0"),
        ("training.convergence_ratio=1", "training.convergence_ratio: 1; allowed"),
        ("training.starts=everywhere", "training.starts: 'everywhere'; allowed: views, scene"),
        ("task=random_pairs task.pairs=-3", "task.pairs: -3; allowed: an integer >= 0"),
        (  # the pair would be ignored: the task is task.start and task.goal
            "task=random_pairs task.pairs=0 task.pair=5",
            "task.pair: 5; allowed: 0 (task.pairs is 0: the task is task.start and task.goal)",
        ),
        (  # the start is a view as it is: a perturbation would be ignored
            "task=random_pairs task.perturb_translation=0.2",
            "task.perturb_translation: 0.2 has no effect with task.pairs set",
        ),
        (
            "task.start=lat+00_lon+000 task.perturb_rotation_deg=0",
            "task.perturb_rotation_deg: 0 has no effect with task.start set",
        ),
        (
            "training.validation_fraction=0",
            "training.validation_fraction: 0; allowed: a finite number > 0 and < 1",
        ),
        (  # no runs left to train on
            "training.validation_fraction=0.6 training.test_fraction=0.4",
            "training.test_fraction: 0.4; allowed: less than 1 - training.validation_fraction "
            "(0.4)",
        ),
        ("simulator.lon_step_deg=0", "simulator.lon_step_deg: 0; allowed: a finite number > 0"),
        ("stop.coast=-1", "stop.coast: -1; allowed: 0 or more"),
        (
            "strategy=cost_optimal strategy.move_on=never",
            "strategy.move_on: 'never'; allowed: reached, settled",
        ),
        ("stop.coast_motion=drift", "stop.coast_motion: 'drift'; allowed: hold, last"),
        (  # a group of settings given one value: OmegaConf's merge error names no key
            "stop=fast",
            "stop: 'fast' is one value, and stop is settings, no config group; allowed: "
            "stop.NAME=VALUE, NAME one of coast, coast_motion, diverge_ratio,",
        ),
        ("navigation.recovery=5", "navigation.recovery: '5' is one value"),
        (
            "stop.max_iterations=${nope}",
            "stop.max_iterations: Interpolation key 'nope' not found; allowed: a value, or an "
            "interpolation of a setting the config has",
        ),
        (
            "stop.max_iterations=${oc.env:FRAMEWORK_TEST_UNSET}",
            "stop.max_iterations: KeyError raised while resolving interpolation",
        ),
        ("extractor.n_features=-1", "extractor.n_features: -1; allowed: an integer >= 0"),
        ("extractor.sigma=0", "extractor.sigma: 0; allowed"),
        (
            "plugins=my_module",
            "plugins: 'my_module' is not a list; allowed: a list of modules, "
            "e.g. plugins=[my_module]",
        ),  # fmt: skip
        ("strategy=cost_optimal strategy.every=0", "strategy.every: 0; allowed: an integer >= 1"),
        ("strategy=cost_optimal strategy.confirmations=-1", "strategy.confirmations: -1;"),
        ("strategy=cost_optimal strategy.neighbourhood=-1", "strategy.neighbourhood: -1;"),
        ("strategy=distance strategy.every=0", "strategy.every: 0; allowed: an integer >= 1"),
        ("strategy=distance strategy.min_matches=-5", "strategy.min_matches: -5; allowed"),
        # OmegaConf reads any number as true or false: said instead
        ("recording.enabled=2", "recording.enabled: 2; allowed: true or false"),
        ("navigation.recovery.enabled=0", "navigation.recovery.enabled: 0; allowed: true or"),
        ("controller.normalise_rows=2", "controller.normalise_rows: 2; allowed: true or false"),
    ],
)
def test_out_of_range_values_are_one_line(override, message):
    with pytest.raises(ConfigError) as err:
        check(override.split())
    assert message in str(err.value)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("override", "message"),
    [  # a step of 0: every column (row) at one pose, a grid of duplicate views
        ("simulator.col_step_deg=0", "simulator.col_step_deg: 0; allowed: a finite number > 0"),
        ("simulator.row_step=0", "simulator.row_step: 0; allowed: a finite number > 0"),
    ],
)
def test_a_cylinder_grid_step_of_0_is_one_line(override, message):
    with pytest.raises(ConfigError) as err:
        cfg = validate(compose_config(["+experiment=cylinder_local", override]))
        load_registry(cfg.plugins).settings("simulator", cfg.simulator)
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_the_defaults_and_every_experiment_pass_the_checks():
    for experiment in (
        "sphere",
        "sphere_local",
        "cylinder",
        "cylinder_local",
        "sphere_relief",
        "cylinder_panorama1",
        "sphere_cost",
        "cylinder_cost",
    ):
        cfg = validate(compose_config([f"+experiment={experiment}"]))
        registry = load_registry(cfg.plugins)
        for kind in KINDS:
            registry.settings(kind, getattr(cfg, kind))


def test_a_bad_value_on_the_command_line_is_one_line_and_exit_2(cli, tmp_path, cache_dir):
    proc = cli(
        "run", "+experiment=sphere_local", "controller.gain=nan", f"cache_dir={cache_dir}",
        f"hydra.run.dir={tmp_path / 'bad'}",
    )  # fmt: skip
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert lines == ["error: controller.gain: nan; allowed: a finite number > 0"]


def test_a_texture_that_is_a_directory_is_said_so(tmp_path):
    with pytest.raises(ConfigError, match="is a directory; allowed: an image file"):
        from framework.rig import Rig

        Rig.build(
            validate(compose_config(["+experiment=sphere_local", f"simulator.texture={tmp_path}"]))
        )


def test_report_on_a_file_says_it_is_a_file(tmp_path):
    from framework.errors import UserError
    from framework.report import build_report

    a_file = tmp_path / "notes.txt"
    a_file.write_text("x")
    with pytest.raises(UserError, match="is a file; allowed: a run or sweep directory"):
        build_report(a_file)


def test_an_unknown_view_id_lists_each_example_once(run_task):
    with pytest.raises(ConfigError) as err:
        run_task(["+experiment=sphere_local", "task.goal=atlantis", "recording.enabled=false"])
    names = str(err.value).split("(e.g. ")[1].split(";")[0].split(", ")
    assert len(names) == len(set(names))


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (  # the pair's views replace them: the user's start would be ignored
            ["+experiment=sphere", "task=random_pairs", "task.start=north_pole"],
            "task.start: not used with random pairs (task.pairs=20",
        ),
        (
            ["-m", "task=random_pairs", "task.pairs=10", "task.goal=south_pole,north_pole"],
            "task.goal: not used with random pairs (task.pairs=10",
        ),
        (  # no pairs drawn: the run would silently be the experiment's own task
            ["+experiment=sphere", "task=random_pairs", "task.pairs=0"],
            "task.pairs: 0 with task=random_pairs, which would run the experiment's own task",
        ),
        (  # a sweep past the pairs drawn: said once, before any job runs
            ["-m", "+experiment=sphere", "task=random_pairs", "task.pair=range(60)"],
            "task.pair: 20; allowed: 0 to 19 (task.pairs=20; more pairs: task.pairs=60)",
        ),
        (
            ["-m", "task=random_pairs", "task.pairs=50", "task.pair=48,49,50"],
            "task.pair: 50; allowed: 0 to 49 (task.pairs=50; more pairs: task.pairs=51)",
        ),
    ],
)
def test_task_overrides_that_contradict_each_other_are_one_line(args, message):
    from framework.overrides import check_task

    got = check_task(CONF_DIR, args)
    assert got is not None and got.startswith(message) and "\n" not in got


def test_task_overrides_that_agree_pass():
    from framework.overrides import check_task

    for args in (
        ["-m", "task=random_pairs", "task.pairs=60", "task.pair=range(60)"],
        ["+experiment=sphere", "task.start=north_pole", "task.goal=south_pole"],
        ["task=random_pairs", "task.pair=19"],
    ):
        assert check_task(CONF_DIR, args) is None, args


def test_a_start_that_is_the_goal_is_one_line(run_task):
    """Nothing to servo: the run would converge at once and say nothing was wrong."""
    with pytest.raises(
        ConfigError, match=r"task\.start and task\.goal: both 'lat\+30_lon\+015'; allowed:"
    ):
        run_task(["+experiment=sphere_local", "task.start=lat+30_lon+015"])

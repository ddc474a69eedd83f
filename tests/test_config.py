"""Configs: every experiment composes and validates; bad input is one clear line and a
non-zero exit, before anything runs."""

from __future__ import annotations

import json
import re

import pytest
from conftest import compose_config

from framework.app import CONF_DIR
from framework.errors import ConfigError, PluginNotFound
from framework.registry import load_registry
from framework.schema import validate

EXPERIMENTS = sorted(p.stem for p in (CONF_DIR / "experiment").glob("*.yaml"))


def test_there_are_experiments():
    assert "sphere_local" in EXPERIMENTS


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_every_experiment_composes_and_validates(experiment):
    cfg = validate(compose_config([f"+experiment={experiment}"]))
    assert cfg.experiment == experiment
    registry = load_registry(cfg.plugins)
    for kind in ("simulator", "extractor", "controller", "strategy", "estimator"):
        registry.settings(kind, getattr(cfg, kind))


@pytest.mark.parametrize(
    "group", sorted(f"{p.parent.name}={p.stem}" for p in CONF_DIR.glob("*/*.yaml"))
)
def test_every_config_group_option_validates(group):
    if group.startswith("experiment="):
        group = "+" + group
    cfg = validate(compose_config([group]))
    registry = load_registry()
    for kind in ("simulator", "extractor", "controller", "strategy", "estimator"):
        registry.settings(kind, getattr(cfg, kind))


def test_wrong_type_names_the_key():
    with pytest.raises(ConfigError, match=r"stop\.max_iterations"):
        validate(compose_config(["stop.max_iterations=many"]))
    cfg = validate(compose_config(["controller.gain=fast"]))
    with pytest.raises(ConfigError, match=r"controller\.gain"):
        load_registry().settings("controller", cfg.controller)


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        ("controller.gain=0", "controller.gain: 0; allowed: a finite number > 0"),
        ("controller.gain=nan", "controller.gain: nan"),
        ("controller=epipolar", None),
        ("controller=epipolar controller.min_inliers=4", "controller.min_inliers: 4"),
        ("controller=epipolar controller.pnp_min_inliers=3", "controller.pnp_min_inliers: 3"),
        ("controller=epipolar controller.pnp_px=0", "controller.pnp_px: 0; allowed"),
        ("controller=moments controller.interaction=sparse", "controller.interaction: 'sparse'"),
        ("controller.max_rotation_deg=720", "controller.max_rotation_deg: 720; allowed: a finite"),
        ("controller=moments controller.max_rotation_deg=181", "max_rotation_deg: 181; allowed"),
        ("stop.max_iterations=0", "stop.max_iterations: 0; allowed: 1 or more"),
        ("stop.tolerance_translation=-1", "stop.tolerance_translation: -1"),
        ("moments.max_points=2", "moments.max_points: 2"),
    ],
)
def test_controller_and_stop_settings_are_checked(override, expected):
    def check():
        cfg = validate(compose_config(override.split()))
        load_registry().settings("controller", cfg.controller)

    if expected is None:
        check()
    else:
        with pytest.raises(ConfigError, match=re.escape(expected)):
            check()


def test_unknown_plugin_names_kind_and_available_names():
    cfg = validate(compose_config(["simulator.name=moon"]))
    with pytest.raises(PluginNotFound) as info:
        load_registry().settings("simulator", cfg.simulator)
    assert str(info.value) == (
        "unknown simulator 'moon'; available simulators: cylinder, globe, globe_pybullet"
    )


def test_unknown_plugin_setting_lists_the_allowed_keys():
    cfg = validate(compose_config(["+simulator.radius_km=6371"]))
    with pytest.raises(ConfigError, match=r"simulator\.radius_km.*allowed keys: texture"):
        load_registry().settings("simulator", cfg.simulator)


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        ("controller.gain=fast", "controller.gain: Value 'fast' of type 'str' could not be"),
        ("controller.gain=fast", "to Float; allowed: a number"),
        ("controller.min_inliers=1.5", "; allowed: an integer"),
        ("controller.normalise_rows=maybe", "; allowed: true or false"),
        (
            "controller.name=pid",
            "unknown controller 'pid'; available controllers: epipolar, moments",
        ),
        (
            "strategy.name=teleport",
            "unknown strategy 'teleport'; available strategies: cost_optimal, distance, fixed,"
            " static",
        ),
        ("extractor.name=surf", "unknown extractor 'surf'; available extractors: orb, sift"),
        ("task.goal=atlantis", "task.goal: 'atlantis' is neither a reference-view id"),
        ("+extractor.octaves=9", "extractor.octaves"),
        ("simulator.texture=/no/such.png", "simulator.texture: no such image file"),
        ("plugins=[no_such_module]", "cannot import plugin module 'no_such_module'"),
        ("stop.max_iterations=${nope}", "stop.max_iterations: Interpolation key 'nope' not"),
        ("stop=fast", "stop: 'fast' is one value, and stop is settings, no config group"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(cli, tmp_path, cache_dir, override, expected):
    run_dir = tmp_path / "bad"
    proc = cli(
        "run",
        "+experiment=sphere_local",
        override,
        f"cache_dir={cache_dir}",
        f"hydra.run.dir={run_dir}",
        "recording.enabled=false",
    )
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: ") and expected in lines[0]
    assert "Traceback" not in proc.stderr + proc.stdout
    # the run directory still says what happened
    result = json.loads((run_dir / "result.json").read_text())
    assert result["status"] == "error" and expected in result["reason"]


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (
            ["simulator=moon"],
            "error: simulator: no option 'moon'; allowed: cylinder, globe, globe_pybullet",
        ),
        (["+experiment=nope"], "error: experiment: no option 'nope'; allowed: cylinder,"),
        (
            ["experiment=sphere_local"],
            "error: experiment: 'sphere_local' needs a '+': +experiment=sphere_local",
        ),
        (
            ["-m", "controller=epipolar,nope"],
            "error: controller: no option 'nope'; allowed: epipolar, moments",
        ),
        (  # Hydra would suggest +controller.gainz, which the schema then refuses
            ["controller.gainz=0.3"],
            "error: controller.gainz: no such setting; allowed in controller: gain,",
        ),
        (
            ["-m", "+experiment=sphere", "strategy=cost_optimal,static", "strategy.every=3"],
            "error: strategy.every: no such setting; allowed in strategy: name; a setting the "
            "strategy plugin has but its YAML lacks: +strategy.every=...",
        ),
        # what Hydra's grammar cannot read, options it does not have, a group chosen twice
        (
            ["+experiment=sphere", "stop.max_iterations=[1"],
            "error: 'stop.max_iterations=[1': not an override (no viable alternative",
        ),
        (
            ["+experiment=sphere", "stop.max_iterations"],
            "error: 'stop.max_iterations': not an override (missing EQUAL at '<EOF>')",
        ),
        (
            ["-m", "+experiment=sphere", "strategy=static,"],
            "error: 'strategy=static,': not an override (mismatched input '<EOF>'); allowed",
        ),
        (
            ["-m", "+experiment=sphere", "task=random_pairs", "task.pair=range(abc)"],
            "error: 'task.pair=range(abc)': not an override (TypeError",
        ),
        (["+experiment=sphere", "--frobnicate"], "error: run: no option '--frobnicate'"),
        (
            ["-m", "+experiment=sphere", "hydra/launcher=foo", "strategy=static,distance"],
            "error: hydra/launcher: no option 'foo'; allowed: basic, joblib, slurm,",
        ),
        (
            ["+experiment=sphere", "-m", "strategy=static,distance"],  # argparse's usage block
            "error: run: '-m' between the overrides; allowed: before or after them",
        ),
        (
            ["--cfg", "job", "-m", "strategy=static,distance"],  # Hydra's traceback
            "error: run: --multirun and --cfg together; allowed: one of --run, --multirun",
        ),
        (
            ["+experiment=sphere", "+experiment=cylinder"],
            "error: experiment: chosen twice ('sphere', 'cylinder'); allowed: one option, or "
            "a sweep over several: -m +experiment=sphere,cylinder",
        ),
        # a sweep without -m (Hydra: "Ambiguous value", "requires --multirun")
        (
            ["+experiment=sphere", "strategy=fixed,static"],
            "error: 'strategy=fixed,static': a sweep in a single run; allowed: one value, or "
            "the sweep with -m (python -m framework run -m ... strategy=fixed,static)",
        ),
        (
            ["+experiment=sphere", "seed=range(2)"],
            "error: 'seed=range(2)': a sweep in a single run; allowed: one value, or the sweep",
        ),
        # a top-level key that is none (Hydra suggests +overwrit, which the schema refuses)
        (
            ["+experiment=sphere", "overwrit=true"],
            "error: overwrit: no such setting; allowed: cache_dir, controller,",
        ),
        (["+experiment=sphere", "nope=1"], "error: nope: no such setting; allowed: cache_dir,"),
        (  # Hydra's traceback
            ["+experiment=sphere", "controller=null"],
            "error: controller: null; allowed: one of its options, epipolar, moments",
        ),
        # Hydra's own flags and settings (its messages: several lines with the search path)
        (
            ["--config-name", "nope", "+experiment=sphere"],
            "error: run: --config-name 'nope': no such config; allowed: config (the primary",
        ),
        (
            ["--config-dir=/no/such/dir", "+experiment=sphere"],
            "error: run: --config-dir '/no/such/dir': no such directory; allowed: a directory",
        ),
        (
            ["+experiment=sphere", "hydra.run.dirx=y"],
            "error: hydra.run.dirx: no such setting; allowed in hydra.run: dir (nearest: dir)",
        ),
        (
            ["+experiment=sphere", "hydra.job.chdir=maybe"],
            "error: hydra.job.chdir: 'maybe'; allowed: true or false, or null",
        ),
        (
            ["-m", "+experiment=sphere", "hydra/launcher=joblib", "hydra.launcher.n_jobz=2"],
            "error: hydra.launcher.n_jobz: no such setting; allowed in hydra.launcher: _target_,",
        ),
        (
            ["-m", "+experiment=sphere", "hydra/launcher=joblib", "hydra.launcher.n_jobs=two"],
            "error: hydra.launcher.n_jobs: 'two'; allowed: an integer",
        ),
        (
            ["+experiment=sphere", "hydra.mode=RUNX"],
            "error: hydra.mode: 'RUNX'; allowed: RUN, MULTIRUN, or null",
        ),
        (  # joblib's traceback once the sweep has begun
            [
                "-m",
                "+experiment=sphere_local",
                "seed=0,1",
                "hydra/launcher=joblib",
                "hydra.launcher.n_jobs=0",
            ],
            "error: hydra.launcher.n_jobs: 0; allowed: an integer >= 1 (parallel jobs), or",
        ),  # fmt: skip
        (  # Python's traceback
            ["-m", "+experiment=sphere_local", "seed=range(0,5,0)"],
            "error: 'seed=range(0,5,0)': a range with a step of 0; allowed: a step other than 0",
        ),
        (  # Hydra launched nothing and the run said so with exit 0
            ["-m", "+experiment=sphere_local", "seed=range(3,1)"],
            "error: 'seed=range(3,1)': an empty range; allowed: start < stop with a positive",
        ),
        (  # the basic sweeper's traceback
            ["-m", "+experiment=sphere_local", "seed=interval(0,1)"],
            "error: 'seed=interval(0,1)': interval() is for an optimising sweeper plugin",
        ),
        (  # Hydra: "Could not find 'strategy/'" and its search path
            ["+experiment=sphere_local", "strategy="],
            "error: strategy: empty; allowed: one of its options, cost_optimal, distance,",
        ),
        (["+experiment="], "error: experiment: empty; allowed: one of its options, cylinder,"),
        (  # Hydra ran the group's default instead (strategy: fixed)
            ["+experiment=sphere_local", "~strategy"],
            "error: ~strategy: a config group cannot be removed (the run needs one of its "
            "options); allowed: strategy=<option>, one of cost_optimal,",
        ),
        (["~experiment"], "error: ~experiment: no +experiment=... to remove; allowed: leaving"),
        (  # Hydra: "Could not delete 'experiment=cylinder'"
            ["+experiment=sphere", "~experiment=cylinder"],
            "error: ~experiment=cylinder: experiment is 'sphere' (+experiment=sphere); allowed:",
        ),
        (  # Hydra's traceback
            ["+experiment=sphere_local", "++strategy=static"],
            "error: ++strategy=static: ++ sets a setting, not a config group's option; "
            "allowed: strategy=static",
        ),
        (  # a quoted item is its text: the empty one is refused, as unquoted
            ["-m", "+experiment=sphere_local", 'strategy=static,""'],
            "error: strategy: empty; allowed: one of its options,",
        ),
    ],
)
def test_cli_unknown_group_option_is_one_line_before_running(cli, tmp_path, args, expected):
    proc = cli("run", *args, f"hydra.run.dir={tmp_path / 'x'}", f"hydra.sweep.dir={tmp_path / 'x'}")
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(expected), proc.stderr
    assert not (tmp_path / "x").exists()  # nothing ran, nothing was written


def test_cli_unknown_verb_or_option_is_one_line_with_the_usage(cli):
    proc = cli("fly")
    assert proc.returncode == 2
    usage = "usage: python -m framework [-h] {run,plugins,report,view} ..."
    assert proc.stderr.strip().splitlines() == [
        "error: argument {run,plugins,report,view}: invalid choice: 'fly' (choose from 'run', "
        f"'plugins', 'report', 'view'); {usage}"
    ]
    proc = cli("report", "--bogus", "x")
    assert proc.returncode == 2
    report = "usage: python -m framework report [-h] [--no-plots] [--baseline STRATEGY] SWEEP_DIR"
    assert proc.stderr.splitlines() == [f"error: unrecognized arguments: --bogus; {report}"]
    proc = cli()
    assert proc.returncode == 2 and "the following arguments are required" in proc.stderr


@pytest.mark.parametrize("verb", ["plugins", "report", "view"])
def test_every_verb_has_its_help(cli, verb):
    proc = cli(verb, "--help")
    assert proc.returncode == 0 and proc.stdout.startswith(f"usage: python -m framework {verb}")


@pytest.mark.parametrize("key", ["hydra.run.dir", "cache_dir"])
def test_a_file_where_a_directory_must_be_is_one_line(cli, tmp_path, key):
    a_file = tmp_path / "a_file"
    a_file.write_text("not a directory")
    proc = cli("run", "+experiment=sphere_local", f"{key}={a_file}")
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert lines == [
        f"error: {key}: '{a_file}' is a file; allowed: a directory (created if missing)"
    ]
    assert a_file.read_text() == "not a directory"


@pytest.mark.parametrize("key", ["hydra.run.dir", "hydra.sweep.dir"])
def test_a_read_only_directory_is_one_line_before_hydra_writes(tmp_path, monkeypatch, key):
    """The review's case 83 (a read-only file system): Hydra's log handler would fail in it
    with a traceback. os.access is what a read-only mount (or no permission) answers no to."""
    import os
    from pathlib import Path

    from framework.overrides import check_dirs

    real = os.access
    monkeypatch.setattr(
        os, "access", lambda p, mode: False if Path(p) == tmp_path else real(p, mode)
    )
    problem = check_dirs([f"{key}={tmp_path / 'run' / 'deeper'}"])
    assert problem == f"{key}: cannot write in '{tmp_path}' (read-only or not allowed)"
    assert check_dirs([f"{key}={tmp_path.parent / 'elsewhere'}"]) is None
    # a read-only cache is fine as long as it has what the run needs (case 84)
    assert check_dirs([f"cache_dir={tmp_path / 'cache'}"]) is None


@pytest.mark.parametrize(
    ("name", "kind", "allowed"),
    [("run.log", "a directory where Hydra writes a file", "a file"),
     (".hydra/config.yaml", "a directory where Hydra writes a file", "a file"),
     (".hydra", "a file where Hydra writes a directory", "a directory")],
)  # fmt: skip
def test_a_directory_where_hydra_writes_a_file_or_the_other_way_is_one_line(
    cli, tmp_path, name, kind, allowed
):
    """Hydra's log handler or its config writer would fail there with a traceback."""
    run = tmp_path / "run"
    if name == ".hydra":
        run.mkdir()
        (run / name).write_text("mine")
    else:
        (run / name).mkdir(parents=True)
    proc = cli("run", "+experiment=sphere_local", f"hydra.run.dir={run}")
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [
        f"error: hydra.run.dir: '{run / name}' is {kind}; allowed: {allowed}, or nothing there"
    ]


@pytest.mark.parametrize("key", ["hydra.run.dir", "hydra.sweep.dir", "cache_dir"])
def test_a_directory_that_cannot_be_created_empty_or_a_dangling_link_is_one_line(tmp_path, key):
    """/proc admits no new directory, even to root (whom os.access says yes to)."""
    from framework.overrides import check_dirs

    assert check_dirs([f"{key}=/proc/no_such_dir"]) == (
        f"{key}: cannot create '/proc/no_such_dir' (No such file or directory)"
    )
    assert check_dirs([f"{key}="]) == f"{key}: empty; allowed: a directory (created if missing)"
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "gone")
    assert check_dirs([f"{key}={link}"]) == (
        f"{key}: '{link}' is a link to '{tmp_path / 'gone'}', which does not exist"
    )
    assert check_dirs([f"{key}={tmp_path / 'new' / 'dir'}"]) is None
    assert not (tmp_path / "new").exists()  # created to see, and removed: the run creates it


def test_a_run_directory_holding_an_earlier_run_is_refused_unless_overwrite(cli, tmp_path):
    """Nothing written is lost: a second run into the same directory is one line, the earlier
    result untouched; overwrite=true replaces it."""
    from framework.overrides import check_earlier

    run = tmp_path / "run"
    run.mkdir()
    (run / "result.json").write_text('{"status": "converged"}')
    proc = cli("run", "+experiment=sphere_local", f"hydra.run.dir={run}")
    assert proc.returncode == 2
    assert [line for line in proc.stderr.splitlines() if line.strip()] == [
        f"error: hydra.run.dir: '{run}' holds an earlier run (result.json); allowed: another "
        "directory, or overwrite=true to replace that run"
    ]
    assert (run / "result.json").read_text() == '{"status": "converged"}'
    assert check_earlier([f"hydra.run.dir={run}", "overwrite=true"]) is None
    assert check_earlier([f"hydra.run.dir={tmp_path / 'fresh'}"]) is None


@pytest.mark.parametrize("form", ['"{run}"', "'{run}'", "{parent}/r${{seed}}"])
def test_a_quoted_or_interpolated_run_directory_is_read_as_hydra_reads_it(cli, tmp_path, form):
    """Quotes undone, ``${seed}`` resolved against the composed config: the earlier run there
    is refused as for the plain path, and a file there is one line (no FileExistsError)."""
    from framework.overrides import check_dirs

    run = tmp_path / "r3"
    run.mkdir()
    (run / "result.json").write_text('{"status": "converged"}')
    value = form.format(run=run, parent=tmp_path)
    proc = cli("run", "+experiment=sphere_local", "seed=3", f"hydra.run.dir={value}")
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [
        f"error: hydra.run.dir: '{run}' holds an earlier run (result.json); allowed: another "
        "directory, or overwrite=true to replace that run"
    ]
    assert sorted(p.name for p in run.iterdir()) == ["result.json"]
    assert (run / "result.json").read_text() == '{"status": "converged"}'
    afile = tmp_path / "r4"
    (run / "result.json").rename(afile)  # a file where the run directory would be
    value = form.format(run=afile, parent=tmp_path)
    assert check_dirs(["seed=4", f"hydra.run.dir={value}"]) == (
        f"hydra.run.dir: '{afile}' is a file; allowed: a directory (created if missing)"
    )


def test_a_sweep_directory_holding_an_earlier_sweep_is_refused_or_replaced(tmp_path):
    """A sweep into an earlier sweep's directory would count the earlier jobs in its summary:
    refused, or with overwrite=true the earlier jobs and report removed (nothing else)."""
    from framework.overrides import check_earlier, clear_earlier

    sweep = tmp_path / "sweep"
    for job in ("0", "1"):
        (sweep / job / ".hydra").mkdir(parents=True)
        (sweep / job / "result.json").write_text("{}")
    (sweep / "summary.csv").write_text("job\n")
    (sweep / "notes.txt").write_text("mine")
    args = ["-m", f"hydra.sweep.dir={sweep}", "seed=0,1"]
    assert check_earlier(args) == (
        f"hydra.sweep.dir: '{sweep}' holds an earlier sweep (2 jobs); allowed: another "
        "directory, or overwrite=true to replace that sweep"
    )
    assert check_earlier([*args, "overwrite=true"]) is None
    clear_earlier(sweep)  # when Hydra starts the sweep (framework/callbacks.py)
    assert sorted(p.name for p in sweep.iterdir()) == ["notes.txt"]


@pytest.mark.parametrize("overwrite", [[], ["overwrite=true"]])
def test_a_run_never_goes_into_a_sweep_directory_nor_a_sweep_into_a_run_directory(
    tmp_path, overwrite
):
    """The report counts every result.json under a sweep: a run written into a sweep's
    directory would be counted as one of its jobs, and a sweep into a run's directory would
    count the run. Both are refused, overwrite=true or not, and nothing there is touched."""
    from framework.overrides import check_earlier

    sweep, run = tmp_path / "sweep", tmp_path / "run"
    (sweep / "0" / ".hydra").mkdir(parents=True)
    (sweep / "0" / "result.json").write_text("{}")
    (run / ".hydra").mkdir(parents=True)
    (run / "result.json").write_text("{}")
    assert check_earlier([f"hydra.run.dir={sweep}", *overwrite]) == (
        f"hydra.run.dir: '{sweep}' holds an earlier sweep (1 jobs), not a run; allowed: "
        "another directory (overwrite=true replaces a run with a run)"
    )
    assert check_earlier(["-m", f"hydra.sweep.dir={run}", "seed=0,1", *overwrite]) == (
        f"hydra.sweep.dir: '{run}' holds an earlier run (result.json), not a sweep; allowed: "
        "another directory (overwrite=true replaces a sweep with a sweep)"
    )
    assert (sweep / "0" / "result.json").exists() and (run / "result.json").exists()


def test_a_bad_value_every_job_of_a_sweep_shares_is_one_line_before_the_sweep(cli, tmp_path):
    from framework.overrides import check_values

    sweep = tmp_path / "sweep"
    proc = cli("run", "-m", "+experiment=sphere", "strategy=static,distance", "workers=-3",
               f"hydra.sweep.dir={sweep}")  # fmt: skip
    assert proc.returncode == 2
    assert [line for line in proc.stderr.splitlines() if line.strip()] == [
        "error: workers: -3; allowed: an integer >= 0 (shared by every job of the sweep)"
    ]
    assert not sweep.exists()
    # a bad value of one job only is that job's to say
    assert check_values(CONF_DIR, ["-m", "+experiment=sphere", "seed=0,-1"]) is None
    assert check_values(CONF_DIR, ["+experiment=sphere", "workers=-3"]) is None  # the run's
    assert (
        check_values(CONF_DIR, ["-m", "+experiment=sphere", "plugins=[plugin_for_tests]"]) is None
    )


@pytest.mark.parametrize(
    "args",
    [
        ['strategy="static"'],  # quotes, as Hydra reads them
        ["-m", "strategy=static, distance"],  # spaces in a sweep list
        ["-m", "strategy=sort(static,distance)"],  # Hydra's sweep functions
        ["-m", "+experiment=shuffle(sphere_local,cylinder_local)"],
        ["-m", "strategy=glob(st*)"],
        ["--config-dir", "tests/conf", "controller=flat_ibvs"],  # another config: Hydra's
        ["hydra.searchpath=[pkg://tests.conf]", "controller=flat_ibvs"],
        ["+experiment=sphere_local", "strategy=static", "strategy=distance"],  # the last wins
        ["--multi", "+experiment=sphere_local", "seed=0,1"],  # a prefix of --multirun
        ["--cfg", "job", "-p", "stop", "+experiment=sphere"],
        ["+experiment=sphere_local", "job=cost_study", "study.models.1=linear:f"],  # a list item
        ["-m", "+experiment=sphere_local", "criteria.n_min=10,5", "criteria.n_max=8"],  # job 0's
        ["+experiment=sphere_local", "overwrite=true", "seed=3", "job=scene"],  # top-level keys
        ["+experiment=sphere_local", "task=random_pairs", "task.pair=3"],
        ["--config-name", "config", "+experiment=sphere_local"],  # Hydra's own settings
        ["-m", "+experiment=sphere_local", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2"],
        ["+experiment=sphere_local", "hydra.job.chdir=false", "hydra.verbose=true"],
        ["+experiment=sphere_local", "hydra.run.dir=runs/x", "+hydra.job.extra=1"],
        ["-m", "+experiment=sphere_local", "seed=range(4,0,-1)"],  # a negative step
        ["+experiment=sphere_local", "~experiment"],  # appended, then removed: the base config
        ["+experiment=sphere", "~experiment=sphere"],
        ["-m", "+experiment=sphere_local", 'strategy="static",cost_optimal'],  # a quoted item
    ],
)
def test_legitimate_commands_pass_the_checks(args):
    from framework.overrides import (
        check_config_flags,
        check_groups,
        check_hydra,
        check_keys,
        check_syntax,
        check_values,
    )

    checks = (check_config_flags, check_syntax, check_groups, check_hydra, check_keys, check_values)
    for check in checks:
        assert check(CONF_DIR, args) is None, check.__name__


def test_overwrite_reads_as_a_bool_the_last_directory_counts_and_hydra_mode_sweeps(tmp_path):
    from framework.overrides import check_earlier, check_keys

    run = tmp_path / "run"
    run.mkdir()
    (run / "result.json").write_text("{}")
    for value in ("TRUE", "yes", "on", "1"):
        assert check_earlier([f"hydra.run.dir={run}", f"overwrite={value}"]) is None
    assert check_earlier([f"hydra.run.dir={run}", "overwrite=false"]) is not None
    assert check_earlier([f"hydra.run.dir={run}", f"hydra.run.dir={tmp_path / 'new'}"]) is None
    assert check_earlier([f"hydra.run.dir={tmp_path / 'new'}", f"hydra.run.dir={run}"])
    assert check_earlier(["--cfg", "job", f"hydra.run.dir={run}"]) is None  # prints only
    sweep = tmp_path / "sweep"
    (sweep / "0").mkdir(parents=True)
    (sweep / "0" / "result.json").write_text("{}")  # hydra.output_subdir=null: no .hydra
    assert check_earlier(["hydra.mode=MULTIRUN", f"hydra.sweep.dir={sweep}"]) is not None
    assert check_keys(CONF_DIR, ["+experiment=sphere_local", "study.models.9=x"]) == (
        "study.models.9: no such item; allowed in study.models: 0 to 3"
    )


def test_a_directory_below_a_file_is_said_to_be_below_a_file(tmp_path):
    from framework.overrides import check_dirs

    (tmp_path / "a_file").write_text("")
    assert check_dirs([f"hydra.run.dir={tmp_path / 'a_file' / 'sub'}"]) == (
        f"hydra.run.dir: '{tmp_path / 'a_file'}' is a file; allowed: a directory (created if "
        "missing)"
    )


GROUPS = ("simulator", "extractor", "controller", "strategy", "estimator", "perturbation")


@pytest.mark.parametrize(
    "group_option",
    [
        f"{group}={path.stem}"
        for group in GROUPS
        for path in sorted((CONF_DIR / group).glob("*.yaml"))
    ],
)
def test_every_option_of_every_plugin_group_validates(group_option):
    """Each YAML of conf/<group>/ names a registered plugin and only settings its schema has,
    in range (a renamed setting or a typo in a shipped YAML fails here, not in a user's run)."""
    cfg = validate(compose_config([group_option]))
    group = group_option.split("=")[0]
    spec, _ = load_registry().settings(group, getattr(cfg, group))
    assert spec.name == group_option.split("=")[1]


@pytest.mark.parametrize(
    ("content", "why"),
    [
        ("name: [1,2\n", "is no YAML (expected ',' or ']', but got '<stream end>' at line 2, "
         "column 1); allowed: a YAML mapping"),
        ("- a\n- b\n", "is a YAML list; allowed: a mapping of settings"),
        ("patience: 3\n", "names no strategy plugin; allowed: a mapping with 'name:' (python "
         "-m framework plugins lists them) and its settings"),
    ],
)  # fmt: skip
def test_a_users_option_file_hydra_cannot_use_is_one_line(cli, tmp_path, content, why):
    """A group option of one's own (hydra.searchpath) that is no YAML, no mapping, or names
    no plugin: one line naming the file, before Hydra (whose traceback ran to 89 lines)."""
    mine = tmp_path / "conf" / "strategy" / "mine.yaml"
    mine.parent.mkdir(parents=True)
    mine.write_text(content)
    proc = cli("run", "+experiment=sphere_local", f"hydra.searchpath=[file://{tmp_path / 'conf'}]",
               "strategy=mine", f"hydra.run.dir={tmp_path / 'run'}")  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [f"error: strategy=mine: {mine} {why}"]


def test_a_run_directory_with_its_report_or_runs_below_is_still_a_run(tmp_path):
    """``report`` on a run's directory writes summary.csv there, and a run may hold runs of
    its own below: it is still a run's directory, which overwrite=true replaces."""
    from framework.overrides import check_earlier

    run = tmp_path / "run"
    (run / ".hydra").mkdir(parents=True)
    (run / "result.json").write_text("{}")
    (run / "summary.csv").write_text("job\n")
    (run / "ablation" / ".hydra").mkdir(parents=True)
    (run / "ablation" / "result.json").write_text("{}")
    assert check_earlier([f"hydra.run.dir={run}", "overwrite=true"]) is None
    assert "holds an earlier run (result.json)" in check_earlier([f"hydra.run.dir={run}"])
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    (sweep / "multirun.yaml").write_text("{}")
    assert "holds an earlier sweep (0 jobs), not a run" in check_earlier(
        [f"hydra.run.dir={sweep}", "overwrite=true"]
    )


def test_a_sweep_directory_holding_a_directory_for_multirun_yaml_is_one_line(tmp_path):
    from framework.overrides import check_dirs

    (tmp_path / "sweep" / "multirun.yaml").mkdir(parents=True)
    assert check_dirs(["-m", f"hydra.sweep.dir={tmp_path / 'sweep'}"]) == (
        f"hydra.sweep.dir: '{tmp_path / 'sweep' / 'multirun.yaml'}' is a directory where Hydra "
        "writes a file; allowed: a file, or nothing there"
    )
    (tmp_path / "run" / "multirun.yaml").mkdir(parents=True)  # no file of a run's
    assert check_dirs([f"hydra.run.dir={tmp_path / 'run'}"]) is None


def test_option_files_hydra_reads_and_package_headers_are_accepted(tmp_path):
    """An option with a ``# @package`` header puts its keys elsewhere (its plugin's name
    too); a search-path copy of an option conf/ has is not the one Hydra reads."""
    from framework.overrides import check_groups

    conf = tmp_path / "conf"
    (conf / "controller").mkdir(parents=True)
    (conf / "controller" / "global_moments.yaml").write_text(
        "# @package _global_\ncontroller:\n  name: moments\n  gain: 0.2\n"
    )
    (conf / "controller" / "epipolar.yaml").write_text("- not\n- read\n")
    search = f"hydra.searchpath=[file://{conf}]"
    assert check_groups(CONF_DIR, [search, "controller=global_moments"]) is None
    assert check_groups(CONF_DIR, [search, "controller=epipolar"]) is None


def test_a_plugin_one_job_of_a_sweep_lacks_is_that_jobs_to_say(tmp_path):
    """A swept experiment that sets ``plugins`` for one job: not the sweep's error."""
    from framework.overrides import check_values

    conf = tmp_path / "conf"
    (conf / "experiment").mkdir(parents=True)
    (conf / "experiment" / "withplug.yaml").write_text(
        "# @package _global_\ndefaults:\n  - sphere_local\n  - _self_\n"
        "plugins: [no_such_plugin_module]\n"
    )
    search = f"hydra.searchpath=[file://{conf}]"
    assert check_values(CONF_DIR, ["-m", search, "+experiment=withplug,sphere_local"]) is None
    assert check_values(CONF_DIR, ["-m", search, "+experiment=withplug", "seed=0,1"]) == (
        "plugins: cannot import plugin module 'no_such_plugin_module' (ModuleNotFoundError: No "
        "module named 'no_such_plugin_module'); allowed: a module in the working directory or "
        "on PYTHONPATH (shared by every job of the sweep)"
    )


def test_a_run_or_sweep_directory_inside_an_earlier_run_or_sweep_is_refused(tmp_path):
    """A report counts every result.json below its directory: a run written inside an
    earlier run (or sweep) would change that report. Refused, overwrite=true or not; a run's
    own directory replaced with overwrite=true is no nesting."""
    from framework.overrides import check_earlier

    run, sweep = tmp_path / "run", tmp_path / "sweep"
    run.mkdir()
    (run / "result.json").write_text('{"status": "converged"}')
    (sweep / "0").mkdir(parents=True)
    (sweep / "multirun.yaml").write_text("hydra: {}\n")
    for overwrite in ([], ["overwrite=true"]):
        assert check_earlier([f"hydra.run.dir={run / 'sub'}", *overwrite]) == (
            f"hydra.run.dir: '{run / 'sub'}' lies inside the earlier run '{run}', whose report "
            "would count it; allowed: a directory outside it"
        )
        assert "lies inside the earlier sweep" in check_earlier(
            [f"hydra.run.dir={sweep / '0' / 'x'}", *overwrite]
        )
        assert "lies inside the earlier run" in check_earlier(
            ["-m", f"hydra.sweep.dir={run / 'more'}", "seed=0,1", *overwrite]
        )
    (sweep / "0" / "result.json").write_text('{"status": "error"}')
    assert check_earlier([f"hydra.run.dir={sweep / '0'}", "overwrite=true"]) is None
    assert check_earlier([f"hydra.run.dir={tmp_path / 'beside'}"]) is None


def test_a_directory_hydra_would_ignore_is_refused(tmp_path):
    """hydra.run.dir given to a sweep (hydra.sweep.dir to a single run) is not where Hydra
    writes: one line naming the key that is, instead of output somewhere else."""
    from framework.overrides import check_earlier

    assert check_earlier(["-m", f"hydra.run.dir={tmp_path}", "seed=0,1"]) == (
        "hydra.run.dir: a multirun (-m) writes its jobs to hydra.sweep.dir, not hydra.run.dir; "
        "allowed: hydra.sweep.dir=DIR"
    )
    assert check_earlier([f"hydra.sweep.dir={tmp_path}"]) == (
        "hydra.sweep.dir: a single run writes to hydra.run.dir, not hydra.sweep.dir; allowed: "
        "hydra.run.dir=DIR (or -m for a sweep)"
    )
    both = [f"hydra.run.dir={tmp_path / 'a'}", f"hydra.sweep.dir={tmp_path / 'b'}"]
    assert check_earlier(both) is None and check_earlier(["-m", *both, "seed=0,1"]) is None


def test_a_run_refused_for_its_input_does_not_block_the_corrected_run(cli, tmp_path):
    """The refused run's result.json says why (input_error); the same command with the value
    corrected may have the directory, and the directory then holds that run alone."""
    run = tmp_path / "r"
    common = ["+experiment=sphere_local", "recording.enabled=false", f"hydra.run.dir={run}"]
    bad = cli("run", *common, "stop.max_iterations=abc")
    assert bad.returncode == 2
    assert bad.stderr.strip() == "error: stop.max_iterations: 'abc'; allowed: an integer"
    refused = json.loads((run / "result.json").read_text())
    assert refused["status"] == "error" and refused["input_error"] is True
    good = cli("run", *common)
    assert good.returncode == 0, good.stderr
    assert json.loads((run / "result.json").read_text())["status"] == "converged"
    # a run that ran is an earlier run: replaced only with overwrite=true, its log with it
    assert cli("run", *common).returncode == 2
    again = cli("run", *common, "overwrite=true", "seed=1")
    assert again.returncode == 0, again.stderr
    log = (run / "run.log").read_text()
    assert log.count("result: ") == 1 and '"seed": 1' in log


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        ("recording.enabled=maybe", "recording.enabled: 'maybe'; allowed: true or false"),
        ("stop.tolerance_rotation_deg=x", "stop.tolerance_rotation_deg: 'x'; allowed: a number"),
        ("seed=[1]", "seed: '[1]'; allowed: an integer"),
        ("study.models=abc", "study.models: 'abc'; allowed: a list of strings"),
    ],
)
def test_a_value_of_the_wrong_type_says_what_is_allowed(override, expected):
    with pytest.raises(ConfigError) as raised:
        validate(compose_config([override]))
    assert str(raised.value) == expected


@pytest.mark.parametrize(
    ("files", "args", "expected"),
    [
        (  # Hydra: "Could not load", its search path, HYDRA_FULL_ERROR; exit 1
            {"strategy/mine.yaml": "defaults:\n  - distance_missing\n  - _self_\nevery: 4\n"},
            ["+experiment=sphere_local", "strategy=mine"],
            "error: In 'strategy/mine': Could not load 'strategy/distance_missing'; allowed: ",
        ),
        (  # the same in a sweep's second option, as every job is composed
            {"strategy/mine.yaml": "defaults:\n  - distance_missing\n  - _self_\n"},
            ["-m", "+experiment=sphere_local", "strategy=static,mine"],
            "error: In 'strategy/mine': Could not load 'strategy/distance_missing'; allowed: ",
        ),
        (
            {
                "experiment/mine.yaml": "# @package _global_\ndefaults:\n"
                "  - override /strategy: nosuch\nexperiment: mine\n"
            },
            ["+experiment=mine"],
            "error: In 'config': Could not find 'strategy/nosuch'; allowed: cost_optimal,",
        ),  # fmt: skip
        (  # its keys under experiment: ("experiment: '{...}'; allowed: a string")
            {"experiment/mine.yaml": "experiment: mine\nstop:\n  max_iterations: 30\n"},
            ["+experiment=mine"],
            "error: +experiment=mine: ",
        ),
        (  # Hydra's traceback while formatting its own error
            {},
            ["+experiment=sphere_local", "hydra.run.dir=runs/${nope}"],
            "error: hydra.run.dir: 'runs/${nope}': Interpolation key 'nope' not found; allowed:",
        ),  # fmt: skip
        (
            {},
            ["-m", "+experiment=sphere_local", "seed=0,1", "hydra.sweep.dir=runs/${nope}"],
            "error: hydra.sweep.dir: 'runs/${nope}': Interpolation key 'nope' not found;",
        ),  # fmt: skip
        (  # Hydra: a warning, then "no option 'mine'"
            {},
            ["+experiment=sphere_local", "hydra.searchpath=[file:///no/such/conf]"],
            "error: hydra.searchpath: file:///no/such/conf is no directory; allowed: existing",
        ),
    ],
)
def test_a_users_config_file_hydra_cannot_compose_is_one_line(cli, tmp_path, files, args, expected):
    conf = tmp_path / "conf"
    conf.mkdir()
    for name, text in files.items():
        (conf / name).parent.mkdir(parents=True, exist_ok=True)
        (conf / name).write_text(text)
    where = [] if any(a.startswith("hydra.") for a in args) else [
        f"hydra.run.dir={tmp_path / 'x'}", f"hydra.sweep.dir={tmp_path / 'x'}"
    ]  # fmt: skip
    searched = [] if any("searchpath" in a for a in args) else [f"hydra.searchpath=[file://{conf}]"]
    proc = cli("run", *args, *searched, *where)
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(expected), proc.stderr
    assert not (tmp_path / "x").exists()

"""A run directory that stops taking files is one line, and nothing written is lost (the
bad-input review's cases 87 and 91): a full disk, ``result.json`` a directory, a recording
whose file cannot be written."""

from __future__ import annotations

import contextlib
import errno
import json
import logging
import socket
import subprocess
import sys
from pathlib import Path

import pytest

import framework.app as app
from framework.errors import UserError
from framework.recording import RerunRecorder
from framework.schema import RecordingConfig

LOCAL = ["+experiment=sphere_local", "recording.enabled=false"]


def test_result_json_a_directory_is_one_line_before_the_run(run_task, tmp_path):
    (tmp_path / "run" / "result.json").mkdir(parents=True)
    with pytest.raises(UserError, match=r"^hydra\.run\.dir: cannot write the run directory"):
        run_task(LOCAL)
    assert (tmp_path / "run" / "result.json").is_dir()  # left as it was


def test_a_full_disk_at_the_end_of_a_run_is_one_line(run_task, tmp_path, monkeypatch):
    """The run servoes, then its result cannot be written: the error names the directory and
    the cause; the ``running`` marker written at the start stays (nothing half-written)."""
    write = app.atomic_write_json

    def full(path, data):
        if data.get("status") != "running":
            raise OSError(errno.ENOSPC, "No space left on device")
        write(path, data)

    monkeypatch.setattr(app, "atomic_write_json", full)
    with pytest.raises(UserError) as caught:
        run_task(LOCAL)
    assert str(caught.value).startswith("hydra.run.dir: cannot write ")
    assert "(No space left on device); allowed: a writable directory with room" in str(caught.value)
    marker = json.loads((tmp_path / "run" / "result.json").read_text())
    assert marker["status"] == "running"


def test_a_recording_that_cannot_be_flushed_is_a_warning_not_a_lost_run(tmp_path, caplog):
    recorder = RerunRecorder(tmp_path / "run.rrd", RecordingConfig())

    def fails(*_, **__):
        raise RuntimeError("File-writer thread shut down prematurely")

    recorder._stream.flush = fails
    with caplog.at_level(logging.WARNING, logger="framework.recording"):
        recorder.close()  # does not raise: the run's result is written after it
    assert not recorder.is_open
    assert "run.rrd is incomplete (File-writer thread shut down prematurely)" in caplog.text


def test_a_cache_dir_that_is_a_file_leaves_an_error_result_not_a_running_one(tmp_path):
    """The run says why it did not run: result.json says so, never 'running' (the check
    belongs inside the run's own error handling)."""
    from conftest import compose_config

    from framework.app import execute
    from framework.errors import UserError

    cache = tmp_path / "cache"
    cache.write_text("mine")
    cfg = compose_config(["+experiment=sphere_local", f"cache_dir={cache}"])
    with pytest.raises(UserError, match="is a file; allowed: a directory"):
        execute(cfg, tmp_path / "run")
    result = json.loads((tmp_path / "run" / "result.json").read_text())
    assert result["status"] == "error" and "is a file" in result["reason"]
    assert cache.read_text() == "mine"


@contextlib.contextmanager
def run_under_way(run: Path):
    """A run directory as a run under way leaves it (its marker naming a live process, its
    result.json saying running): yields the directory and that process."""
    run.mkdir()
    (run / "result.json").write_text('{"status": "running"}')
    alive = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (run / app.RUNNING).write_text(f"{alive.pid} {socket.gethostname()}\n")
        yield run, alive
    finally:
        alive.kill()
        alive.wait()


def test_a_run_directory_another_run_is_writing_to_is_refused_and_left_as_it_was(
    run_task, tmp_path
):
    """Two runs started within the same second share ``runs/<date>/<time>``: the second finds
    the first's marker (its pid alive) and is one line, the first's files untouched."""
    with run_under_way(tmp_path / "run") as (run, alive):
        with pytest.raises(UserError) as caught:
            run_task([*LOCAL, "overwrite=true"])  # overwrite replaces a run, not a running one
    assert str(caught.value) == (
        f"hydra.run.dir: another run (pid {alive.pid}) is writing to {run}; allowed: another "
        "hydra.run.dir, or wait until it ends"
    )
    assert sorted(p.name for p in run.iterdir()) == [app.RUNNING, "result.json"]
    assert (run / "result.json").read_text() == '{"status": "running"}'
    # that run is gone now (killed outright: its marker stays), and its marker no obstacle
    result, _ = run_task([*LOCAL, "overwrite=true"])
    assert result["status"] == "converged"
    assert not (run / app.RUNNING).exists()


def test_an_earlier_result_the_command_line_could_not_see_is_refused(run_task, tmp_path):
    """A run directory only Hydra resolves, or the same second's run that has ended since:
    its result.json is refused unless overwrite=true, and stays as it was."""
    run = tmp_path / "run"
    run.mkdir()
    (run / "result.json").write_text('{"status": "converged"}')
    with pytest.raises(UserError) as caught:
        run_task(LOCAL)
    assert str(caught.value) == (
        f"hydra.run.dir: '{run}' holds an earlier run (result.json); allowed: another "
        "directory, or overwrite=true to replace that run"
    )
    assert sorted(p.name for p in run.iterdir()) == ["result.json"]
    assert (run / "result.json").read_text() == '{"status": "converged"}'


def test_a_run_in_progress_is_said_to_be_one_without_overwrite_too(tmp_path):
    """Without overwrite the command line's check found the running run's result.json and
    called it an earlier run, telling the user to overwrite it."""
    from framework.overrides import check_earlier

    with run_under_way(tmp_path / "run") as (run, alive):
        said = check_earlier(["+experiment=sphere_local", f"hydra.run.dir={run}"])
    assert said == (
        f"hydra.run.dir: another run (pid {alive.pid}) is writing to {run}; allowed: another "
        "hydra.run.dir, or wait until it ends"
    )


def _files(run: Path) -> dict[str, bytes]:
    return {str(p.relative_to(run)): p.read_bytes() for p in sorted(run.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("mistake", ["controller.gain=abc", "task.goal=nosuch"])
def test_overwrite_with_a_mistake_leaves_the_earlier_run_as_it_was(
    cli, cache_dir, tmp_path, mistake
):
    """``overwrite=true`` replaces an earlier run only with one that got past its input: a
    typo, or a view the scene lacks (found once the scene is built), is one line and exit 2,
    and every file of the earlier run (its config, log, result, trace) is as it was."""
    run = tmp_path / "run"
    common = ["run", *LOCAL, f"cache_dir={cache_dir}", f"hydra.run.dir={run}"]
    assert cli(*common).returncode == 0
    before = _files(run)
    proc = cli(*common, "overwrite=true", mistake)
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert _files(run) == before
    assert sorted(p.name for p in run.iterdir()) == sorted(
        {Path(name).parts[0] for name in before}
    )  # nothing set aside is left behind
    proc = cli(*common, "overwrite=true", "seed=1")  # a run past its input replaces it
    assert proc.returncode == 0, proc.stderr
    assert json.loads((run / "result.json").read_text())["seed"] == 1
    assert not (run / app.REPLACED).exists()


def test_a_replacement_killed_outright_is_itself_replaced(tmp_path):
    """A replacing run killed before it ended leaves the earlier run set aside and its own
    result saying running; the next overwrite=true replaces both."""
    run = tmp_path / "run"
    run.mkdir()
    (run / "result.json").write_text('{"status": "converged"}')
    assert app.set_aside(run)
    (run / "result.json").write_text('{"status": "running"}')  # killed: never settled
    assert app.set_aside(run)
    assert json.loads((run / app.REPLACED / "result.json").read_text()) == {"status": "running"}
    (run / "result.json").write_text('{"status": "error", "input_error": true}')
    app.settle(run)  # refused: the killed run's files come back, its own predecessor is gone
    assert sorted(p.name for p in run.iterdir()) == ["result.json"]
    assert json.loads((run / "result.json").read_text()) == {"status": "running"}


def test_a_run_that_cannot_clear_its_directory_leaves_an_error_result_not_a_running_one(
    run_task, tmp_path
):
    """A stale file's name taken by a directory (trace.json): one line, and result.json says
    why, as an input error, so the corrected run may have the directory."""
    (tmp_path / "run" / "trace.json").mkdir(parents=True)
    with pytest.raises(UserError, match=r"cannot write the run directory .*trace\.json"):
        run_task(LOCAL)
    result = json.loads((tmp_path / "run" / "result.json").read_text())
    assert result["status"] == "error" and result["input_error"] is True
    (tmp_path / "run" / "trace.json").rmdir()
    assert run_task(LOCAL)[0]["status"] == "converged"


def test_a_report_of_the_run_a_run_replaces_goes_with_it(run_task, tmp_path):
    """``report RUN_DIR`` of a refused run wrote its summary there; the corrected run takes the
    directory, and no summary of the refused run is left beside its result."""
    run = tmp_path / "run"
    run.mkdir()
    (run / "result.json").write_text('{"status": "error", "input_error": true}')
    (run / "summary.md").write_text("1 jobs: 1 error")
    (run / "summary.csv").write_text("job,status\n.,error\n")
    assert run_task(LOCAL)[0]["status"] == "converged"
    assert not (run / "summary.md").exists() and not (run / "summary.csv").exists()


@pytest.mark.parametrize("overwrite", [[], ["overwrite=true"]])
def test_result_json_a_directory_is_said_as_such_on_the_command_line(tmp_path, overwrite):
    from framework.overrides import check_earlier

    (tmp_path / "run" / "result.json").mkdir(parents=True)
    said = check_earlier(
        ["+experiment=sphere_local", f"hydra.run.dir={tmp_path / 'run'}", *overwrite]
    )
    assert said == (
        f"hydra.run.dir: '{tmp_path / 'run' / 'result.json'}' is a directory, where the run "
        "writes its result; allowed: move it out of the way, or another directory"
    )

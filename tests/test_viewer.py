"""``python -m framework view``: which recordings it finds and the Viewer command it builds.

No Viewer is ever started: the command is checked with ``--print`` and ``viewer_command``.
"""

from __future__ import annotations

import re
import shlex
import sys
from pathlib import Path

import pytest

from framework.errors import UserError
from framework.viewer import find_recordings, view, viewer_command

RERUN_CLI = str(Path(sys.executable).parent / "rerun")


@pytest.fixture
def sweep(tmp_path: Path) -> Path:
    """A sweep directory: jobs 0, 1, 2, 10 with a run.rrd each, and a job without one."""
    root = tmp_path / "sweep"
    for job in ("10", "2", "0", "1"):
        (root / job / ".hydra").mkdir(parents=True)
        (root / job / "run.rrd").write_bytes(b"RRF2 a recording")
        (root / job / "result.json").write_text("{}")
    (root / "3").mkdir()
    (root / "multirun.yaml").write_text("")
    return root


def test_sweep_directory_gives_every_job_in_natural_order(sweep: Path) -> None:
    found = find_recordings([sweep])
    assert found == [sweep / job / "run.rrd" for job in ("0", "1", "2", "10")]


def test_run_directory_file_and_duplicates(sweep: Path) -> None:
    run = sweep / "1"
    assert find_recordings([run]) == [run / "run.rrd"]
    assert find_recordings([run / "run.rrd", run, sweep / "0"]) == [
        run / "run.rrd",
        sweep / "0" / "run.rrd",
    ]


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda d: d / "missing", "no such file or directory"),
        (lambda d: d / "3", "no .rrd recording found"),
        (lambda d: d / "0" / "result.json", "not a Rerun recording"),
    ],
)
def test_bad_paths_are_user_errors(sweep: Path, make, message: str) -> None:
    with pytest.raises(UserError, match=message):
        find_recordings([make(sweep)])


@pytest.mark.parametrize(
    ("content", "why"),
    [
        (b"", "2/run.rrd: empty (its run ended before the recording began)"),
        (b"not a recording at all", "2/run.rrd: not a Rerun recording (an .rrd file begins"),
    ],
    ids=["empty", "garbage"],
)
def test_a_file_named_rrd_that_is_no_recording_is_a_user_error(sweep, content, why) -> None:
    """Named .rrd, but not one: refused by its first bytes, given or found in a sweep."""
    (sweep / "2" / "run.rrd").write_bytes(content)
    for given in (sweep / "2" / "run.rrd", sweep):
        with pytest.raises(UserError, match=re.escape(why)):
            find_recordings([given])


def test_a_recording_that_is_no_file_is_said_and_left_out(sweep) -> None:
    """In a sweep, a job's run.rrd that is a directory or a dangling link is no recording to
    open: a warning names it, the others open."""
    (sweep / "2" / "run.rrd").unlink()
    (sweep / "2" / "run.rrd").mkdir()
    (sweep / "1" / "run.rrd").unlink()
    (sweep / "1" / "run.rrd").symlink_to(sweep / "nowhere.rrd")
    said: list[str] = []
    found = find_recordings([sweep], warn=said.append)
    assert sweep / "0" / "run.rrd" in found and len(found) == len(set(found))
    assert all("1/run.rrd" not in str(f) and "2/run.rrd" not in str(f) for f in found)
    assert sorted(said) == [
        f"{sweep / '1' / 'run.rrd'}: a dangling link; left out",
        f"{sweep / '2' / 'run.rrd'}: not a file; left out",
    ]


def test_an_empty_path_is_a_user_error() -> None:
    with pytest.raises(UserError, match="an empty path; allowed: a run or sweep directory"):
        find_recordings([""])


def test_viewer_command_is_the_venv_rerun_with_the_files(sweep: Path) -> None:
    files = find_recordings([sweep])
    assert viewer_command(files) == [RERUN_CLI, *map(str, files)]


def test_print_prints_the_command_and_starts_nothing(sweep: Path, capsys) -> None:
    assert view([str(sweep)], dry_run=True) == 0
    out = capsys.readouterr().out.strip()
    assert shlex.split(out) == viewer_command(find_recordings([sweep]))


def test_cli_view_print_and_errors(cli, sweep: Path) -> None:
    proc = cli("view", "--print", str(sweep / "0"))
    assert proc.returncode == 0, proc.stderr
    assert shlex.split(proc.stdout.strip()) == [RERUN_CLI, str(sweep / "0" / "run.rrd")]
    for args in ([str(sweep / "nope")], [str(sweep / "3")], []):
        proc = cli("view", "--print", *args)
        assert proc.returncode == 2
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    proc = cli("view", "--bogus", str(sweep))
    assert proc.returncode == 2 and proc.stderr.startswith("error: unrecognized arguments: --bogus")

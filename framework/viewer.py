"""``python -m framework view PATH...``: open the recordings of runs and sweeps in one Rerun Viewer.

A PATH is a run directory (its ``run.rrd``), a sweep directory (every ``.rrd`` below it, found
recursively: one per job) or an ``.rrd`` file. All of them open in a single Viewer, where they
share the project's default blueprint (:mod:`framework.blueprint`; the same application id)
and can be switched between in the recordings panel, each named by its job directory and
overrides. The Viewer is the ``rerun`` executable installed next to this Python (the venv's
``bin/``), started with the files as arguments; ``--print`` prints that command instead.
"""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from collections.abc import Iterable
from pathlib import Path

from framework.errors import UserError


def _natural_key(path: Path) -> list:
    """Sort job directories 0, 1, 2, ..., 10 by number, not as text."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", str(path))]


def find_recordings(paths: Iterable[str | Path], warn=None) -> list[Path]:
    """The ``.rrd`` files of ``paths`` (files as given, directories searched recursively), in
    natural order and without duplicates. Raises :class:`UserError` for a path that does not
    exist, is not an ``.rrd`` file or holds none, or a recording that cannot be opened; in a
    directory, an ``run.rrd`` that is no file (a directory, a dangling link) is left out and
    said through ``warn``."""
    found: list[Path] = []
    for raw in paths:
        if not str(raw).strip():
            raise UserError("an empty path; allowed: a run or sweep directory, or an .rrd file")
        path = Path(raw)
        if not path.exists():
            raise UserError(f"no such file or directory: {raw}")
        if path.is_file():
            if path.suffix != ".rrd":
                raise UserError(f"not a Rerun recording (.rrd): {raw}")
            files = [path]
        else:
            candidates = sorted(path.rglob("*.rrd"), key=_natural_key)
            files = [p for p in candidates if p.is_file()]
            for p in candidates:
                if not p.is_file() and warn is not None:
                    what = "a dangling link" if p.is_symlink() else "not a file"
                    warn(f"{p}: {what}; left out")
            if not files:
                raise UserError(f"no .rrd recording found in {raw}")
        for f in files:
            problem = _not_a_recording(f)
            if problem:
                raise UserError(f"{f}: {problem}")
        found.extend(f for f in files if f not in found)
    return found


#: the first bytes of every ``.rrd`` file the Rerun SDK writes (RRF2 today)
MAGIC = b"RRF"


def _not_a_recording(path: Path) -> str | None:
    """Why ``path`` is no recording the Viewer can open (None: it begins as one does)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(len(MAGIC))
    except OSError as exc:
        return f"cannot be read ({exc.strerror})"
    if not head:
        return "empty (its run ended before the recording began)"
    if head != MAGIC:
        return (
            f"not a Rerun recording (an .rrd file begins with {MAGIC.decode()}; this one does not)"
        )
    return None


def rerun_executable() -> list[str]:
    """The command that starts the Rerun CLI of this installation: ``rerun`` next to
    ``sys.executable``, else the one on PATH, else ``python -m rerun``."""
    local = Path(sys.executable).parent / "rerun"
    if local.is_file():
        return [str(local)]
    on_path = shutil.which("rerun")
    if on_path:
        return [on_path]
    return [sys.executable, "-m", "rerun"]


def viewer_command(recordings: Iterable[str | Path]) -> list[str]:
    """The command that opens every recording in one Viewer: ``rerun FILE...``."""
    return [*rerun_executable(), *(str(p) for p in recordings)]


def view(paths: list[str], dry_run: bool = False) -> int:
    """The ``view`` verb; returns the exit code (the Viewer's, 2 for bad paths)."""
    try:
        recordings = find_recordings(paths, warn=lambda w: print(f"warning: {w}", file=sys.stderr))
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    command = viewer_command(recordings)
    if dry_run:
        print(shlex.join(command))
        return 0
    print(f"opening {len(recordings)} recording(s) in the Rerun Viewer", file=sys.stderr)
    try:
        return subprocess.call(command)
    except FileNotFoundError:
        print(f"error: cannot start the Rerun Viewer ({command[0]})", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130

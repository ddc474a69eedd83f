"""The artefact cache under ``runs/cache/``: content-keyed, written atomically, locked.

A key is a digest of every setting that changes the artefact, so a changed setting builds a
new artefact and an unchanged one is reused. Writers build into a temporary file and rename it
into place under a file lock: parallel jobs never build the same artefact twice and never read
a half-written one. No file is trusted: one that does not load, or whose bytes are not those
it was built with (a checksum beside it, ``NAME.sha256``), is rebuilt; so is one without a
checksum (built before there were any: nothing says its bytes are what was built).
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import logging
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from filelock import FileLock, Timeout

from framework.errors import UserError

T = TypeVar("T")
#: errors of a cache directory that cannot take a new file: read-only, not allowed, full
UNWRITABLE = frozenset({errno.EROFS, errno.EACCES, errno.EPERM, errno.ENOSPC, errno.EDQUOT})
log = logging.getLogger(__name__)
#: seconds waited on another process's lock before the wait is said (then it goes on waiting)
NOTICE_AFTER_S = 3.0


def digest(*parts: Any) -> str:
    """A short stable digest of JSON-able parts (dict order does not matter)."""
    text = json.dumps(parts, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    """Call ``write(tmp)`` for a temporary file beside ``path``, then rename it into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; artefacts are ordinary files
        write(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_image(path: Path, image: np.ndarray) -> None:
    """Write an OpenCV (BGR) image in the format of ``path``'s suffix. Encoded in memory and
    written by Python, so a full disk is an ``OSError`` with its errno (``cv2.imwrite`` only
    returns False)."""
    import cv2

    ok, data = cv2.imencode(Path(path).suffix or ".png", image)
    if not ok:
        raise ValueError(f"OpenCV cannot encode an image of shape {image.shape} as {path}")
    Path(path).write_bytes(data.tobytes())


def read_image(path: Path) -> Path:
    """``path``, once OpenCV has read it as an image (a cache loader of image artefacts)."""
    import cv2

    if cv2.imread(str(path), cv2.IMREAD_UNCHANGED) is None:
        raise ValueError(f"{path.name} is not an image OpenCV can read")
    return Path(path)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_json(path: Path, data: Any) -> None:
    def write(tmp: Path) -> None:
        tmp.write_text(json.dumps(data, indent=2, default=_json_default) + "\n")

    atomic_write(path, write)


def read_json_object(path: Path) -> dict[str, Any] | None:
    """The JSON object in the file ``path`` (a ``result.json``, say); None when it is missing,
    unreadable or not an object."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _json_default(obj: Any) -> Any:
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


class Cache:
    """Artefacts by kind and key: ``root/kind/key.suffix``."""

    def __init__(self, root: Path | str):
        self.root = Path(root)

    def path(self, kind: str, key: str, suffix: str) -> Path:
        return self.root / kind / f"{key}{suffix}"

    def get_or_build(
        self,
        kind: str,
        key: str,
        suffix: str,
        build: Callable[[Path], None],
        load: Callable[[Path], T],
    ) -> T:
        """Load the artefact, building it first (once, under a lock) when it is missing or
        cannot be loaded (truncated, garbled, of another format: one warning naming the file,
        then it is rebuilt). Temporary files a killed writer left beside it are removed."""
        path = self.path(kind, key, suffix)
        check_slot(path)
        if path.is_file():
            loaded = _try_load(path, load)
            if loaded is not _FAILED:
                return loaded
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with _waiting(FileLock(str(path) + ".lock"), path):
                # another process may have (re)built it while this one waited for the lock
                if path.is_file():
                    loaded = _try_load(path, load, warn=False)
                    if loaded is not _FAILED:
                        return loaded
                path.unlink(missing_ok=True)
                _checksum_path(path).unlink(missing_ok=True)
                for stale in path.parent.glob(f".{path.name}.*"):  # a killed writer's leftovers
                    stale.unlink(missing_ok=True)
                atomic_write(path, build)
                _write_checksum(path)
        except OSError as exc:
            if exc.errno in UNWRITABLE:  # the user's to fix: one line, nothing half-written
                raise UserError(
                    f"cache_dir: cannot write {path} ({exc.strerror}); allowed: a writable "
                    "directory with room for the cache"
                ) from None
            raise
        return load(path)


_FAILED = object()


@contextlib.contextmanager
def _waiting(lock: FileLock, path: Path):
    """Hold ``lock``; a wait of more than :data:`NOTICE_AFTER_S` is said once (another
    process is building ``path``, or a killed one left its lock held on a network file
    system), so that a run never waits without a word."""
    try:
        lock.acquire(timeout=NOTICE_AFTER_S)
    except Timeout:
        log.warning("waiting for %s: another process holds %s (building it)", path, lock.lock_file)
        lock.acquire()
    try:
        yield lock
    finally:
        lock.release()


def check_slot(path: Path) -> None:
    """:class:`UserError` when a directory (or anything but a file) is where the cache keeps
    the file ``path`` or its checksum and lock beside it, or a file where it keeps the
    directory above: not the cache's to remove."""
    for slot in (path, _checksum_path(path), path.with_name(path.name + ".lock")):
        if slot.exists() and not slot.is_file():
            raise UserError(
                f"cache_dir: {slot} is a directory where the cache keeps a file; allowed: a "
                "file, or nothing there (remove it and the cache rebuilds the file)"
            )
    folder = path.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise UserError(
            f"cache_dir: {folder} is a file where the cache keeps a directory; allowed: a "
            "directory, or nothing there"
        )


def load_checked(path: Path, load: Callable[[Path], T]) -> T | None:
    """``load(path)`` if ``path`` is an artefact this cache built (its checksum agrees) and it
    loads; else ``None``, with one warning when the file exists."""
    if not Path(path).is_file():
        return None
    loaded = _try_load(Path(path), load)
    return None if loaded is _FAILED else loaded


def checksum(path: Path) -> str:
    """The SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _checksum_path(path: Path) -> Path:
    return path.with_name(path.name + ".sha256")


def _write_checksum(path: Path) -> None:
    digest_ = checksum(path)
    atomic_write(_checksum_path(path), lambda tmp: tmp.write_text(digest_ + "\n"))


def _try_load(path: Path, load: Callable[[Path], T], warn: bool = True) -> Any:
    """``load(path)``, or :data:`_FAILED` (with a warning) when the file cannot be loaded or
    its bytes disagree with its checksum."""
    stored = _checksum_path(path)
    try:
        expected = stored.read_text().strip()
    except (OSError, UnicodeDecodeError):
        expected = ""
    if checksum(path) != expected:
        if warn:
            why = "its checksum %s disagrees" if expected else "it has no checksum %s"
            log.warning(
                f"cache: %s is not the file it was built as ({why}); rebuilding it",
                path,
                stored.name,
            )
        return _FAILED
    try:
        return load(path)
    except Exception as exc:  # a corrupt or foreign file, whatever the loader raises
        if warn:
            first = (str(exc).splitlines() or [""])[0][:200]
            log.warning(
                "cache: %s cannot be loaded (%s: %s); rebuilding it",
                path,
                type(exc).__name__,
                first,
            )
        return _FAILED

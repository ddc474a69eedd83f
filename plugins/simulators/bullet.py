"""PyBullet, imported without the banner its C extension prints on standard output.

``import pybullet`` writes "pybullet build time: ..." straight to file descriptor 2 (standard
error), past ``sys.stderr``: a run's one-line error (on a bad task, say) would come with it, and
a sweep's console would repeat it for every job. The import runs with descriptor 2 pointed at
the null device (C's buffers flushed there before it is restored); an import error is still
raised as ever, and anything else is as PyBullet leaves it.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from types import ModuleType


def pybullet() -> ModuleType:
    """The ``pybullet`` module (imported once, quietly)."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    with contextlib.suppress(ValueError, OSError, AttributeError):
        sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no descriptor 2 to silence
        import pybullet as module

        return module
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
            import pybullet as module

            _flush_c_streams()  # the banner may wait in a C buffer
    finally:
        os.dup2(saved, 2)
        os.close(saved)
    return module


def _flush_c_streams() -> None:
    """``fflush(NULL)``: C's buffered output streams written out now (to the null device)."""
    with contextlib.suppress(OSError, AttributeError, TypeError):
        ctypes.CDLL(None).fflush(None)

"""Termination signals as interrupts: SIGTERM and SIGHUP (what ``timeout``, docker, CI and
Slurm's time limit send) end a run the way Ctrl-C does.

Inside :func:`interrupts_on_termination` both raise :class:`KeyboardInterrupt` in the main
thread, as Ctrl-C does, once (further ones are ignored), so the same code closes the run: the
servo loop stops, worker processes are shut down, ``result.json`` says ``interrupted``, the
recording is completed and the process exits with code 130.
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

SIGNALS = tuple(s for s in (signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s is not None)


def _raise(signum: int, frame: Any) -> None:
    # One interrupt is enough: a second one (a double Ctrl-C, Slurm's SIGTERM after the
    # user's) would break into the closing of the run's files and leave a traceback.
    ignore_further()
    raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")


@contextmanager
def interrupts_on_termination() -> Iterator[None]:
    """SIGINT, SIGTERM and SIGHUP raise :class:`KeyboardInterrupt` while the block runs, the
    first of them only: from then on the process ignores them, to its exit (in the main thread
    only: elsewhere signals cannot be handled)."""
    with _handling(_raise):
        yield


@contextmanager
def _handling(handler: Any) -> Iterator[None]:
    """``handler`` for SIGINT, SIGTERM and SIGHUP while the block runs (in the main thread:
    elsewhere signals cannot be handled), except where the process was started to ignore one
    (``nohup``, a shell's background job); then the handlers as before, unless an interrupt
    came (the process ignores them from then on)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {
        s: signal.signal(s, handler)
        for s in (signal.SIGINT, *SIGNALS)
        if signal.getsignal(s) is not signal.SIG_IGN
    }
    try:
        yield
    finally:
        for s, before in previous.items():
            if signal.getsignal(s) is handler:
                signal.signal(s, before)


def ignore_further() -> None:
    """After an interrupt has been handled: a second Ctrl-C (or SIGTERM) while the process
    closes its files must not interrupt that (it would leave a traceback from an exit hook)."""
    if threading.current_thread() is threading.main_thread():
        for s in (signal.SIGINT, *SIGNALS):
            signal.signal(s, signal.SIG_IGN)


def _exit(signum: int, frame: Any) -> None:
    os.write(2, b"interrupted\n")
    os._exit(130)


@contextmanager
def exits_on_interrupt() -> Iterator[None]:
    """SIGINT, SIGTERM and SIGHUP end the process at once, with one line and exit code 130,
    while the block runs: for the time before a run begins (the checks, Hydra composing the
    config, a sweep between its jobs), when nothing is open that needs closing. An exception
    raised there instead would land anywhere in the libraries' code, and some turn it into
    an error of their own (an interrupt inside OmegaConf came out as its AttributeError). A
    run inside the block installs :func:`interrupts_on_termination` for its own time."""
    with _handling(_exit):
        yield

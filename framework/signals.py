"""Termination signals as interrupts: SIGTERM and SIGHUP (what ``timeout``, docker, CI and
Slurm's time limit send) end a run the way Ctrl-C does.

Inside :func:`interrupts_on_termination` both raise :class:`KeyboardInterrupt` in the main
thread, as Ctrl-C does, once (further ones are ignored), so the same code closes the run: the
servo loop stops, worker processes are shut down, ``result.json`` says ``interrupted``, the
recording is completed and the process exits with code 130.

In a sweep whose jobs run in worker processes (``hydra/launcher=joblib``) the process that
launched it stops them all and reports once (:mod:`framework.sweep_interrupt`); a worker's
interrupted run parks it instead of ending it.
"""

from __future__ import annotations

import atexit
import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from framework import sweep_interrupt

SIGNALS = tuple(s for s in (signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s is not None)


#: whether the block of :func:`interrupts_on_termination` under way has had its interrupt
_raised = False
#: that interrupt, until it has left the block: raised where it cannot propagate (a weakref
#: callback, a ``__del__``), Python only reports it as "Exception ignored" and goes on
_pending: str | None = None


def _raise(signum: int, frame: Any) -> None:
    # One interrupt is enough: a second one (a double Ctrl-C, Slurm's SIGTERM after the
    # user's) would break into the closing of the run's files and leave a traceback.
    global _raised, _pending
    ignore_further()
    _raised = True
    _pending = f"signal {signal.Signals(signum).name}"
    raise KeyboardInterrupt(_pending)


def raise_pending() -> None:
    """Raise the interrupt again if it was swallowed on its way (:data:`_pending`): the servo
    loop asks every cycle, and the block of :func:`interrupts_on_termination` at its end, so
    a SIGTERM that landed in a weakref callback still ends the run (and a sweep)."""
    if _pending is not None and threading.current_thread() is threading.main_thread():
        raise KeyboardInterrupt(_pending)


@contextmanager
def interrupts_on_termination() -> Iterator[None]:
    """SIGINT, SIGTERM and SIGHUP raise :class:`KeyboardInterrupt` while the block runs, the
    first of them only: from then on the process ignores them, to its exit (in the main thread
    only: elsewhere signals cannot be handled). In a sweep's worker process, once the block is
    over, an interrupt parks the worker until its next run
    (:func:`framework.sweep_interrupt.park_between_jobs`).

    An error that comes out of the block after its interrupt is the interrupt's (it landed in
    a library that made an error of its own of it: OmegaConf's AttributeError): it leaves as
    a :class:`KeyboardInterrupt`, the error as its cause."""
    global _raised, _pending
    _raised = interrupted = False
    _pending = None
    try:
        with _handling(_raise), _swallowed_quietly():
            yield
            raise_pending()  # it landed where it could not propagate, after the last cycle
    except KeyboardInterrupt:  # the run's end (a worker parks: framework.app)
        interrupted = True
        raise
    except Exception as exc:
        if not _raised:
            raise
        interrupted = True
        raise KeyboardInterrupt(f"interrupted ({type(exc).__name__} on the way)") from exc
    finally:
        _pending = None
        if not interrupted:
            _between_jobs()


@contextmanager
def _swallowed_quietly() -> Iterator[None]:
    """While the block runs, the interrupt of :func:`_raise` swallowed where it cannot
    propagate is not printed ("Exception ignored in ...", a traceback): it is raised again
    (:func:`raise_pending`). Every other unraisable exception is reported as before."""
    before = sys.unraisablehook

    def hook(unraisable: Any) -> None:
        if not (_pending is not None and isinstance(unraisable.exc_value, KeyboardInterrupt)):
            before(unraisable)

    sys.unraisablehook = hook
    try:
        yield
    finally:
        sys.unraisablehook = before


def _between_jobs() -> None:
    """In a sweep's worker, once its run is over (not interrupted): the handlers for the time
    until its next run."""
    if sweep_interrupt.in_worker() and threading.current_thread() is threading.main_thread():
        sweep_interrupt.park_between_jobs()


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
    # a signal mask is inherited across exec: a process started by one that blocks these
    # (a test runner's thread, a process manager) would hold them pending, never handled
    signal.pthread_sigmask(signal.SIG_UNBLOCK, set(previous))
    try:
        yield
    finally:
        for s, before in previous.items():
            if signal.getsignal(s) is handler:
                signal.signal(s, before)


def ignore_further() -> None:
    """After an interrupt has been handled: a second Ctrl-C (or SIGTERM) while the process
    closes its files must not interrupt that (it would leave a traceback from an exit hook).

    In a sweep's worker, a handler that does nothing rather than ``SIG_IGN``: Ctrl-C and the
    launcher's SIGTERM often arrive together there, and a signal that came before the switch
    to ``SIG_IGN`` is reported by Python as "ignored due to race condition". Elsewhere
    ``SIG_IGN``, which holds to the very exit (Python resets its own handlers as it exits);
    a worker never exits that way (:func:`framework.sweep_interrupt.park`)."""
    if threading.current_thread() is threading.main_thread():
        ignored = _ignore if sweep_interrupt.in_worker() else signal.SIG_IGN
        for s in (signal.SIGINT, *SIGNALS):
            if signal.getsignal(s) is not signal.SIG_IGN:
                signal.signal(s, ignored)


def _ignore(signum: int, frame: Any) -> None:
    """An interrupt after the first: nothing to do."""


def _exit(signum: int, frame: Any) -> None:
    ignore_further()  # stopping a sweep's workers takes a moment: a second Ctrl-C changes nothing
    if sweep_interrupt.stop_sweep(frame):
        # its workers are gone and its report written: the exit unwinds the launcher, which
        # releases the pool's locks and temporary folders (loky warns of them otherwise)
        raise SystemExit(130)
    if sweep_interrupt.kill_workers():  # a sweep's idle ones, once its jobs have ended
        atexit._run_exitfuncs()  # their pool's locks and folders released, as at an exit
    os.write(2, b"interrupted\n")
    os._exit(130)


@contextmanager
def exits_on_interrupt() -> Iterator[None]:
    """SIGINT, SIGTERM and SIGHUP end the process at once, with one line and exit code 130,
    while the block runs: for the time before a run begins (the checks, Hydra composing the
    config, a sweep between its jobs), when nothing is open that needs closing. An exception
    raised there instead would land anywhere in the libraries' code, and some turn it into
    an error of their own (an interrupt inside OmegaConf came out as its AttributeError). A
    run inside the block installs :func:`interrupts_on_termination` for its own time. A sweep
    launched inside the block whose jobs run in worker processes is stopped as a whole
    (:func:`framework.sweep_interrupt.stop_sweep`); the workers know this process as their
    launcher."""
    sweep_interrupt.mark_launcher()
    with _handling(_exit):
        yield

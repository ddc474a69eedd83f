"""Work spread over worker processes, each with its own rig, with a progress bar.

Teach-in and training runs are embarrassingly parallel: every item needs a simulator, an
extractor and a matcher, and nothing else. Workers (joblib's process pool) build one rig per
process from the config and keep it for all the items they are given; OpenCV is limited to one
thread per worker so that two workers really use two cores.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import cv2
from joblib import Parallel, delayed
from threadpoolctl import threadpool_limits
from tqdm import tqdm

from framework.cache import digest
from framework.rig import Rig
from framework.schema import Config

T = TypeVar("T")
R = TypeVar("R")

_RIGS: dict[str, Rig] = {}
#: in a worker: whether the parent-death signal is set, and the parent's pid
_BOUND = False
_PARENT = 0


def available_cores() -> int:
    """Cores this process may run on (a Slurm allocation or taskset, not the whole node)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def resolve_workers(workers: int) -> int:
    """``workers`` from a config: 0 means one per available core."""
    return available_cores() if workers <= 0 else workers


def _rig(cfg: Config) -> Rig:
    key = digest(cfg)
    if key not in _RIGS:
        cv2.setNumThreads(1)
        threadpool_limits(limits=1)  # and numpy's BLAS (a worker is one core's)
        _RIGS[key] = Rig.build(cfg)
    return _RIGS[key]


def _die_with_parent() -> None:
    """In a worker: end when the process that started the pool dies, even killed outright
    (SIGKILL runs no handler that could stop the workers; Linux's parent-death signal does).
    Elsewhere the pool's own shutdown is all there is."""
    global _BOUND
    if _BOUND or not sys.platform.startswith("linux"):
        return
    import ctypes
    import signal

    _BOUND = True
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG: SIGTERM when the parent goes
    if os.getppid() != _PARENT:  # it went before the signal was set
        os._exit(1)


def _call(cfg: Config, fn: Callable[[Rig, Any], Any], item: Any, parent: int) -> Any:
    global _PARENT
    if os.getpid() != parent:  # in a worker process; joblib runs a pool asked for inside
        _PARENT = parent  # another pool's worker (a joblib sweep's job) in that very process
        _die_with_parent()
    return fn(_rig(cfg), item)


def parallel_map(
    cfg: Config,
    fn: Callable[[Rig, T], R],
    items: Sequence[T],
    workers: int,
    desc: str,
    rig: Rig | None = None,
) -> list[R]:
    """``[fn(rig, item) for item in items]``, in order, over ``workers`` processes.

    With one worker (or one item) everything runs here, on ``rig`` if given. ``fn`` must be a
    module-level function (it is sent to the workers by reference).
    """
    workers = min(resolve_workers(workers), max(1, len(items)))
    show = len(items) >= 4
    if workers == 1:
        local = rig or Rig.build(cfg)
        try:
            return [fn(local, item) for item in tqdm(items, desc=desc, disable=not show)]
        finally:
            if rig is None:
                local.close()
    jobs = Parallel(n_jobs=workers, return_as="generator")(
        delayed(_call)(cfg, fn, item, os.getpid()) for item in items
    )
    try:
        return list(tqdm(jobs, total=len(items), desc=desc, disable=not show))
    except BaseException:  # an interrupt (or a failed item): no worker goes on writing
        stop_workers()
        raise


def stop_workers() -> None:
    """Kill joblib's worker processes (they would otherwise finish their items, orphaned)."""
    from joblib.externals.loky import get_reusable_executor

    get_reusable_executor().shutdown(wait=False, kill_workers=True)

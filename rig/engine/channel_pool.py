"""Independent per-channel analyses on both cores: a small pool of worker processes.

Threads help little here: the Allan sums are many short numpy calls on cache-sized chunks, and
handing the GIL back and forth between two threads around each call costs about as much as the
calls (bench/bench_channel_pool.py, six channels of a simulated day: two threads 1.26x faster than
one, two processes 1.77x). The
workers come from a forkserver started from a clean interpreter that has already imported the
analysis modules, so a worker starts in milliseconds and never inherits the rig's threads, serial
ports or event loop. Where there is one core, or the pool cannot be used, the work runs here.

As with any multiprocessing in Python, a script that starts runs through the engine API must keep its
top level behind ``if __name__ == "__main__":`` (the forkserver imports the main module).
"""

from __future__ import annotations

import atexit
import logging
import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any, TypeVar

T = TypeVar("T")
log = logging.getLogger(__name__)

WORKERS = 2
_PRELOAD = ["analysis.self_noise", "rig.engine.channel_jobs"]
_pool: ProcessPoolExecutor | None = None
_exit_hook_set = False
#: True in a worker process of the pool
in_worker = False


def _mark_worker() -> None:
    global in_worker
    in_worker = True


def _get_pool() -> ProcessPoolExecutor | None:
    global _pool, _exit_hook_set
    if _pool is None and (os.cpu_count() or 1) >= 2 and os.environ.get("SIXCAL_ANALYSIS_PROCESSES") != "0":
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(_PRELOAD)
        if not _exit_hook_set:
            atexit.register(shutdown)
            _exit_hook_set = True
        _pool = ProcessPoolExecutor(max_workers=WORKERS, mp_context=ctx, initializer=_mark_worker)
    return _pool


def warm_up() -> None:
    """Start the workers now (they import the analysis modules on the other core while the rig runs)."""
    pool = _get_pool()
    if pool is not None:
        pool.submit(int)


def shutdown() -> None:
    global _pool
    if _pool is not None:
        _pool.shutdown(wait=True, cancel_futures=True)
        _pool = None


def map_channels(fn: Callable[..., T], jobs: Sequence[tuple[Any, ...]]) -> list[T]:
    """``fn(*job)`` for every job, in order; the first job's error is raised as in a plain loop.

    ``fn`` must be a module-level function and the jobs' arguments picklable.
    """
    pool = _get_pool() if len(jobs) > 1 else None
    if pool is not None:
        try:
            return list(pool.map(fn, *zip(*jobs, strict=True)))
        except BrokenProcessPool as exc:  # a worker died (killed, out of memory): do the work here
            log.warning("analysis worker processes failed (%s); analysing in the rig's process", exc)
            shutdown()
    return [fn(*job) for job in jobs]

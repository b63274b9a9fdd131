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
import contextlib
import logging
import multiprocessing
import os
import select
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any, TypeVar

T = TypeVar("T")
log = logging.getLogger(__name__)

WORKERS = 2
_PRELOAD = ["analysis.self_noise", "rig.engine.channel_jobs"]
_pool: ProcessPoolExecutor | None = None
_exit_hook_set = False
_unusable = False  # starting the workers failed once: not tried again in this process
#: True in a worker process of the pool
in_worker = False


def _mark_worker(rig_pid: int) -> None:
    global in_worker
    in_worker = True
    threading.Thread(target=_exit_with_the_rig, args=(rig_pid,), name="rig-watch", daemon=True).start()


def _exit_with_the_rig(rig_pid: int) -> None:
    """End this worker when the rig's process ends, however it ends.

    A pool's workers wait for their next job on a pipe whose write end they hold themselves, so a rig
    killed without shutting its pool down (kill -9, a power supply switched off under a UPS) left them
    and their forkserver waiting for ever, some 350 MB each time.
    """
    try:
        fd = os.pidfd_open(rig_pid)
    except ProcessLookupError:
        os._exit(0)
    except (AttributeError, OSError):  # no pidfd (not Linux 5.3+): look every few seconds
        while True:
            time.sleep(2.0)
            try:
                os.kill(rig_pid, 0)
            except ProcessLookupError:
                os._exit(0)
            except PermissionError:
                continue
    select.select([fd], [], [])  # readable when the process has ended
    os._exit(0)


@contextlib.contextmanager
def _real_stderr() -> Iterator[None]:
    """The process's own stderr while worker processes start.

    multiprocessing's resource tracker hands ``sys.stderr.fileno()`` to the process it starts; a TUI
    (Textual) replaces ``sys.stderr`` with a capture whose ``fileno()`` is -1, and starting fails with
    "bad value(s) in fds_to_keep". The tracker starts once per process, so this is brief.
    """
    saved = sys.stderr
    try:
        usable = saved is not None and saved.fileno() >= 0
    except (AttributeError, OSError, ValueError):
        usable = False
    if not usable and sys.__stderr__ is not None:
        sys.stderr = sys.__stderr__
    try:
        yield
    finally:
        sys.stderr = saved


def _get_pool() -> ProcessPoolExecutor | None:
    global _pool, _exit_hook_set, _unusable
    if _pool is None and not _unusable and (os.cpu_count() or 1) >= 2 \
            and os.environ.get("SIXCAL_ANALYSIS_PROCESSES") != "0":
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(_PRELOAD)
        if not _exit_hook_set:
            atexit.register(shutdown)
            _exit_hook_set = True
        try:
            with _real_stderr():
                _pool = ProcessPoolExecutor(max_workers=WORKERS, mp_context=ctx, initializer=_mark_worker,
                                            initargs=(os.getpid(),))
        except (OSError, ValueError) as exc:
            _give_up(exc)
    return _pool


def _give_up(exc: BaseException) -> None:
    """No worker processes in this process any more: the analyses run here (slower, same results)."""
    global _unusable
    log.warning("analysis worker processes cannot be used (%s); analysing in the rig's process", exc)
    _unusable = True
    shutdown()


def _submit_all(pool: ProcessPoolExecutor, fn: Callable[..., T],
                jobs: Sequence[tuple[Any, ...]]) -> list[Future[T]] | None:
    """``fn(*job)`` of every job handed to the pool, or None when its workers cannot be started."""
    try:
        with _real_stderr():  # a submit may start a worker
            return [pool.submit(fn, *job) for job in jobs]
    except (OSError, ValueError, BrokenProcessPool) as exc:
        _give_up(exc)
        return None


def warm_up() -> None:
    """Start the workers now (they import the analysis modules on the other core while the rig runs)."""
    pool = _get_pool()
    if pool is not None:
        _submit_all(pool, int, [()])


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
    futures = _submit_all(pool, fn, jobs) if pool is not None else None
    if futures is not None:
        try:
            return [f.result() for f in futures]
        except BrokenProcessPool as exc:  # a worker died (killed, out of memory): do the work here
            log.warning("analysis worker processes failed (%s); analysing in the rig's process", exc)
            shutdown()
    return [fn(*job) for job in jobs]

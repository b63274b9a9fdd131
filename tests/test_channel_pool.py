"""Per-channel analyses on worker processes: the same results as in process, errors in channel order."""

from __future__ import annotations

import os

import pytest

from rig.engine import channel_pool


def _square_or_fail(x: int) -> int:
    if x < 0:
        raise ValueError(f"negative {x}")
    return x * x


def _pid(_: int) -> int:
    return os.getpid()


def test_jobs_come_back_in_order_from_other_processes():
    if (os.cpu_count() or 1) < 2:
        pytest.skip("one core: the pool is not used")
    assert channel_pool.map_channels(_square_or_fail, [(i,) for i in range(7)]) == [i * i for i in range(7)]
    pids = set(channel_pool.map_channels(_pid, [(i,) for i in range(6)]))
    assert os.getpid() not in pids


def test_the_first_failing_job_raises_as_in_a_plain_loop():
    with pytest.raises(ValueError, match="negative -2"):
        channel_pool.map_channels(_square_or_fail, [(1,), (-2,), (-3,)])


def test_a_single_job_and_a_disabled_pool_run_here(monkeypatch):
    assert channel_pool.map_channels(_pid, [(0,)]) == [os.getpid()]
    channel_pool.shutdown()
    monkeypatch.setenv("SIXCAL_ANALYSIS_PROCESSES", "0")
    assert channel_pool.map_channels(_pid, [(0,), (1,)]) == [os.getpid()] * 2


def test_a_dead_worker_falls_back_to_this_process(monkeypatch):
    from concurrent.futures.process import BrokenProcessPool

    class Broken:
        def map(self, *a, **k):
            raise BrokenProcessPool("a worker was killed")

        def shutdown(self, **k):
            pass

    monkeypatch.setattr(channel_pool, "_pool", Broken())
    assert channel_pool.map_channels(_square_or_fail, [(2,), (3,)]) == [4, 9]
    assert channel_pool._pool is None  # a fresh pool next time


def _is_worker(_: int) -> bool:
    return channel_pool.in_worker


def test_workers_know_they_are_workers_and_the_rig_process_does_not():
    # a worker forgets its reads after each job; the rig's process keeps its cache for the next step
    if (os.cpu_count() or 1) < 2:
        pytest.skip("one core: the pool is not used")
    channel_pool.shutdown()
    assert channel_pool.map_channels(_is_worker, [(0,), (1,)]) == [True, True]
    assert not channel_pool.in_worker

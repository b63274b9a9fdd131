"""Per-channel analyses on worker processes: the same results as in process, errors in channel order."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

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
    assert channel_pool.map_channels(os.getpid, [(), ()]) == [os.getpid()] * 2


def test_a_dead_worker_falls_back_to_this_process(monkeypatch):
    from concurrent.futures.process import BrokenProcessPool

    class Killed:
        def result(self):
            raise BrokenProcessPool("a worker was killed")

    class Broken:
        def submit(self, *a, **k):
            return Killed()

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


REPO = Path(__file__).resolve().parents[1]


def _fresh_interpreter(tmp_path: Path, prelude: str, main: str) -> list[str]:
    """The command of a fresh interpreter running ``main`` (this process's resource tracker and pool
    may be running already), with the pool imported and the forkserver's ``__main__`` guard."""
    script = tmp_path / "pool_script.py"
    body = "".join(f"    {line}\n" for line in main.strip().splitlines())
    script.write_text(f"import os, sys, time\nfrom rig.engine import channel_pool\n{prelude}"
                      f"if __name__ == '__main__':\n{body}")
    return [sys.executable, str(script)]


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(REPO)}


def test_workers_start_while_a_tui_holds_stderr(tmp_path):
    # as the TUI runs: Textual replaces sys.stderr with a capture whose fileno() is -1, and the
    # resource tracker multiprocessing starts with the first worker passes that number on
    if (os.cpu_count() or 1) < 2:
        pytest.skip("one core: the pool is not used")
    cmd = _fresh_interpreter(tmp_path, (
        "class Capture:\n"
        "    def write(self, text): return len(text)\n"
        "    def flush(self): pass\n"
        "    def fileno(self): return -1\n"), """
sys.stderr = Capture()
channel_pool.warm_up()
pids = set(channel_pool.map_channels(os.getpid, [(), ()]))
print('workers' if os.getpid() not in pids else 'here', flush=True)
""")
    out = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=120, env=_env())
    # before: ValueError: bad value(s) in fds_to_keep, and the TUI's run could not start
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "workers"


def test_workers_end_with_a_rig_that_is_killed(tmp_path):
    # a pool's workers wait on a pipe whose write end they hold themselves: a rig killed with -9 left
    # them, and their forkserver, waiting for ever (one pair per killed run, found after the suite)
    if (os.cpu_count() or 1) < 2:
        pytest.skip("one core: the pool is not used")
    cmd = _fresh_interpreter(tmp_path, "", """
channel_pool.warm_up()
print(*set(channel_pool.map_channels(os.getpid, [(), (), (), ()])), flush=True)
time.sleep(600)
""")
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, text=True, env=_env())
    try:
        workers = [int(p) for p in proc.stdout.readline().split()]
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert workers and proc.pid not in workers

    def alive(pid: int) -> bool:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True

    deadline = time.monotonic() + 60.0  # the OS's own time: a process ending is no simulated event
    while any(alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(alive(p) for p in workers)  # before: still there an hour later

"""One process per run directory: a second run/resume is refused naming the holder; a dead holder blocks nothing."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from drivers.virtual_time import run_virtual
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG, REPO_ROOT, load_rig_doc, load_sensors
from rig.engine.operator import ScriptedOperator
from rig.engine.runlock import LOCK_NAME, RunLock, RunLocked
from rig.procedure import load_plan
from rig.sessions import start_run

HOLDER = textwrap.dedent("""
    import sys
    from rig.engine.runlock import RunLock
    lock = RunLock(sys.argv[1], "resume")
    lock.acquire()
    print("locked", flush=True)
    sys.stdin.read()  # hold the lock until the test closes our stdin (or kills us)
""")


def wait_for(predicate, timeout: float = 30.0) -> bool:
    # polls another process's progress (real time is the only clock it shares with us)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.05)
    return False


@pytest.fixture
def holder(tmp_path: Path):
    """A second real process holding the lock on ``tmp_path / 'run'``."""
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "run.json").write_text(json.dumps({"run_id": "run", "sensor": "0083"}))
    proc = subprocess.Popen([sys.executable, "-c", HOLDER, str(run_dir)], cwd=REPO_ROOT,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "locked", proc.stderr.read() if proc.stderr else ""
        yield run_dir, proc
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(10)


def test_second_process_is_refused_with_the_holders_pid_host_and_start(holder):
    run_dir, proc = holder
    with pytest.raises(RunLocked) as err:
        RunLock(run_dir, "resume").acquire()
    msg = str(err.value)
    assert f"pid {proc.pid}" in msg and socket.gethostname() in msg and "started 20" in msg
    # the failed attempt left the holder's details in place
    assert json.loads((run_dir / LOCK_NAME).read_text())["pid"] == proc.pid


def test_rig_resume_on_a_held_run_exits_2_naming_the_holder(holder):
    run_dir, proc = holder
    res = subprocess.run([sys.executable, "-m", "rig.cli", "resume", str(run_dir), "--yes"], cwd=REPO_ROOT,
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2, res.stderr
    assert f"pid {proc.pid}" in res.stderr and "Traceback" not in res.stderr


def test_a_lock_left_by_a_killed_process_does_not_block(holder):
    run_dir, proc = holder
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(10)
    assert json.loads((run_dir / LOCK_NAME).read_text())["pid"] == proc.pid  # stale file left behind
    with RunLock(run_dir, "resume"):
        assert json.loads((run_dir / LOCK_NAME).read_text())["pid"] == os.getpid()
    with RunLock(run_dir, "resume"):  # released on exit: taken again at once
        pass


def test_rig_run_holds_its_run_directory_while_it_runs(tmp_path):
    proc_file = tmp_path / "proc.yaml"
    proc_file.write_text("procedure: lockcheck\nrequires: [imu]\nsteps:\n  - record: 1 s\n")
    cfg, doc = load_rig_doc(DEFAULT_SIM_RIG)
    plan = load_plan(proc_file, cfg, rig_doc=doc, sensor=load_sensors(DEFAULT_SENSORS).get("0083"))
    seen: list[str] = []

    class Stop(Exception):
        pass

    def started(run_id: str, run_dir: Path) -> None:
        with pytest.raises(RunLocked) as err:
            RunLock(run_dir, "resume").acquire()
        seen.append(str(err.value))
        raise Stop  # nothing more to learn: end the run before the rig connects

    with pytest.raises(Stop):
        run_virtual(start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS, sensor_serial="0083",
                              runs_dir=tmp_path / "runs", operator=ScriptedOperator(), on_started=started))
    assert seen and f"pid {os.getpid()}" in seen[0] and "`rig run`" in seen[0]
    run_dir = next(p for p in (tmp_path / "runs").iterdir() if p.is_dir())
    with RunLock(run_dir, "resume"):  # released when the run ended
        pass


@pytest.mark.parametrize("kind", ["symlink", "fifo"])
def test_a_run_lock_that_is_not_a_regular_file_is_refused_not_written_through(tmp_path, kind):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    if kind == "symlink":
        (run_dir / LOCK_NAME).symlink_to(victim)
    else:
        os.mkfifo(run_dir / LOCK_NAME)
    why = "a symlink" if kind == "symlink" else r"not a regular file \(a FIFO\)"
    with pytest.raises(RunLocked, match=rf"run.lock: {why}, not a lock file: the run directory is damaged"):
        RunLock(run_dir, "resume").acquire()
    assert victim.read_text() == "precious\n"  # was: the holder's details written over it

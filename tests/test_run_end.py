"""Every run that started ends its journal with a ``run_end``: a failed connect too (else the summary
says "unknown"), and a SIGTERM while the run starts (else the index stays at 'running')."""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
import time

from rig.config import DEFAULT_SIM_RIG, REPO_ROOT
from rig.engine.events import RunEnd
from rig.engine.journal import read_journal
from rig.engine.runstore import RunIndex
from rig.run_summary import summary_lines
from tests.engine_runs import go, plan_for


def test_a_failed_connect_writes_its_run_end(tmp_path, monkeypatch):
    async def refuse(*args, **kwargs):
        raise OSError("connection refused")

    monkeypatch.setattr("rig.engine.session.open_rig", refuse)
    plan = plan_for(tmp_path, "procedure: q\nrequires: [imu]\nsteps:\n  - record: 1 min\n")
    out = go(plan, DEFAULT_SIM_RIG, tmp_path, lambda engine: asyncio.sleep(0))
    end = list(read_journal(out.run_dir))[-1]
    assert isinstance(end, RunEnd)
    assert (end.status, end.message) == ("failed", "could not connect the rig: connection refused")
    lines, _ = summary_lines(out.run_dir)
    assert lines[0] == f"run {out.run_dir.name}: failed (could not connect the rig: connection refused)"  # was 'unknown'


def test_sigterm_while_the_run_starts_ends_it_with_run_end_and_its_status_in_the_index(tmp_path):
    runs = tmp_path / "runs"
    # at the slowest speed the connect (20 simulated seconds: the IMU's first frames) takes half an
    # hour of real time, so the signal surely comes while the rig is being connected
    cmd = [sys.executable, "-m", "rig.cli", "run", "procedures/self_noise.yaml", "--sim", "--sensor", "0083",
           "--speed", "0.01", "--yes", "--runs-dir", str(runs)]
    proc = subprocess.Popen(cmd, cwd=REPO_ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120.0
        while not (runs.is_dir() and any(p.is_dir() for p in runs.iterdir())):
            assert proc.poll() is None and time.monotonic() < deadline, "no run directory appeared"
            time.sleep(0.01)  # polling another process: real time is the only clock we share
        os.kill(proc.pid, signal.SIGTERM)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err.decode()  # was -15: killed, nothing recorded
    run_dir = next(p for p in runs.iterdir() if p.is_dir())
    end = list(read_journal(run_dir))[-1]
    assert isinstance(end, RunEnd) and end.status == "aborted"
    assert end.message == "interrupted by SIGTERM while connecting the rig"
    row = RunIndex(runs / "index.sqlite").run(run_dir.name)
    assert row is not None and (row["status"], row["message"]) == ("aborted", end.message)  # was 'running'
    assert f"run {run_dir.name} aborted: interrupted by SIGTERM while connecting the rig" in err.decode()
    assert out.decode().strip() == str(run_dir)

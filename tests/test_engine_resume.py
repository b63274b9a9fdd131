"""Kill a run with SIGKILL mid-recording, resume it, and check nothing recorded before the kill is lost."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import obspy

from rig.config import REPO_ROOT
from rig.engine.journal import read_journal
from rig.engine.runstore import RunIndex


def archive(run_dir):
    out = {}
    for cha in ("HJY", "HNZ"):
        st = obspy.Stream()
        for f in sorted((run_dir / "data").rglob(f"*.{cha}.D.*")):
            st += obspy.read(str(f))
        out[cha] = st
    return out


def wait_for(predicate, timeout=60.0):
    # waits on another process (real time is the only clock it shares with us)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.1)
    return False


def test_sigkill_then_resume_keeps_every_sample(tmp_path):
    runs = tmp_path / "runs"
    cmd = [sys.executable, "-m", "rig.cli", "run", "procedures/self_noise.yaml", "--sim", "--sensor", "0083",
           "--speed", "100", "--set", "duration=20 min", "--yes", "--runs-dir", str(runs)]
    proc = subprocess.Popen(cmd, cwd=REPO_ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        def recorded_enough():
            files = list(runs.rglob("*.HJY.D.*"))
            return bool(files) and files[0].stat().st_size > 20_000
        assert wait_for(recorded_enough), proc.stderr.read().decode() if proc.poll() is not None else "no data"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    run_dir = next(p for p in runs.iterdir() if p.is_dir())
    before = archive(run_dir)
    n_before = sum(tr.stats.npts for tr in before["HJY"])
    assert n_before > 1000
    assert RunIndex(runs / "index.sqlite").run(run_dir.name)["status"] == "running"  # died, never closed

    res = subprocess.run([sys.executable, "-m", "rig.cli", "resume", run_dir.name, "--runs-dir", str(runs),
                          "--yes"], cwd=REPO_ROOT, capture_output=True, text=True, timeout=180)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip().endswith(run_dir.name)

    after = archive(run_dir)
    for cha, st in before.items():
        old = st.copy().merge()[0]
        assert not [g for g in after[cha].get_gaps() if g[6] < 0], "overlapping data after resume"
        new = after[cha].copy().merge(method=1)  # the outage becomes a masked gap
        assert len(new) == 1
        tr = new[0]
        i0 = int(round((old.stats.starttime - tr.stats.starttime) * 100))
        assert i0 == 0
        assert np.array_equal(np.asarray(tr.data[: old.stats.npts]), old.data)  # every earlier sample kept
        assert tr.stats.npts > old.stats.npts
    events = list(read_journal(run_dir))
    resume = [e for e in events if e.event == "resume"]
    assert len(resume) == 1 and resume[0].reopened_segments == ["noise/ambient"]
    assert events[-1].event == "run_end" and events[-1].status == "completed"
    assert RunIndex(runs / "index.sqlite").run(run_dir.name)["status"] == "completed"
    assert json.loads((run_dir / "run.json").read_text())["run_id"] == run_dir.name


def test_ctrl_c_aborts_into_a_safe_state_and_keeps_the_data(tmp_path):
    runs = tmp_path / "runs"
    cmd = [sys.executable, "-m", "rig.cli", "run", "procedures/heat_soak.yaml", "--sim", "--sensor", "0083",
           "--speed", "100", "--yes", "--runs-dir", str(runs)]
    proc = subprocess.Popen(cmd, cwd=REPO_ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        assert wait_for(lambda: any(f.stat().st_size > 5_000 for f in runs.rglob("*.HNZ.D.*")))
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err.decode()
    run_dir = next(p for p in runs.iterdir() if p.is_dir())
    assert out.decode().strip().endswith(run_dir.name)
    events = list(read_journal(run_dir))
    kinds = [e.event for e in events]
    assert "abort" in kinds and kinds[-1] == "run_end"
    assert any(e.event == "safe_state" and e.action == "heater_off" for e in events)
    recording = next(e for e in events if e.event == "recording")
    assert recording.written == recording.frames > 0  # everything received was written
    assert sum(tr.stats.npts for tr in archive(run_dir)["HNZ"]) == recording.written
    assert RunIndex(runs / "index.sqlite").run(run_dir.name)["status"] == "aborted"


def test_resume_resoaks_when_the_temperature_left_its_band(tmp_path):
    runs = tmp_path / "runs"
    cmd = [sys.executable, "-m", "rig.cli", "run", "procedures/heat_soak.yaml", "--sim", "--sensor", "0083",
           "--speed", "400", "--set", "temperature=25 degC", "--set", "tolerance=1 K", "--set", "soak=4 h",
           "--yes", "--runs-dir", str(runs)]
    proc = subprocess.Popen(cmd, cwd=REPO_ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        # killed while soaking: once the wait for stability has ended (its `stable` line comes before its
        # end, and a kill between the two, seen on a loaded machine, repeats the wait rather than
        # re-soaking) and well before the 4 h soak is over (36 s of real time at 400x)
        def soaking():
            js = list(runs.glob("*/journal.jsonl"))
            return bool(js) and any('"event": "action_start"' in ln and '"kind": "record"' in ln
                                    for ln in js[0].read_text().splitlines())
        assert wait_for(soaking, timeout=90)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    run_dir = next(p for p in runs.iterdir() if p.is_dir())
    # the restarted (simulated) chamber is back at ambient, 10 K out of the band: the soak is repeated
    res = subprocess.run([sys.executable, "-m", "rig.cli", "resume", str(run_dir), "--yes"],
                         cwd=REPO_ROOT, capture_output=True, text=True, timeout=180)
    assert res.returncode == 0, res.stderr
    events = list(read_journal(run_dir))
    resume_at = next(i for i, e in enumerate(events) if e.event == "resume")
    after = events[resume_at:]
    resoak = next(e for e in after if e.event == "resoak")
    assert resoak.setpoint == 25.0 and max(resoak.temperatures) < 24.0
    stable_after = [e for e in after if e.event == "stable"]
    assert stable_after, "soaked again before continuing"
    first_record = next(e for e in after if e.event == "action_start" and e.kind == "record")
    assert after.index(stable_after[0]) < after.index(first_record)
    assert events[-1].event == "run_end" and events[-1].status == "completed"

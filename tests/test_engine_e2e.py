"""End-to-end runs on the simulated rig at high speed: table steps, a setpoint, recording, journal, archive."""

from __future__ import annotations

import json

import numpy as np
import obspy
import pytest

from drivers.virtual_time import run_virtual
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG
from rig.engine.journal import read_journal
from rig.engine.operator import ScriptedOperator
from rig.engine.runstore import RunIndex
from rig.run_segments import load_segments
from rig.sessions import start_run
from tests.engine_runs import plan_for, run


def read_archive(run_dir, cha):
    st = obspy.Stream()
    for f in sorted((run_dir / "data").rglob(f"*.{cha}.D.*")):
        st += obspy.read(str(f))
    return st






def test_procedure_with_steps_setpoint_and_recording(tmp_path):
    plan = plan_for(tmp_path, """
        procedure: e2e
        requires: [imu, table, temperature, multimeter]
        steps:
          - prompt: {message: mount, choices: [ready, abort], mount: {setup: tilt_lever, axis: HJY, position: 1}}
          - table.home
          - segment:
              label: tilt/HJY/pos1
              steps:
                - record: 10 s
                - table.step: {direction: up}
                - record: 10 s
                - table.step: {direction: down}
                - record: 10 s
          - temperature.set: {setpoint: 22 degC}
          - temperature.wait_stable: {tolerance: 1 K, hold: 1 min, timeout: 3 h}
          - record: {duration: 2 min, label: noise/22C}
          - temperature.off
        """)
    out = run(plan, tmp_path)
    assert out.status == "completed", out.message
    events = list(read_journal(out.run_dir))
    kinds = [e.event for e in events]
    assert kinds[0] == "run_start" and kinds[-1] == "run_end"
    assert kinds.count("action_end") == len(plan.actions)
    assert any(e.event == "reading" and e.instrument == "multimeter" for e in events)
    assert any(e.event == "command" and e.method == "move_relative" and e.args == [1000] for e in events)
    assert (out.run_dir / "procedure.yaml").is_file() and (out.run_dir / "rig.yaml").is_file()
    assert RunIndex(out.run_dir.parent / "index.sqlite").run(out.run_id)["status"] == "completed"

    segs = {s.label: s for s in load_segments(out.run_dir)}
    assert set(segs) == {"tilt/HJY/pos1", "noise/22C"}
    assert segs["noise/22C"].end - segs["noise/22C"].start == pytest.approx(120.0, abs=1e-6)
    for cha in ("HJX", "HJY", "HJZ", "HNX", "HNY", "HNZ"):
        st = read_archive(out.run_dir, cha)
        st.merge()
        assert len(st) == 1, f"{cha}: gaps or overlaps: {st}"
        tr = st[0]
        assert tr.stats.sampling_rate == 100.0
        span = tr.stats.endtime - tr.stats.starttime
        assert tr.stats.npts == pytest.approx(span * 100 + 1, abs=1)
        assert tr.stats.starttime.timestamp <= segs["tilt/HJY/pos1"].start
        assert tr.stats.endtime.timestamp >= segs["noise/22C"].end - 2.0
    # the two table movements show up on HJY inside the tilt segment
    tr = read_archive(out.run_dir, "HJY").merge()[0]
    rate = tr.data.astype(float) - np.median(tr.data)
    t = tr.stats.starttime.timestamp + np.arange(tr.stats.npts) / 100.0
    moving = t[np.abs(rate) > 0.5 * np.abs(rate).max()]
    seg = segs["tilt/HJY/pos1"]
    assert seg.start - 1.0 <= moving.min() and moving.max() <= seg.end + 1.0
    assert moving.max() - moving.min() > 8.0  # two separate movements, 10 s apart


def test_prompt_abort_stops_safely(tmp_path):
    plan = plan_for(tmp_path, """
        procedure: e2e
        requires: [imu, temperature]
        steps:
          - temperature.set: {setpoint: 30 degC}
          - prompt: {message: "go on?", choices: [continue, abort]}
          - record: 1 h
        """)
    out = run_virtual(start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS,
                                sensor_serial="0083", runs_dir=tmp_path / "runs",
                                operator=ScriptedOperator(["abort"])))
    assert out.status == "aborted"
    events = list(read_journal(out.run_dir))
    assert any(e.event == "safe_state" and e.action == "heater_off" for e in events)
    assert any(e.event == "answer" and e.answer == "abort" for e in events)
    assert json.loads((out.run_dir / "run.json").read_text())["sensor"] == "0083"

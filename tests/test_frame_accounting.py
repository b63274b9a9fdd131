"""One dropped-frame account: a simulated run whose IMU stalls for a while and sends damaged frames
reports the same numbers of dropped and corrupted frames in the journal and the run summary, and the
recorded data the analysis reads lack exactly those frames."""

from __future__ import annotations

import asyncio
import textwrap

from analysis.io import missing_samples, read_channel
from drivers.base import CHANNELS
from drivers.virtual_time import run_virtual
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG, load_rig_doc, load_sensors
from rig.engine.operator import ScriptedOperator
from rig.procedure import load_plan
from rig.run_summary import summary_lines
from rig.sessions import start_run
from tests.engine_runs import journal_dicts


def test_a_stalled_imu_drops_frames_and_every_report_gives_the_same_count(tmp_path):
    proc = tmp_path / "quiet.yaml"
    proc.write_text(textwrap.dedent("""
        procedure: quiet
        requires: [imu]
        steps:
          - record: 4 min
        """).lstrip())
    cfg, doc = load_rig_doc(DEFAULT_SIM_RIG)
    plan = load_plan(proc, cfg, rig_doc=doc, sensor=load_sensors(DEFAULT_SENSORS).get("0083"))

    async def stall(engine):
        # well below the simulated rig's stall interlock (25 s): frames are sent to nobody, the run goes on
        # (the simulator sends in bursts: exactly one burst is generated and lost); damaged frames
        # around it arrive but are rejected: corrupted, not dropped
        imu = engine.conn.sim.sims["imu"]
        await engine.clock.sleep(30.0)
        imu.faults.corrupt_every = 97
        await engine.clock.sleep(30.0)
        emitted = imu.frames_emitted
        imu.faults.stall = True
        while imu.frames_emitted == emitted:
            await engine.clock.sleep(0.5)
        imu.faults.stall = False
        await engine.clock.sleep(60.0)
        imu.faults.corrupt_every = 0

    def on_engine(engine):
        asyncio.get_running_loop().create_task(stall(engine))

    out = run_virtual(start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS, sensor_serial="0083",
                                runs_dir=tmp_path / "runs", operator=ScriptedOperator(), unattended=True,
                                seed=3, on_engine=on_engine))
    assert out.status == "completed", out.message
    (rec,) = [e for e in journal_dicts(out.run_dir) if e["event"] == "recording"]
    dropped = rec["dropped"]
    assert dropped >= 100 * 2  # at least a couple of seconds' frames at 100 Hz never arrived
    corrupted = rec["corrupted"]
    assert corrupted >= 50 and rec["gaps"] >= corrupted
    summary = "\n".join(summary_lines(out.run_dir)[0])
    assert f"recording: {rec['frames']} frames, {dropped} dropped, {corrupted} corrupted" in summary
    for ch in CHANNELS:  # the data the analysis reads lack exactly those frames, each counted once
        assert missing_samples(read_channel([out.run_dir], ch)) == dropped + corrupted, ch

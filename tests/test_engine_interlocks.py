"""Interlocks on the simulated rig: over-temperature switches the heater off; a stalled IMU pauses or aborts."""

from __future__ import annotations

from rig.config import DEFAULT_SIM_RIG
from rig.engine.journal import read_journal
from tests.engine_runs import go, plan_for


def rig_with(tmp_path, **replace):
    text = DEFAULT_SIM_RIG.read_text()
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    p = tmp_path / "rig.sim.yaml"
    p.write_text(text)
    return p




def test_over_temperature_trips_and_switches_the_heater_off(tmp_path):
    rig = rig_with(tmp_path, **{"max_chamber_temperature: 58 degC": "max_chamber_temperature: 30 degC"})
    plan = plan_for(tmp_path, """
        procedure: heat
        requires: [imu, temperature, multimeter]
        steps:
          - temperature.set: {setpoint: 25 degC}
          - record: 3 h
        """, rig=rig)
    world = {}

    async def runaway(engine):
        # the controller goes wild: regulating to 70 degC behind our back
        await engine.clock.sleep(60.0)
        world["w"] = engine.conn.world
        engine.conn.world.set_controller(setpoint_c=70.0, running=True)

    out = go(plan, rig, tmp_path, runaway)
    assert out.status == "aborted"
    events = list(read_journal(out.run_dir))
    trip = next(e for e in events if e.event == "interlock")
    assert trip.name == "over_temperature" and trip.reaction == "abort"
    assert any(e.event == "safe_state" and getattr(e, "reason", None) == "over_temperature" for e in events)
    assert world["w"].controller.running is False  # heater off at the controller
    hot = [e.value for e in events if e.event == "reading" and e.instrument == "temperature"]
    assert max(hot) > 30.0


def test_stalled_imu_aborts_as_configured(tmp_path):
    plan = plan_for(tmp_path, """
        procedure: quiet
        requires: [imu]
        steps:
          - record: 1 h
        """)

    async def stall(engine):
        await engine.clock.sleep(120.0)
        engine.conn.sim.sims["imu"].faults.stall = True

    out = go(plan, DEFAULT_SIM_RIG, tmp_path, stall)
    assert out.status == "aborted"
    trip = next(e for e in read_journal(out.run_dir) if e.event == "interlock")
    assert trip.name == "imu_stall" and trip.reaction == "abort"


def test_stalled_imu_pauses_then_continues(tmp_path):
    rig = rig_with(tmp_path, **{"imu_stall: {reaction: abort}": "imu_stall: {reaction: pause}"})
    plan = plan_for(tmp_path, """
        procedure: quiet
        requires: [imu]
        steps:
          - record: 10 min
        """, rig=rig)

    async def stall(engine):
        await engine.clock.sleep(60.0)
        engine.conn.sim.sims["imu"].faults.stall = True
        while not engine.paused:
            await engine.clock.sleep(1.0)
        await engine.clock.sleep(30.0)
        engine.conn.sim.sims["imu"].faults.stall = False

    out = go(plan, rig, tmp_path, stall)
    assert out.status == "completed", out.message
    kinds = [e.event for e in read_journal(out.run_dir)]
    assert "interlock" in kinds and "pause" in kinds and "continue" in kinds
    assert kinds.index("pause") < kinds.index("continue") < kinds.index("run_end")


def test_disagreement_pauses_until_the_probes_agree_again(tmp_path):
    plan = plan_for(tmp_path, """
        procedure: soak
        requires: [imu, temperature, multimeter]
        steps:
          - temperature.set: {setpoint: 20 degC}
          - record: 20 min
        """)

    async def probe_slips(engine):
        await engine.clock.sleep(300.0)
        world = engine.conn.world
        world.probe_offset_c = -6.0  # the multimeter probe fell off its bracket
        while not engine.paused:
            await engine.clock.sleep(1.0)
        await engine.clock.sleep(120.0)
        world.probe_offset_c = -0.1  # put back

    out = go(plan, DEFAULT_SIM_RIG, tmp_path, probe_slips)
    assert out.status == "completed", out.message
    events = list(read_journal(out.run_dir))
    trip = next(e for e in events if e.event == "interlock")
    assert trip.name == "disagreement" and trip.reaction == "pause"
    kinds = [e.event for e in events]
    assert kinds.index("pause") < kinds.index("interlock_clear") <= kinds.index("continue")


def test_lost_instrument_pauses_and_continues_when_it_is_back(tmp_path):
    plan = plan_for(tmp_path, """
        procedure: soak
        requires: [imu, temperature, multimeter]
        steps:
          - record: 30 min
        """)

    async def unplug(engine):
        await engine.clock.sleep(120.0)
        sim = engine.conn.sim.sims["temperature"]
        sim.faults.drop_link = True
        while not engine.paused:
            await engine.clock.sleep(1.0)
        sim.faults.drop_link = False

    out = go(plan, DEFAULT_SIM_RIG, tmp_path, unplug)
    assert out.status == "completed", out.message
    events = list(read_journal(out.run_dir))
    trip = next(e for e in events if e.event == "interlock")
    assert trip.name == "instrument_lost" and "temperature" in trip.message
    assert any(e.event == "interlock_clear" and e.name == "instrument_lost" for e in events)

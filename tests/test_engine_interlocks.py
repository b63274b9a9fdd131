"""Interlocks on the simulated rig: over-temperature switches the heater off; a stalled IMU pauses or aborts."""

from __future__ import annotations

from rig.config import DEFAULT_SIM_RIG
from rig.engine.journal import read_journal
from rig.kinds.temperature_controller import HEATER_UNKNOWN
from tests.engine_runs import go, plan_for


def rig_with(tmp_path, **replace):
    text = DEFAULT_SIM_RIG.read_text()
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    p = tmp_path / "rig.sim.yaml"
    p.write_text(text)
    return p


HEAT = """
    procedure: heat
    requires: [imu, temperature, multimeter]
    steps:
      - temperature.set: {setpoint: 25 degC}
      - record: 3 h
    """


def _runaway(world_seen: dict, *, stuck_on: bool = False):
    """A hook whose controller goes wild after a minute: regulating to 70 degC behind our back; with
    ``stuck_on`` its heater also ignores every 'off' (a welded relay: the run register stays on)."""
    async def runaway(engine):
        await engine.clock.sleep(60.0)
        world = world_seen["w"] = engine.conn.world
        world.set_controller(setpoint_c=70.0, running=True)
        if stuck_on:
            set_controller = world.set_controller

            def ignoring_off(*, setpoint_c=None, running=None):
                set_controller(setpoint_c=setpoint_c, running=True if running is not None else None)

            world.set_controller = ignoring_off

    return runaway


def test_over_temperature_trips_and_switches_the_heater_off_confirmed_by_read_back(tmp_path):
    rig = rig_with(tmp_path, **{"max_chamber_temperature: 58 degC": "max_chamber_temperature: 30 degC"})
    plan = plan_for(tmp_path, HEAT, rig=rig)
    world = {}
    out = go(plan, rig, tmp_path, _runaway(world))
    assert out.status == "aborted"
    events = list(read_journal(out.run_dir))
    trip = next(e for e in events if e.event == "interlock")
    assert trip.name == "over_temperature" and trip.reaction == "abort"
    # the trip takes the teardown's path: heater off, then read back, before the run ends
    (tripped,) = [e for e in events if e.event == "safe_state" and e.reason == "over_temperature"]
    assert tripped.instrument == "temperature" and tripped.action == "heater_off"
    assert tripped.confirmed is True and tripped.problem is None
    assert tripped.read_back == "stopped, output 0 %"
    assert events.index(trip) < events.index(tripped) < next(i for i, e in enumerate(events) if e.event == "abort")
    assert world["w"].controller.running is False  # heater off at the controller
    hot = [e.value for e in events if e.event == "reading" and e.instrument == "temperature"]
    assert max(hot) > 30.0


def test_a_heater_that_does_not_go_off_on_the_trip_is_unconfirmed_and_the_run_unsafe(tmp_path):
    rig = rig_with(tmp_path, **{"max_chamber_temperature: 58 degC": "max_chamber_temperature: 30 degC"})
    plan = plan_for(tmp_path, HEAT, rig=rig)
    world = {}
    out = go(plan, rig, tmp_path, _runaway(world, stuck_on=True))
    assert out.status == "unsafe", out.message
    assert HEATER_UNKNOWN in out.message and "procedure itself ended aborted" in out.message
    events = list(read_journal(out.run_dir))
    (tripped,) = [e for e in events if e.event == "safe_state" and e.reason == "over_temperature"]
    assert tripped.confirmed is False
    assert tripped.read_back.startswith("running, output ") and tripped.read_back != "running, output 0 %"
    assert tripped.problem == f"read back {tripped.read_back}"
    # the teardown tried again and could not confirm either; nothing claims the heater is off
    assert [e.confirmed for e in events if e.event == "safe_state" and e.instrument == "temperature"] == [False, False]
    assert world["w"].controller.running is True
    end = [e for e in events if e.event == "run_end"]
    assert end[-1].status == "unsafe"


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

    lost = {}

    async def unplug(engine):
        await engine.clock.sleep(120.0)
        sim = engine.conn.sim.sims["temperature"]
        sim.faults.drop_link = True
        while not engine.paused:
            await engine.clock.sleep(1.0)
        lost["while_out"] = dict(engine.lost)
        sim.faults.drop_link = False

    out = go(plan, DEFAULT_SIM_RIG, tmp_path, unplug)
    assert out.status == "completed", out.message
    events = list(read_journal(out.run_dir))
    trip = next(e for e in events if e.event == "interlock")
    assert trip.name == "instrument_lost" and "temperature" in trip.message
    assert any(e.event == "interlock_clear" and e.name == "instrument_lost" for e in events)
    assert list(lost["while_out"]) == ["temperature"]  # what the TUI shows as LOST

"""Instrument kinds: a new kind comes in through the registry alone, and every instrument of every kind
(not the first one of each) is driven to its safe state. (A new driver of a kind: tests/test_kind_drivers.py.)"""

from __future__ import annotations

import asyncio
import textwrap
from pathlib import Path
from typing import Any, Literal

import pytest
from pydantic import Field

from drivers.clock import Clock, VirtualClock
from drivers.virtual_time import run_virtual
from rig.config import (
    DEFAULT_SENSORS,
    DEFAULT_SIM_RIG,
    InstrumentConfig,
    PlausibleTemperature,
    load_rig_doc,
    load_sensors,
)
from rig.engine.engine import Engine
from rig.engine.instruments import RigConnection
from rig.engine.journal import Journal
from rig.engine.operator import ScriptedOperator
from rig.kinds.base import (
    ActionArgs,
    ActionDef,
    Driver,
    InstrumentState,
    Kind,
    Planned,
    PlannedArgs,
    PlanStep,
    RunContext,
    SafeStateSpec,
)
from rig.kinds.registry import KINDS, registered
from rig.kinds.settle import ReadBack
from rig.procedure import load_plan
from rig.sessions import start_run
from rig.yaml_source import DiagnosticError
from tests.engine_runs import journal_dicts

T0 = 1_765_000_000.0


# ----------------------------------------------------------------------------- a climate chamber, as a plug-in
class ChamberConfig(InstrumentConfig):
    kind: Literal["climate_chamber"] = "climate_chamber"
    driver: Literal["fake_chamber"] = "fake_chamber"
    ramp_rate: float = Field(2.0, gt=0)  # K per minute


class Ramp(ActionArgs):
    setpoint: PlausibleTemperature


class PlannedRamp(PlannedArgs):
    setpoint: float


class ChamberState(InstrumentState):
    kind: Literal["climate_chamber"] = "climate_chamber"
    temperature: float


def plan_ramp(step: PlanStep, args: Ramp) -> Planned | None:
    if args.setpoint > step.rig.safety.max_chamber_temperature:
        step.error(f"ramp to {args.setpoint:g} degC is above the chamber limit", "setpoint")
        return None
    assert isinstance(step.state, ChamberState) and isinstance(step.config, ChamberConfig)
    minutes = abs(args.setpoint - step.state.temperature) / step.config.ramp_rate
    step.state.temperature = args.setpoint
    return Planned(PlannedRamp(setpoint=args.setpoint), 60.0 * minutes, f"ramp to {args.setpoint:g} degC")


async def run_ramp(ctx: RunContext, a: Any, args: PlannedRamp) -> None:
    await ctx.call(a.instrument, "ramp_to", args.setpoint)
    await ctx.sleep(a.duration)


class FakeChamber:
    """A chamber driver that remembers what it was told."""

    made: list[FakeChamber] = []

    def __init__(self, name: str, url: str) -> None:
        self.name, self.url, self.calls = name, url, []
        FakeChamber.made.append(self)

    async def connect(self) -> None:
        self.calls.append("connect")

    async def ramp_to(self, setpoint: float) -> None:
        self.calls.append(("ramp_to", setpoint))

    async def hold_ambient(self) -> None:
        self.calls.append("hold_ambient")

    async def close(self) -> None:
        self.calls.append("close")


async def chamber_safe(drv: FakeChamber, clock: Clock) -> ReadBack:
    await drv.hold_ambient()
    return ReadBack(True, reading="holding ambient")


CHAMBER = Kind(
    name="climate_chamber",
    default_driver="fake_chamber",
    config=ChamberConfig,
    actions={"ramp": ActionDef(Ramp, PlannedRamp, plan_ramp, run_ramp, summary="ramp the chamber")},
    initial_state=lambda rig, cfg: ChamberState(temperature=rig.site.ambient),
    state_model=ChamberState,
    safe_state=SafeStateSpec(action="hold_ambient", label="chamber at ambient", unknown="chamber state unknown",
                         confirm=chamber_safe),
)
FAKE_CHAMBER = Driver(name="fake_chamber", kind="climate_chamber", config=ChamberConfig,
                      make=lambda name, cfg, url, clock: FakeChamber(name, url))

CHAMBER_ENTRY = """
  chamber:
    kind: climate_chamber
    driver: fake_chamber
    url: fake://chamber
    ramp_rate: 1.5
"""


def _rig_with(tmp_path: Path, entry: str) -> Path:
    text = DEFAULT_SIM_RIG.read_text()
    text = text.replace("\ninstruments:\n", "\ninstruments:" + entry, 1)
    p = tmp_path / "rig.sim.yaml"
    p.write_text(text)
    return p


def _plan(tmp_path: Path, rig: Path, text: str) -> Any:
    p = tmp_path / "proc.yaml"
    p.write_text(textwrap.dedent(text).lstrip())
    cfg, doc = load_rig_doc(rig)
    return load_plan(p, cfg, rig_doc=doc, sensor=load_sensors(DEFAULT_SENSORS).get("0083"))


def test_a_kind_registered_alone_validates_plans_and_runs_on_the_simulated_rig(tmp_path):
    FakeChamber.made.clear()
    rig = _rig_with(tmp_path, CHAMBER_ENTRY)
    proc = """
        procedure: chamber
        requires: [imu, chamber]
        steps:
          - chamber.ramp: {setpoint: 30 degC}
          - record: 10 s
        """
    with pytest.raises(DiagnosticError, match="unknown instrument kind 'climate_chamber'"):
        load_rig_doc(rig)  # not a kind until registered
    with registered(CHAMBER, FAKE_CHAMBER):
        cfg, _ = load_rig_doc(rig)
        assert isinstance(cfg.instruments["chamber"], ChamberConfig) and cfg.instruments["chamber"].ramp_rate == 1.5
        plan = _plan(tmp_path, rig, proc)
        ramp = plan.actions[0]
        assert ramp.kind == "chamber.ramp" and ramp.instrument == "chamber"
        assert ramp.duration == pytest.approx(60.0 * (30.0 - 15.0) / 1.5)  # from ambient at 1.5 K/min
        with pytest.raises(DiagnosticError) as exc:
            _plan(tmp_path, rig, proc.replace("30 degC", "90 degC"))
        assert "proc.yaml:4:30: ramp to 90 degC is above the chamber limit" in str(exc.value)

        out = run_virtual(start_run(plan, rig_path=rig, sensors_path=DEFAULT_SENSORS, sensor_serial="0083",
                                    runs_dir=tmp_path / "runs", operator=ScriptedOperator(), unattended=True))
        assert out.status == "completed", out.message
        (chamber,) = FakeChamber.made
        assert chamber.url == "fake://chamber"  # no simulator stands in for it: its own URL
        assert chamber.calls == ["connect", ("ramp_to", 30.0), "hold_ambient", "close"]
        events = list(journal_dicts(out.run_dir))
        assert {"instrument": "chamber", "action": "hold_ambient"}.items() <= next(
            e for e in events if e["event"] == "safe_state" and e["instrument"] == "chamber").items()
    assert "climate_chamber" not in KINDS


# ----------------------------------------------------------------------------- two controllers
class Controller:
    def __init__(self, celsius: float = 21.0) -> None:
        self.running, self.output, self.celsius = True, 40.0, celsius
        self.heater_off_calls = 0

    async def heater_off(self) -> None:
        self.heater_off_calls += 1
        self.running = False

    async def is_running(self) -> bool:
        return self.running

    async def read_output(self) -> float:
        self.output = 0.0 if not self.running else self.output
        return self.output

    async def read_process_value(self) -> float:
        return self.celsius

    async def set_setpoint(self, value: float) -> None:
        self.running = True

    async def run(self) -> None:
        self.running = True

    async def close(self) -> None:
        pass


TWO_CONTROLLERS = """
  oven:
    kind: temperature_controller
    driver: modbus_rtu
    url: /dev/ttyUSB7
"""

HEAT_BOTH = """
    procedure: two
    requires: [temperature, oven]
    steps:
      - temperature.set: {setpoint: 30 degC}
      - oven.set: {setpoint: 35 degC}
      - wait: 1 h
    """


def _two_controller_engine(tmp_path: Path, first: Controller, second: Controller) -> tuple[Engine, Any]:
    rig_file = _rig_with(tmp_path, TWO_CONTROLLERS)
    plan = _plan(tmp_path, rig_file, HEAT_BOTH)
    rig, _ = load_rig_doc(rig_file)
    conn = RigConnection(drivers={"temperature": first, "oven": second},
                         kinds={"temperature": "temperature_controller", "oven": "temperature_controller"})
    clock = VirtualClock(start=T0)
    engine = Engine(plan=plan, rig=rig, conn=conn, clock=clock, run_dir=tmp_path,
                    journal=Journal(tmp_path / "journal.jsonl", clock), operator=ScriptedOperator())
    return engine, clock


@pytest.mark.parametrize("end", ["completed", "aborted"])
async def test_every_controller_is_switched_off_at_teardown(tmp_path, end):
    first, second = Controller(), Controller()
    engine, clock = _two_controller_engine(tmp_path, first, second)

    async def abort_later() -> None:
        await clock.sleep(600.0)
        engine.request_abort("operator")

    if end == "aborted":
        asyncio.get_running_loop().create_task(abort_later())
    assert await engine.run() == end
    assert not first.running and not second.running
    assert first.heater_off_calls == second.heater_off_calls == 1
    safe = [(e["instrument"], e["action"]) for e in journal_dicts(tmp_path) if e["event"] == "safe_state"]
    assert safe == [("temperature", "heater_off"), ("oven", "heater_off")]


async def test_over_temperature_on_one_controller_switches_every_heater_off(tmp_path):
    first, second = Controller(celsius=21.0), Controller(celsius=80.0)  # the second one runs away
    engine, _ = _two_controller_engine(tmp_path, first, second)
    assert await engine.run() == "aborted"
    events = list(journal_dicts(tmp_path))
    trip = next(e for e in events if e["event"] == "interlock")
    assert trip["name"] == "over_temperature"
    tripped = {e["instrument"] for e in events if e["event"] == "safe_state" and e.get("reason") == "over_temperature"}
    assert tripped == {"temperature", "oven"}
    readings = {e["instrument"] for e in events if e["event"] == "reading"}
    assert readings == {"temperature", "oven"}  # both are watched, each under its own name


# ----------------------------------------------------------------------------- rig files
def test_each_instrument_entry_is_checked_against_its_own_kind(write):
    p = write("rig.yaml", """
        name: bad
        site: {name: x, latitude_deg: 48, longitude_deg: 11, height_m: 500, gravity: 9.8 m/s^2}
        instruments:
          imu: {kind: imu, driver: ixblue_imu50, url: /dev/null, sample_rate: 100}
          table: {kind: step_table, driver: zaber_ascii, url: /dev/null, profile: eurotherm3200}
          oven: {kind: climate_chamber, driver: x, url: /dev/null}
          ctl: {kind: temperature_controller, driver: metrahit, url: /dev/null}
        """)
    with pytest.raises(DiagnosticError) as exc:
        load_rig_doc(p)
    text = str(exc.value)
    lines = p.read_text().splitlines()
    assert f"{p}:4:{lines[3].index('100') + 1}: instruments.imu.sample_rate: missing unit" in text
    assert f"{p}:5:{lines[4].index('profile') + 1}: unknown key 'profile'" in text  # a controller's, not a table's
    assert "unknown instrument kind 'climate_chamber' (kinds: temperature_controller, step_table, imu, thermometer)" in text
    assert "a temperature_controller has no driver 'metrahit' (its drivers: modbus_rtu)" in text


# ----------------------------------------------------------------------------- an imu by another name
def test_record_needs_an_instrument_of_kind_imu_whatever_the_rig_file_calls_it(tmp_path):
    text = DEFAULT_SIM_RIG.read_text().replace("\n  imu:\n    kind: imu\n", "\n  imu50:\n    kind: imu\n", 1)
    rig = tmp_path / "rig.sim.yaml"
    rig.write_text(text)
    proc = """
        procedure: named_imu
        requires: [imu50]
        steps:
          - record: {duration: 30 s, label: noise/a}
        """
    plan = _plan(tmp_path, rig, proc)  # before: "'record' needs the imu" although the rig has one
    with pytest.raises(DiagnosticError, match="'record' needs the imu: add 'imu50' to 'requires'"):
        _plan(tmp_path, rig, proc.replace("requires: [imu50]", "requires: []"))
    out = run_virtual(start_run(plan, rig_path=rig, sensors_path=DEFAULT_SENSORS, sensor_serial="0083",
                                runs_dir=tmp_path / "runs", operator=ScriptedOperator(), unattended=True))
    assert out.status == "completed", out.message
    readings = {e["instrument"] for e in journal_dicts(out.run_dir) if e["event"] == "reading"}
    assert "imu50" in readings and "imu" not in readings
    assert list((out.run_dir / "data").rglob("*HJX*"))


def test_temperatures_are_read_from_the_thermometer_whatever_the_rig_file_calls_it(tmp_path):
    # a lab's rig file calls its multimeter 'dmm': the segment temperature and the certificate's
    # environmental conditions come from it, not from the controller's PV or from nothing
    from rig.certificate.runs import environment
    from rig.run_dir import RunDir
    from rig.run_segments import journal_readings, load_segments, segment_temperature

    text = DEFAULT_SIM_RIG.read_text()
    assert "\n  multimeter:\n    kind: thermometer\n" in text
    rig = tmp_path / "rig.sim.yaml"
    rig.write_text(text.replace("\n  multimeter:\n    kind: thermometer\n", "\n  dmm:\n    kind: thermometer\n", 1))
    plan = _plan(tmp_path, rig, """
        procedure: named_thermometer
        requires: [imu, temperature, dmm]
        steps:
          - temperature.set: {setpoint: 40 degC}
          - wait: 20 min
          - record: {duration: 10 min, label: noise/warm}
        """)
    out = run_virtual(start_run(plan, rig_path=rig, sensors_path=DEFAULT_SENSORS, sensor_serial="0083",
                                runs_dir=tmp_path / "runs", operator=ScriptedOperator(), unattended=True))
    assert out.status == "completed", out.message
    (seg,) = load_segments(out.run_dir)
    dmm = [v for t, v in journal_readings(out.run_dir, "dmm") if seg.start <= t < seg.end]
    pv = [v for t, v in journal_readings(out.run_dir, "temperature") if seg.start <= t < seg.end]
    assert len(dmm) >= 5 and pv and abs(sum(pv) / len(pv) - sum(dmm) / len(dmm)) > 0.05  # they differ
    mean, _ = segment_temperature(out.run_dir, seg.label, seg.start, seg.end)
    assert mean == pytest.approx(sum(dmm) / len(dmm))  # before: the controller's PV
    env = environment([RunDir(out.run_dir)])
    assert env.n_readings >= len(dmm) and env.source == "dmm probe at the sensor"  # before: no readings

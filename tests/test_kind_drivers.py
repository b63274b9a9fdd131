"""A kind is a role with several drivers: a second thermometer model comes in through its own module
(tests/plugins/thermo2.py) and one line of the registry, runs on the simulated rig in a procedure, and
shows in the TUI's rig panel and on the certificate; the rig file's ``driver:`` chooses the model."""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any

import pytest

from rig.certificate.compose import Issue, compose
from rig.certificate.limits import default_limits_path, load_limits
from rig.config import (
    DEFAULT_SENSORS,
    DEFAULT_SIM_RIG,
    InstrumentConfig,
    load_rig,
    load_rig_doc,
    load_sensors,
)
from rig.engine.journal import read_journal
from rig.kinds import registry
from rig.kinds.base import Driver
from rig.kinds.drivers.metrahit import MetrahitConfig
from rig.kinds.registry import panels
from rig.kinds.thermometer import ThermometerPanel
from rig.procedure import load_plan
from rig.run_segments import load_segments, segment_temperature
from rig.tui.bridge import RunBridge
from rig.yaml_source import DiagnosticError

METRAHIT = "\n  multimeter:\n    kind: thermometer\n    driver: metrahit\n"
PT100 = """
  pt100:
    kind: thermometer
    driver: pt100_bridge
    model: Pt100 bridge with its probe at the sensor
    url: socket://127.0.0.1:0
    reference: pt100_probe
    settle: 0.2 s
    timeout: 5 s
"""
PT100_REFERENCE = """references:
  pt100_probe:
    description: Pt100 probe and bridge
    calibration_due: 2099-01-01
    uncertainty: 0.05 K (k=2)
"""
PROCEDURE = """
    procedure: pt100_tilt
    requires: [imu, table, temperature, pt100]
    steps:
      - pt100.read
      - prompt: {message: mount, choices: [ready, abort], mount: {setup: tilt_lever, axis: HJY, position: 1}}
      - table.home
      - segment:
          label: tilt/HJY/pos1
          steps:
            - record: 20 s
            - repeat:
                count: 3
                as: n
                steps:
                  - segment:
                      label: "tilt/HJY/pos1/step{n:02d}"
                      steps:
                        - table.step: {direction: alternate}
                        - record: 20 s
      - analyze: {method: tilt, channel: HJY, segments: "tilt/HJY/pos1"}
      - temperature.set: {setpoint: 20 degC}
      - temperature.wait_stable: {tolerance: 1 K, hold: 1 min, timeout: 4 h}
      - temperature.off
      - pt100.read
    """


def _pt100_rig(tmp_path: Path) -> Path:
    """config/rig.sim.yaml with its METRAHIT replaced by the Pt100 bridge, calibrated on its own."""
    text = DEFAULT_SIM_RIG.read_text()
    start = text.index(METRAHIT)
    end = text.index("\nreferences:\n")
    text = text[:start] + PT100.rstrip("\n") + "\n" + text[end:].replace("\nreferences:\n", "\n" + PT100_REFERENCE, 1)
    path = tmp_path / "rig.sim.yaml"
    path.write_text(text)
    return path


def test_an_entry_without_a_driver_takes_its_kinds_default_and_the_shipped_rig_files_validate(tmp_path):
    for shipped in (DEFAULT_SIM_RIG, DEFAULT_SIM_RIG.with_name("rig.yaml")):
        assert isinstance(load_rig(shipped).instruments["multimeter"], MetrahitConfig)
    path = tmp_path / "rig.sim.yaml"
    path.write_text(DEFAULT_SIM_RIG.read_text().replace(METRAHIT, "\n  multimeter:\n    kind: thermometer\n", 1))
    meter = load_rig(path).instruments["multimeter"]
    assert isinstance(meter, MetrahitConfig) and meter.driver == "metrahit" and meter.codec == "send_mode"
    assert meter.reference == "multimeter"  # the reference it names when it names none


def test_a_second_thermometer_driver_from_its_own_module_runs_and_reaches_the_panel_and_certificate(
        tmp_path, monkeypatch):
    rig_path = _pt100_rig(tmp_path)
    with pytest.raises(DiagnosticError, match=r"a thermometer has no driver 'pt100_bridge' \(its drivers: metrahit\)"):
        load_rig(rig_path)

    # the one registry line
    monkeypatch.setattr(registry, "DRIVER_MODULES", (*registry.DRIVER_MODULES, "tests.plugins.thermo2"))

    rig, doc = load_rig_doc(rig_path)
    proc = tmp_path / "pt100_tilt.yaml"
    proc.write_text(textwrap.dedent(PROCEDURE).lstrip())
    plan = load_plan(proc, rig, rig_doc=doc, sensor=load_sensors(DEFAULT_SENSORS).get("0083"))
    # its reading and the soak that judges the chamber by it rely on its own calibration, not the multimeter's
    assert "pt100_probe" in plan.references and "multimeter" not in plan.references

    outcome: list[tuple[Any, str]] = []
    bridge = RunBridge(post=lambda fn, *args: fn(*args), on_event=lambda ev: None,
                       on_outcome=lambda out, error: outcome.append((out, error)),
                       show_prompt=lambda message, choices, fut: fut.set_result(choices[0]),
                       instruments=panels(rig))
    assert isinstance(bridge.live.instruments["pt100"], ThermometerPanel)
    assert bridge.live.instruments["pt100"].line() == "-"  # nothing read yet
    bridge.start(plan, rig_path=rig_path, sensors_path=DEFAULT_SENSORS, sensor="0083", runs_dir=tmp_path / "runs",
                 simulated=True, speed=None, seed=3)
    assert bridge.join(timeout=600)
    ((out, error),) = outcome
    assert out is not None and out.status == "completed", (error, out and out.message)
    assert type(bridge.engine.conn.drivers["pt100"]).__name__ == "Pt100Bridge"  # its own driver, on its simulator

    readings = [e for e in read_journal(out.run_dir) if e.event == "reading" and e.instrument == "pt100"]
    assert len(readings) >= 10 and len({e.value for e in readings}) > 1  # a probe with noise, read all through
    # the TUI's rig panel shows its last reading, rendered by its kind
    panel = bridge.live.instruments["pt100"]
    assert panel.line() == f"{readings[-1].value:.3f} degC"

    # the tilt's temperature and the certificate's environmental conditions come from it
    (tilt,) = [s for s in load_segments(out.run_dir) if s.label == "tilt/HJY/pos1"]
    inside = [e.value for e in readings if tilt.start <= e.ts < tilt.end]
    assert inside and segment_temperature(out.run_dir, tilt.label, tilt.start, tilt.end)[0] == pytest.approx(
        sum(inside) / len(inside))
    limits = default_limits_path("IMU50")
    cert = compose([out.run_dir], limits=load_limits(limits), limits_path=limits, history=None,
                   issue=Issue(number="TEST", issued="2026-01-01"))
    env = cert.environment
    assert env.source == "pt100 probe at the sensor" and env.n_readings == len(readings)
    assert env.mean == pytest.approx(sum(e.value for e in readings) / len(readings))
    assert {"pt100_probe"} <= {r.name for r in cert.references}


def test_every_kind_has_its_default_driver_and_every_driver_extends_its_kinds_entry():
    for kind in registry.KINDS.values():
        own = registry.drivers_of(kind.name)
        assert kind.default_driver in own
        assert all(issubclass(d.config, kind.config) for d in own.values())
    stray = Driver(name="stray", kind="thermometer", config=InstrumentConfig, make=lambda *a: None)
    with pytest.raises(TypeError, match="must extend the thermometer's"), registry.registered(None, stray):
        pass


def test_the_panel_of_each_kind_renders_its_own_state():
    live = panels(load_rig(DEFAULT_SIM_RIG))
    assert [p.label for p in live.values()] == ["IMU", "step table", "controller", "thermometer"]
    live["table"].update({"position_um": 1500, "busy": True})
    live["temperature"].on_command("set_setpoint", [32.0])
    live["temperature"].on_reading("temperature", 31.25)
    live["multimeter"].on_reading("temperature", 30.9876)
    assert live["table"].line() == "position 1.500 mm  BUSY" and live["table"].brief() == "table 1.500 mm BUSY"
    assert live["temperature"].line() == "setpoint 32.00 degC  PV 31.25 degC  output -  heater -"
    live["temperature"].on_safe_state("heater_off")
    assert live["temperature"].line().endswith("output 0.0 %  heater off")
    live["table"].on_safe_state("stop")
    assert live["table"].line() == "position 1.500 mm  IDLE"
    assert live["multimeter"].line() == "30.988 degC" and live["imu"].line() == "internal -"
    assert registry.safe_state_label("heater_off") == "heater off" and registry.safe_state_label("stop") == "table stopped"

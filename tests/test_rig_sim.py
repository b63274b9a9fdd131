"""The simulated rig as a whole, in process and as the ``rig sim`` command."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import sys
from pathlib import Path

import pytest
from pymodbus.client import AsyncModbusSerialClient
from pymodbus.framer import FramerType

from drivers.base import InstrumentTimeout
from drivers.clock import ManualClock, VirtualClock
from drivers.metrahit import Metrahit
from drivers.modbus_controller import ModbusTemperatureController
from drivers.sim.controller_sim import ControllerSimulator
from drivers.sim.imu_sim import IMUSimulator
from drivers.sim.multimeter_sim import MultimeterSimulator
from drivers.sim.table_sim import TableSimulator
from drivers.transport import SerialTransport
from drivers.zaber_table import ZaberTable
from rig.cli_sim import format_urls
from rig.config import DEFAULT_SIM_RIG, load_rig
from rig.sim_rig import sensor_truth, sim_parts, simulated_rig

REPO = Path(__file__).resolve().parent.parent
INSTRUMENTS = ("imu", "table", "temperature", "multimeter")  # config/rig.sim.yaml's names


def test_sensor_truth_comes_from_the_inventory_file(tmp_path):
    builtin = sensor_truth("0083")  # config/sensors.yaml: Tables 2 and 4 of the paper, nominal HNY
    assert builtin.scale_factors["HJX"] == 200689 and builtin.scale_factors["HNZ"] == 413184
    assert builtin.scale_factors["HNY"] == 412000 and all(builtin.connected.values())
    assert not sensor_truth("0025").connected["HJY"]  # 'nc' in the inventory
    # another inventory: the truth follows it, nothing is held elsewhere
    own = tmp_path / "sensors.yaml"
    own.write_text(
        "model: IMU50\nmanufacturer: iXblue\nnominal_gyro_scale_factor: 201000\n"
        "nominal_accelerometer_scale_factor: 412000\nsensors:\n"
        '  - serial: "7777"\n    channels:\n      HJX: {scale_factor: 199999, std: 1, source: test}\n'
        "      HJY: nc\n"
    )
    truth = sensor_truth("7777", own)
    assert truth.scale_factors["HJX"] == 199999 and truth.scale_factors["HJZ"] == 201000
    assert truth.scale_factors["HNZ"] == 412000 and not truth.connected["HJY"]
    with pytest.raises(KeyError, match="9999"):
        sensor_truth("9999", own)


def test_rig_file_sets_each_simulator_its_port_and_the_world_its_geometry():
    parts, world = sim_parts(load_rig(DEFAULT_SIM_RIG))
    assert list(parts) == list(INSTRUMENTS)  # one simulator per instrument, from its driver, in rig-file order
    assert parts["temperature"].options == {"profile": "eurotherm3200", "device_id": 1}
    assert parts["multimeter"].options == {"mode": "send_mode", "interval_s": 10.0}  # min(reading interval, 25 s / 2.5)
    assert parts["imu"].options == {"sample_rate": 100.0, "burst_s": 10.0}
    assert parts["table"].options == {"device": 1, "axis": 1}
    assert {name: part.port for name, part in parts.items()} == dict.fromkeys(INSTRUMENTS, 0)
    assert world["bridge_length_mm"] == pytest.approx(405.0) and world["table_travel_mm"] == pytest.approx(
        (-10.0, 10.0)
    )
    assert world["thermal"].chamber_tau_s == pytest.approx(600.0) and world["table_speed_mm_s"] == pytest.approx(1.0)
    assert json.loads(format_urls({"imu": "socket://127.0.0.1:1"}, True)) == {"imu": "socket://127.0.0.1:1"}


def test_the_simulated_rig_has_a_simulator_for_each_instrument_of_its_rig_file(tmp_path):
    text = DEFAULT_SIM_RIG.read_text()
    # the thermometer called 'dmm', no table: the simulators follow the rig file
    text = text.replace("\n  multimeter:\n    kind: thermometer\n", "\n  dmm:\n    kind: thermometer\n", 1)
    start = text.index("\n  table:\n")
    text = text[:start] + text[text.index("\n  temperature:\n"):]
    own = tmp_path / "rig.sim.yaml"
    own.write_text(text)
    rig = simulated_rig(load_rig(own), ManualClock(1_700_000_000.0), sensor_truth("0083"))
    kinds = {name: type(sim) for name, sim in rig.sims.items()}
    assert kinds == {"imu": IMUSimulator, "temperature": ControllerSimulator, "dmm": MultimeterSimulator}
    assert TableSimulator not in kinds.values()


async def test_one_world_behind_all_simulators():
    clock = VirtualClock(start=1_700_000_000.0)
    rig = simulated_rig(load_rig(DEFAULT_SIM_RIG), clock, sensor_truth("0083"))
    async with rig:
        assert list(rig.urls) == list(INSTRUMENTS)
        # on virtual time the simulators are in process, reached over socketpairs
        assert all(u.startswith("sim://") for u in rig.urls.values())
        table = ZaberTable("table", rig.urls["table"], None, clock)
        ctl = ModbusTemperatureController("temperature", rig.urls["temperature"], None, clock)
        meter = Metrahit("multimeter", rig.urls["multimeter"], None, clock, timeout=25.0)  # it sends every 10 s
        for inst in (table, ctl, meter):
            await inst.connect()
        try:
            # the IMU streams STDBIN frames with nobody asking
            raw = SerialTransport(rig.urls["imu"], name="imu", clock=clock)
            await raw.open()
            data = await raw.read_some(15.0)  # the rig file has it hand over a burst every 10 s
            assert b"IX" in data
            await raw.close()
            # the table moves the world; the controller drives it; the multimeter reads it
            await table.home()
            await table.move_relative(1000)
            await table.wait_idle(10.0)
            assert rig.world.table_position_um() == 1000
            await ctl.set_setpoint(30.0)
            await ctl.run()
            assert rig.world.controller.running and rig.world.controller.setpoint_c == 30.0
            r = await meter.read_temperature()
            assert r.celsius == pytest.approx(rig.world.chamber_c() + rig.world.probe_offset_c, abs=0.2)
            # a fault on one link leaves the others alone
            rig.sims["table"].faults.stall = True
            with pytest.raises(InstrumentTimeout, match="table"):
                await table.position()
            assert await ctl.read_process_value() > 10.0
            rig.sims["table"].faults.stall = False
            assert await table.position() == 1000
            # what the panel shows of the table and the controller, from the simulators, without a command
            assert rig.live("table") == {"position_um": 1000, "busy": False}
            assert rig.live("temperature")["setpoint_c"] == 30.0 and rig.live("temperature")["running"] is True
            assert rig.live("multimeter") is None
        finally:
            for inst in (table, ctl, meter):
                await inst.close()


@pytest.mark.real_time
async def test_rig_sim_command_serves_standard_clients():
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "rig.cli", "sim", "--json", "--speed", "100",
        cwd=REPO, env=env, stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE,
    )  # fmt: skip
    try:
        line = await asyncio.wait_for(proc.stdout.readline(), 30.0)
        urls = json.loads(line)
        assert set(urls) == set(INSTRUMENTS)
        # plain text to the table
        host, port = urls["table"].removeprefix("socket://").split(":")
        reader, writer = await asyncio.open_connection(host, int(port))
        writer.write(b"/1 1 get pos\n")
        reply = await asyncio.wait_for(reader.readline(), 5.0)
        assert reply.startswith(b"@01 1 OK ") and reply.endswith(b"\r\n")
        writer.close()
        # a plain pymodbus client reads HR1 (the PV, x10)
        client = AsyncModbusSerialClient(
            urls["temperature"], framer=FramerType.RTU, baudrate=9600, timeout=2.0
        )
        assert await client.connect()
        rr = await client.read_holding_registers(1, count=1, device_id=1)
        assert not rr.isError() and 100 <= rr.registers[0] <= 300
        client.close()
    finally:
        if proc.returncode is None:
            proc.send_signal(signal.SIGTERM)
        rc = await asyncio.wait_for(proc.wait(), 15.0)
    assert rc == 0, (await proc.stderr.read()).decode()

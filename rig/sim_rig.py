"""The simulated rig of a rig configuration: which simulator stands in for each instrument, the
simulated unit's truth from the sensor inventory, and the :class:`SimulatedRig` settings from the rig
file. Shared by ``rig sim`` (rig/cli_sim.py) and the engine's rig connection (rig/engine/instruments.py).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from drivers.base import CHANNELS
from drivers.sim.rig_sim import INSTRUMENTS
from drivers.sim.world import SensorTruth, ThermalParams
from rig.config import DEFAULT_SENSORS, RigConfig, SensorInventory, SensorSpec, load_rig, load_sensors

DEFAULT_SENSOR = "0083"
#: which simulator stands in for each kind of configured instrument
SIM_ROLE = {"imu": "imu", "step_table": "table", "temperature_controller": "temperature", "thermometer": "multimeter"}


def truth_of(inventory: SensorInventory, sensor: SensorSpec) -> SensorTruth:
    """The simulator's truth for a unit: its inventory scale factors (the model's nominal where the
    inventory has none, as for HNY, which the paper could not calibrate), dead channels and noisier
    channels."""
    return SensorTruth(
        serial=sensor.serial,
        scale_factors={c: inventory.scale_factor(sensor, c) for c in CHANNELS},
        connected={c: sensor.is_connected(c) for c in CHANNELS},
        noise_scale={c: spec.noise_scale for c, spec in sensor.channels.items() if spec.noise_scale != 1.0},
    )


def sensor_truth(serial: str = DEFAULT_SENSOR, sensors_file: str | Path | None = None) -> SensorTruth:
    """The simulated unit's truth from the sensor inventory (default ``config/sensors.yaml``): its
    scale factors (nominal where the paper has none) are the simulator's true values, and channels
    marked 'nc' are dead."""
    inventory = load_sensors(sensors_file or DEFAULT_SENSORS)
    return truth_of(inventory, inventory.get(serial))


def _port(url: str) -> int:
    """The port of a loopback ``socket://`` URL (0 = any free one)."""
    parts = urlsplit(url)
    if parts.scheme != "socket" or parts.hostname not in ("127.0.0.1", "localhost"):
        raise ValueError(f"a simulated instrument needs a socket://127.0.0.1:PORT URL, not {url!r}")
    return parts.port or 0


def rig_kwargs(rig_file: str | Path | None) -> dict[str, Any]:
    """:class:`SimulatedRig` keyword arguments from a rig file (empty without one)."""
    if rig_file is None:
        return {}
    return sim_kwargs(load_rig(rig_file))


def sim_kwargs(rig: RigConfig) -> dict[str, Any]:
    """:class:`SimulatedRig` keyword arguments from a rig configuration: site, geometry, travel,
    controller profile, multimeter codec, IMU rate, table speed, chamber time constant, ports."""
    kw: dict[str, Any] = {
        "latitude_deg": rig.site.latitude_deg,
        "gravity": rig.site.gravity,
        "lever_factor": rig.geometry.lever_factor,
        "bridge_length_mm": rig.geometry.bridge_length * 1e3,
        "table_travel_mm": (rig.safety.table_travel_min * 1e3, rig.safety.table_travel_max * 1e3),
    }
    thermal = ThermalParams(ambient_c=rig.site.ambient)
    ports: dict[str, int] = {}
    for name, inst in rig.instruments.items():
        role = SIM_ROLE[inst.kind]
        if role != name and name in INSTRUMENTS:
            raise ValueError(f"instrument '{name}' is a {inst.kind}")
        ports[role] = _port(inst.url)
        if inst.kind == "imu":
            if inst.sample_rate:
                kw["sample_rate"] = inst.sample_rate
            if inst.timeout:
                # bursts well inside the read timeout (and so the stall limit), however it is set
                kw["imu_burst_s"] = min(10.0, inst.timeout / 2.5)
        elif inst.kind == "step_table":
            kw["table_device"], kw["table_axis"] = inst.device, inst.axis
            if inst.speed:
                kw["table_speed_mm_s"] = inst.speed * 1e3
        elif inst.kind == "temperature_controller":
            if inst.profile:
                kw["controller_profile"] = inst.profile
            if inst.modbus is not None:
                kw["controller_device_id"] = inst.modbus.device_id
            if inst.time_constant:
                thermal = ThermalParams(ambient_c=rig.site.ambient, chamber_tau_s=inst.time_constant)
        elif inst.kind == "thermometer":
            if inst.codec:
                kw["multimeter_mode"] = inst.codec
            if inst.timeout:
                # the meter's send interval (set on its front panel) as the operator would choose it:
                # a fresh reading for every one the engine takes, well inside the read timeout
                kw["multimeter_interval_s"] = min(rig.recording.reading_interval, inst.timeout / 2.5)
    kw["thermal"] = thermal
    kw["ports"] = ports
    return kw

"""The simulated rig of a rig configuration: which simulator stands in for each instrument, the
simulated unit's truth from the sensor inventory, and the :class:`SimulatedRig` settings from the rig
file. Shared by ``rig sim`` (rig/cli_sim.py) and the runs on a simulated rig, whose session
(rig/sessions.py) hands :func:`simulate_rig` to the engine.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from drivers.base import CHANNELS
from drivers.clock import Clock
from drivers.sim.imperfections import RigTolerances, Tolerance
from drivers.sim.rig_sim import INSTRUMENTS, SimulatedRig
from drivers.sim.world import SensorTruth, ThermalParams
from drivers.virtual_time import is_virtual
from rig.config import DEFAULT_SENSORS, RigConfig, SensorInventory, SensorSpec, load_rig, load_sensors
from rig.kinds.registry import KINDS

DEFAULT_SENSOR = "0083"


def truth_of(inventory: SensorInventory, sensor: SensorSpec) -> SensorTruth:
    """The simulator's truth for a unit: its inventory scale factors (the model's nominal where the
    inventory has none, as for HNY, which the paper could not calibrate), dead channels, noisier
    channels, the constants the inventory states (biases, drifts, temperature coefficients) and the
    data sheet's limits the others are drawn within."""
    def stated(field: str) -> dict[str, float]:
        return {c: v for c, spec in sensor.channels.items() if (v := getattr(spec, field)) is not None}

    return SensorTruth(
        serial=sensor.serial,
        scale_factors={c: inventory.scale_factor(sensor, c) for c in CHANNELS},
        connected={c: sensor.is_connected(c) for c in CHANNELS},
        noise_scale={c: spec.noise_scale for c, spec in sensor.channels.items() if spec.noise_scale != 1.0},
        bias=stated("bias"), bias_drift=stated("bias_drift"), tempco=stated("tempco"),
        limits=inventory.datasheet.limits(),
    )


def rig_tolerances(rig: RigConfig) -> RigTolerances:
    """What the rig file states with a tolerance, as the simulated world draws it (mm, degrees)."""
    g, site = rig.geometry, rig.site
    return RigTolerances(
        lever=Tolerance(g.lever_factor, g.lever_factor_tolerance),
        bridge_length_mm=Tolerance(g.bridge_length * 1e3, g.bridge_length_tolerance * 1e3),
        step_scale=Tolerance(1.0, g.gauge_tolerance / g.tilt_step),
        step_repeatability_mm=g.step_repeatability * 1e3,
        time_base=Tolerance(1.0, rig.time_base_ppm * 1e-6),
        latitude_deg=Tolerance(site.latitude_deg, math.degrees(site.latitude_tolerance)),
        heading_deg=Tolerance(0.0, math.degrees(site.heading_tolerance)),
        levelling_deg=math.degrees(site.levelling_tolerance),
        alignment_deg=math.degrees(g.alignment_tolerance),
        placement_deg=math.degrees(site.placement_tolerance),
        gravity=Tolerance(site.gravity, site.gravity_uncertainty),
        probe_offset_c=Tolerance(0.0, rig.thermometer_uncertainty, "normal"),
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
    """:class:`SimulatedRig` keyword arguments from a rig configuration: site, geometry, travel, ports,
    and what each instrument kind adds of its own (controller profile, multimeter codec, IMU rate, ...)."""
    kw: dict[str, Any] = {
        "latitude_deg": rig.site.latitude_deg,
        "gravity": rig.site.gravity,
        "lever_factor": rig.geometry.lever_factor,
        "bridge_length_mm": rig.geometry.bridge_length * 1e3,
        "table_travel_mm": (rig.safety.table_travel_min * 1e3, rig.safety.table_travel_max * 1e3),
        "tolerances": rig_tolerances(rig),
    }
    ports: dict[str, int] = {}
    for name, inst in rig.instruments.items():
        kind = KINDS[inst.kind]
        role = kind.sim_role
        if role is None:  # no simulator stands in for it: it is reached at its own URL
            continue
        if role != name and name in INSTRUMENTS:
            raise ValueError(f"instrument '{name}' is a {inst.kind}")
        ports[role] = _port(inst.url)
        if kind.sim_settings is not None:
            kind.sim_settings(inst, rig, kw)
    # a kind names plain settings (the real-rig path imports no simulator); the world's models are made here
    thermal = {"chamber_tau_s": kw.pop("chamber_tau_s")} if "chamber_tau_s" in kw else {}
    kw["thermal"] = ThermalParams(ambient_c=rig.site.ambient, **thermal)
    kw["ports"] = ports
    return kw


def simulate_rig(rig: RigConfig, clock: Clock, *, inventory: SensorInventory, sensor: SensorSpec, seed: int,
                 constants_seed: int | None) -> SimulatedRig:
    """The simulated rig of a rig configuration for one unit of the inventory (not started yet)."""
    # on virtual time the simulators live in this process, reached over socketpairs
    return SimulatedRig(clock, truth_of(inventory, sensor), seed=seed, constants_seed=constants_seed,
                        in_process=is_virtual(), **sim_kwargs(rig))

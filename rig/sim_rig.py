"""The simulated rig of a rig configuration: the simulator each instrument's driver brings, the
simulated unit's truth from the sensor inventory, and the world's settings from the rig file. Shared by
``rig sim`` (rig/cli_sim.py) and the runs on a simulated rig, whose session (rig/sessions.py) hands
:func:`simulate_rig` to the engine.
"""

from __future__ import annotations

import math
from functools import cache
from importlib import import_module
from pathlib import Path
from typing import Any, cast
from urllib.parse import urlsplit

from drivers.base import CHANNELS
from drivers.clock import Clock
from drivers.sim.imperfections import RigTolerances, Tolerance
from drivers.sim.rig_sim import SimPart, SimulatedRig, SimulatorFactory
from drivers.sim.world import SensorTruth, ThermalParams
from drivers.virtual_time import is_virtual
from rig.config import (
    DEFAULT_SENSORS,
    DEFAULT_SIM_RIG,
    RigConfig,
    SensorInventory,
    SensorSpec,
    load_rig,
    load_sensors,
)
from rig.kinds.registry import driver_of, temperature_readers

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
        probe_offset_c=Tolerance(0.0, _probe_uncertainty(rig), "normal"),
    )


def _probe_uncertainty(rig: RigConfig) -> float:
    """The standard uncertainty of the rig's reference probe, from the calibration its first thermometer
    names (0 without one): what the simulated probe's offset is drawn within."""
    cfg = next((rig.instruments[n] for n in temperature_readers(rig, "thermometer")), None)
    reference = getattr(cfg, "reference", None)
    return rig.temperature_uncertainty(reference) if isinstance(reference, str) else 0.0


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


@cache
def _factory(path: str) -> SimulatorFactory:
    """A driver's simulator from its ``module:function``."""
    module, _, name = path.partition(":")
    return cast(SimulatorFactory, getattr(import_module(module), name))


def sim_parts(rig: RigConfig) -> tuple[dict[str, SimPart], dict[str, Any]]:
    """The simulators of a rig configuration (one per instrument whose driver brings one, in rig-file
    order) and the world's settings: site, geometry, travel, and what each instrument sets of the world."""
    world: dict[str, Any] = {
        "latitude_deg": rig.site.latitude_deg,
        "gravity": rig.site.gravity,
        "lever_factor": rig.geometry.lever_factor,
        "bridge_length_mm": rig.geometry.bridge_length * 1e3,
        "table_travel_mm": (rig.safety.table_travel_min * 1e3, rig.safety.table_travel_max * 1e3),
        "tolerances": rig_tolerances(rig),
    }
    thermal: dict[str, Any] = {}
    parts: dict[str, SimPart] = {}
    for name, inst in rig.instruments.items():
        driver = driver_of(inst)
        if driver.simulator is None:  # no simulator stands in for it: it is reached at its own URL
            continue
        options = driver.sim_options(inst, rig) if driver.sim_options is not None else None
        if options is not None:
            thermal.update(options.world.get("thermal", {}))
            world.update({k: v for k, v in options.world.items() if k != "thermal"})
        parts[name] = SimPart(_factory(driver.simulator), options.simulator if options is not None else {},
                              _port(inst.url))
    world["thermal"] = ThermalParams(ambient_c=rig.site.ambient, **thermal)
    return parts, world


def rig_of(rig_file: str | Path | None) -> RigConfig:
    """The simulated rig's configuration: ``rig_file``, else config/rig.sim.yaml."""
    return load_rig(rig_file if rig_file is not None else DEFAULT_SIM_RIG)


def simulated_rig(rig: RigConfig, clock: Clock, truth: SensorTruth, **options: Any) -> SimulatedRig:
    """The simulated rig of a rig configuration for the unit of ``truth`` (not started yet); ``options``:
    ``seed``, ``constants_seed``, ``in_process``, ``host``."""
    parts, world = sim_parts(rig)
    return SimulatedRig(clock, truth, parts, **world, **options)


def simulate_rig(rig: RigConfig, clock: Clock, *, inventory: SensorInventory, sensor: SensorSpec, seed: int,
                 constants_seed: int | None) -> SimulatedRig:
    """The simulated rig of a rig configuration for one unit of the inventory (not started yet)."""
    # on virtual time the simulators live in this process, reached over socketpairs
    return simulated_rig(rig, clock, truth_of(inventory, sensor), seed=seed, constants_seed=constants_seed,
                         in_process=is_virtual())

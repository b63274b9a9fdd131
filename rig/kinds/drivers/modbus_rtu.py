"""A temperature controller over Modbus RTU: the register map is a profile (Eurotherm 3200 by default)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal

from pydantic import Field

from rig.config import PositiveDuration, RigConfig, Strict
from rig.kinds.base import Driver, SimOptions, serial_settings
from rig.kinds.temperature_controller import ControllerConfig

if TYPE_CHECKING:
    from drivers.clock import Clock
    from drivers.modbus_controller import ModbusTemperatureController


class ModbusSettings(Strict):
    """Modbus RTU addressing and retry policy."""

    device_id: int = Field(1, ge=1, le=247)
    timeout: PositiveDuration = 1.0
    retries: int = Field(2, ge=0, le=10)


class ModbusControllerConfig(ControllerConfig):
    """A Modbus RTU controller of the rig file."""

    driver: Literal["modbus_rtu"] = "modbus_rtu"
    modbus: ModbusSettings | None = None
    profile: str | None = None


def make_driver(name: str, cfg: ModbusControllerConfig, url: str, clock: Clock) -> ModbusTemperatureController:
    # pymodbus is imported when a rig is opened, not when a plan is made
    from drivers.modbus_controller import ModbusTemperatureController

    m = cfg.modbus
    return ModbusTemperatureController(
        name, url, serial_settings(cfg), clock, profile=cfg.profile or "eurotherm3200",
        device_id=m.device_id if m else 1, timeout=m.timeout if m else 1.0, retries=m.retries if m else 2,
    )


def sim_options(cfg: ModbusControllerConfig, rig: RigConfig) -> SimOptions:
    sim: dict[str, Any] = {"profile": cfg.profile or "eurotherm3200",
                           "device_id": cfg.modbus.device_id if cfg.modbus is not None else 1}
    world = {"thermal": {"chamber_tau_s": cfg.time_constant}} if cfg.time_constant else {}
    return SimOptions(simulator=sim, world=world)


DRIVER = Driver(
    name="modbus_rtu",
    kind="temperature_controller",
    config=ModbusControllerConfig,
    make=make_driver,
    simulator="drivers.sim.controller_sim:simulate",
    sim_options=sim_options,
)

"""A step table behind a controller adaptor speaking the Zaber ASCII subset (device and axis numbers)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal

from pydantic import Field

from rig.config import RigConfig
from rig.kinds.base import Driver, SimOptions, serial_settings
from rig.kinds.step_table import TableConfig

if TYPE_CHECKING:
    from drivers.clock import Clock
    from drivers.zaber_table import ZaberTable


class ZaberTableConfig(TableConfig):
    """A Zaber-ASCII table of the rig file."""

    driver: Literal["zaber_ascii"] = "zaber_ascii"
    device: int = Field(1, ge=0, le=99)
    axis: int = Field(1, ge=0, le=9)


def make_driver(name: str, cfg: ZaberTableConfig, url: str, clock: Clock) -> ZaberTable:
    from drivers.zaber_table import ZaberTable

    return ZaberTable(name, url, serial_settings(cfg), clock, device=cfg.device, axis=cfg.axis, timeout=cfg.timeout)


def sim_options(cfg: ZaberTableConfig, rig: RigConfig) -> SimOptions:
    world: dict[str, Any] = {"table_speed_mm_s": cfg.speed * 1e3} if cfg.speed else {}
    return SimOptions(simulator={"device": cfg.device, "axis": cfg.axis}, world=world)


DRIVER = Driver(
    name="zaber_ascii",
    kind="step_table",
    config=ZaberTableConfig,
    make=make_driver,
    simulator="drivers.sim.table_sim:simulate",
    sim_options=sim_options,
)

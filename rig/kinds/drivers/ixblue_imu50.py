"""The iXblue IMU50 over its STDBIN framing."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from rig.config import RigConfig
from rig.kinds.base import Driver, SimOptions, serial_settings
from rig.kinds.imu import ImuConfig

if TYPE_CHECKING:
    from drivers.clock import Clock
    from drivers.imu50 import IMU50


class IMU50Config(ImuConfig):
    """An IMU50 of the rig file."""

    driver: Literal["ixblue_imu50"] = "ixblue_imu50"


def make_driver(name: str, cfg: IMU50Config, url: str, clock: Clock) -> IMU50:
    from drivers.imu50 import IMU50  # numpy: imported when a rig is opened, not when a plan is made

    return IMU50(name, url, serial_settings(cfg), clock, sample_rate=cfg.output_rate, read_timeout=cfg.timeout)


def sim_options(cfg: IMU50Config, rig: RigConfig) -> SimOptions:
    # bursts well inside the read timeout (and so the stall limit), however it is set
    return SimOptions(simulator={"sample_rate": cfg.output_rate, "burst_s": min(10.0, cfg.timeout / 2.5)})


DRIVER = Driver(
    name="ixblue_imu50",
    kind="imu",
    config=IMU50Config,
    make=make_driver,
    simulator="drivers.sim.imu_sim:simulate",
    sim_options=sim_options,
)

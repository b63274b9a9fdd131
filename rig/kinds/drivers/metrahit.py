"""The Gossen Metrawatt METRAHIT 2x multimeter with its temperature probe, as a thermometer."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from rig.config import RigConfig
from rig.kinds.base import Driver, SimOptions, serial_settings
from rig.kinds.thermometer import ThermometerConfig

if TYPE_CHECKING:
    from drivers.clock import Clock
    from drivers.metrahit import Metrahit


class MetrahitConfig(ThermometerConfig):
    """A METRAHIT of the rig file."""

    driver: Literal["metrahit"] = "metrahit"
    codec: Literal["send_mode", "bd232"] | None = None


def make_driver(name: str, cfg: MetrahitConfig, url: str, clock: Clock) -> Metrahit:
    from drivers.metrahit import Metrahit

    return Metrahit(name, url, serial_settings(cfg), clock, codec=cfg.codec or "send_mode", timeout=cfg.timeout)


def sim_options(cfg: MetrahitConfig, rig: RigConfig) -> SimOptions:
    # the meter's send interval (set on its front panel) as the operator would choose it: a fresh
    # reading for every one the engine takes, well inside the read timeout
    return SimOptions(simulator={"mode": cfg.codec or "send_mode",
                                 "interval_s": min(rig.recording.reading_interval, cfg.timeout / 2.5)})


DRIVER = Driver(
    name="metrahit",
    kind="thermometer",
    config=MetrahitConfig,
    make=make_driver,
    simulator="drivers.sim.multimeter_sim:simulate",
    sim_options=sim_options,
)

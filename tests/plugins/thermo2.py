"""A second thermometer model, as a lab would add one: a Pt100 bridge answering ``MEAS:TEMP?`` with one
ASCII line in degrees Celsius. One module brings all of it (its rig-file entry, its driver, its
simulator); a line in rig/kinds/registry.py's DRIVER_MODULES (``"tests.plugins.thermo2"``) puts it
on the rig, in the role of a thermometer (tests/test_kind_drivers.py)."""

from __future__ import annotations

import asyncio
from collections.abc import Mapping
from typing import Any, Literal

from drivers.base import InstrumentTimeout, TemperatureReading
from drivers.clock import Clock
from drivers.sim.loopback import LoopbackServer
from drivers.sim.rig_sim import SimSlot
from drivers.sim.world import World
from drivers.transport import SerialSettings, SerialTransport
from rig.config import PositiveDuration, RigConfig
from rig.kinds.base import Driver, SimOptions, serial_settings
from rig.kinds.thermometer import ThermometerConfig

QUERY = b"MEAS:TEMP?\n"


class Pt100BridgeConfig(ThermometerConfig):
    """A Pt100 bridge of the rig file."""

    driver: Literal["pt100_bridge"] = "pt100_bridge"
    settle: PositiveDuration = 0.1  # the bridge's own measuring time per query


class Pt100Bridge:
    """The driver: one query, one line."""

    def __init__(self, name: str, url: str, settings: SerialSettings, clock: Clock, timeout: float) -> None:
        self.name, self.url, self.clock, self.timeout = name, url, clock, timeout
        self._link = SerialTransport(url, settings, name=name, clock=clock)
        self._lock = asyncio.Lock()

    async def connect(self) -> None:
        await self._link.open()
        await self.read_temperature()

    async def read_temperature(self) -> TemperatureReading:
        async with self._lock:
            await self._link.write(QUERY)
            line = await self._link.read_until(b"\n", self.timeout)
        try:
            return TemperatureReading(self.clock.now(), float(line.decode("ascii")))
        except ValueError:
            raise InstrumentTimeout(self.name, self.url, f"unreadable reply {line!r}") from None

    async def close(self) -> None:
        await self._link.close()


class Pt100BridgeSimulator(LoopbackServer):
    """The bridge on the simulated rig: it reads the world's probe."""

    kind = "pt100-sim"

    def __init__(self, world: World, slot: SimSlot, settle: float) -> None:
        super().__init__(slot.clock, host=slot.host, port=slot.port, in_process=slot.in_process)
        self.world, self.settle = world, settle

    async def handle(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        while line := await reader.readline():
            if line != QUERY:
                continue
            await self.clock.sleep(self.settle)
            writer.write(f"{self.world.probe_c():+.4f}\n".encode("ascii"))
            await writer.drain()


def simulate(world: World, slot: SimSlot, options: Mapping[str, Any]) -> Pt100BridgeSimulator:
    return Pt100BridgeSimulator(world, slot, **options)


def make_driver(name: str, cfg: Pt100BridgeConfig, url: str, clock: Clock) -> Pt100Bridge:
    return Pt100Bridge(name, url, serial_settings(cfg), clock, cfg.timeout)


def sim_options(cfg: Pt100BridgeConfig, rig: RigConfig) -> SimOptions:
    return SimOptions(simulator={"settle": cfg.settle})


DRIVER = Driver(
    name="pt100_bridge",
    kind="thermometer",
    config=Pt100BridgeConfig,
    make=make_driver,
    simulator=f"{__name__}:simulate",
    sim_options=sim_options,
)

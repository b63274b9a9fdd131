"""Drivers built from the rig configuration; with a simulated rig, its simulators started first.

The configuration is the single place that says which instrument is on which port: this module
turns each entry into the driver it names, with the URL from the file, or, for a simulated rig,
the URL of the simulator started in this process.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from drivers.base import InertialSensor, StepTable, TemperatureController, Thermometer
from drivers.clock import Clock
from drivers.link import LinkListener, LinkStatus
from rig.config import InstrumentConfig, RigConfig, SensorInventory, SensorSpec
from rig.engine.services import Simulators
from rig.kinds.registry import driver_of


def make_driver(name: str, cfg: InstrumentConfig, url: str, clock: Clock) -> Any:
    """The driver object for one configured instrument (its driver's factory)."""
    return driver_of(cfg).make(name, cfg, url, clock)


@dataclass
class RigConnection:
    """The instruments of one run (and the simulated rig behind them, if any)."""

    drivers: dict[str, Any]
    kinds: dict[str, str]
    sim: Any = None
    urls: dict[str, str] = field(default_factory=dict)

    def of_kind(self, kind: str) -> Any | None:
        """The first instrument of ``kind`` (``imu``, ``step_table``, ...), if the rig has one.

        For what needs one of a kind (the IMU the recorder reads, a display); whatever protects
        the rig goes through :meth:`instances`, every one of them.
        """
        return next((drv for _, drv in self.instances(kind)), None)

    def instances(self, kind: str) -> list[tuple[str, Any]]:
        """Every connected instrument of ``kind``, as (name, driver), in rig-file order."""
        return [(name, self.drivers[name]) for name, k in self.kinds.items() if k == kind and name in self.drivers]

    @property
    def imu(self) -> InertialSensor | None:
        """The IMU driver."""
        return self.of_kind("imu")

    @property
    def table(self) -> StepTable | None:
        """The step table driver."""
        return self.of_kind("step_table")

    @property
    def controller(self) -> TemperatureController | None:
        """The temperature controller driver."""
        return self.of_kind("temperature_controller")

    @property
    def thermometer(self) -> Thermometer | None:
        """The reference thermometer driver."""
        return self.of_kind("thermometer")

    @property
    def world(self) -> Any:
        """The simulated world (None on a real rig)."""
        return getattr(self.sim, "world", None)

    @property
    def simulated(self) -> bool:
        """Whether simulators stand in for the instruments."""
        return self.sim is not None

    def simulated_state(self, name: str) -> dict[str, Any] | None:
        """What the simulator of instrument ``name`` shows of it (no bus traffic); None on a real rig or
        when its simulator keeps no such account."""
        live = getattr(self.sim, "live", None)
        return live(name) if callable(live) else None

    def declare_setup(self, mount: dict[str, Any]) -> bool:
        """The operator set the sensor up as ``mount`` says (setup, axis, position, heading, roll): the
        simulated rig, if this is one, mounts its simulated sensor so; returns whether one did."""
        if self.sim is None:
            return False
        self.sim.declare_setup(setup=mount["setup"], axis=mount["axis"], position=int(mount["position"]),
                               heading_deg=mount.get("heading_deg"), roll_deg=mount.get("roll_deg", 0.0),
                               pitch_deg=mount.get("pitch_deg", 0.0))
        return True

    def on_link_change(self, listener: LinkListener) -> Callable[[], None]:
        """Call ``listener`` at every outage and recovery of an instrument's link (the drivers that
        reconnect keep a ``link``); returns the function that stops it."""
        stops = [link.subscribe(listener) for drv in self.drivers.values()
                 if isinstance(link := getattr(drv, "link", None), LinkStatus)]

        def stop_all() -> None:
            for stop in stops:
                stop()

        return stop_all

    async def close(self) -> None:
        """Close every driver, then stop the simulators."""
        for d in self.drivers.values():
            try:
                await d.close()
            except Exception:  # noqa: BLE001 - closing must reach every instrument
                pass
        if self.sim is not None:
            await self.sim.stop()


async def open_rig(
    rig: RigConfig,
    clock: Clock,
    needed: list[str],
    *,
    inventory: SensorInventory | None = None,
    sensor: SensorSpec | None = None,
    seed: int = 0,
    constants_seed: int | None = None,
    simulators: Simulators | None = None,
) -> RigConnection:
    """Start the simulators (for a simulated rig: ``simulators`` builds them) and connect the
    ``needed`` instruments."""
    sim = None
    urls = {name: cfg.url for name, cfg in rig.instruments.items()}
    if rig.simulated:
        if inventory is None or sensor is None:
            raise ValueError("a simulated rig needs the sensor being simulated (--sensor)")
        if simulators is None:
            raise ValueError("a simulated rig needs its simulators (rig.sessions starts runs with them)")
        sim = simulators(rig, clock, inventory=inventory, sensor=sensor, seed=seed, constants_seed=constants_seed)
        await sim.start()
        # an instrument whose driver brings no simulator is reached at its own URL
        urls.update({name: url for name, url in sim.urls.items() if name in urls})
    conn = RigConnection(drivers={}, kinds={n: c.kind for n, c in rig.instruments.items() if n in needed},
                         sim=sim, urls=urls)
    try:
        for name in needed:
            cfg = rig.instruments[name]
            drv = make_driver(name, cfg, urls[name], clock)
            await drv.connect()
            conn.drivers[name] = drv
    except BaseException:
        await conn.close()
        raise
    return conn

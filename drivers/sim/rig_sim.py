"""The whole simulated rig: one :class:`World`, four wire-level simulators.

The IMU, the step table, the temperature controller and the multimeter each listen on their own
``socket://127.0.0.1:PORT`` (``rig sim``) or, with ``in_process=True``, on their own ``sim://NAME``
(a run in this process on virtual time), and share the world, so a table step tilts what the IMU measures and the
heater the controller drives warms what the multimeter reads. ``sims[name].faults`` is each one's
:class:`FaultPlan`, for tests that break one link while the others keep going.
"""

from __future__ import annotations

from typing import Any, Literal, Protocol

from drivers.clock import Clock
from drivers.register_maps import ControllerProfile
from drivers.sim.controller_sim import ControllerSimulator
from drivers.sim.imperfections import RigTolerances, draw
from drivers.sim.multimeter_sim import MultimeterSimulator
from drivers.sim.table_sim import TableSimulator
from drivers.sim.world import FaultPlan, SensorTruth, World

INSTRUMENTS = ("imu", "table", "temperature", "multimeter")


class Simulator(Protocol):
    """What every simulator offers the rig."""

    faults: FaultPlan

    @property
    def url(self) -> str: ...

    async def start(self) -> Any: ...

    async def stop(self) -> None: ...


class SimulatedRig:
    """Builds the world and the simulators; ``start()`` opens their ports, ``stop()`` closes them."""

    def __init__(
        self,
        clock: Clock,
        truth: SensorTruth,
        *,
        sample_rate: float = 100.0,
        controller_profile: str | ControllerProfile = "eurotherm3200",
        multimeter_mode: Literal["send_mode", "bd232"] = "send_mode",
        multimeter_interval_s: float = 1.0,
        table_device: int = 1,
        table_axis: int = 1,
        controller_device_id: int = 1,
        ports: dict[str, int] | None = None,
        host: str = "127.0.0.1",
        include_imu: bool = True,
        in_process: bool | None = None,
        imu_burst_s: float = 1.0,
        tolerances: RigTolerances | None = None,
        constants_seed: int | None = None,
        **world_kwargs: Any,
    ) -> None:
        self.clock = clock
        self.truth = truth
        seed = int(world_kwargs.get("seed", 0))
        # the rig's and the unit's constants come from the run's seed, the noise from ``seed`` (a
        # resumed run continues with new noise on the same rig)
        constants = seed if constants_seed is None else constants_seed
        if tolerances is not None:
            world_kwargs["imperfections"] = draw(tolerances, constants)
        self.world = World(clock, truth, **world_kwargs)
        ports = ports or {}
        self.sims: dict[str, Simulator] = {}
        if include_imu:
            # imported here so the other three simulators work without the IMU's numpy stack loaded
            from drivers.sim.imu_sim import IMUSimulator

            self.sims["imu"] = IMUSimulator(
                self.world, truth, clock, sample_rate=sample_rate, host=host, port=ports.get("imu", 0),
                seed=seed, constants_seed=constants, in_process=in_process, burst_s=imu_burst_s,
            )
        self.sims["table"] = TableSimulator(
            self.world, clock, device=table_device, axis=table_axis, host=host, port=ports.get("table", 0),
            in_process=in_process,
        )
        self.sims["temperature"] = ControllerSimulator(
            self.world,
            clock,
            profile=controller_profile,
            device_id=controller_device_id,
            host=host,
            port=ports.get("temperature", 0),
            in_process=in_process,
        )
        self.sims["multimeter"] = MultimeterSimulator(
            self.world,
            clock,
            mode=multimeter_mode,
            interval_s=multimeter_interval_s,
            host=host,
            port=ports.get("multimeter", 0),
            in_process=in_process,
        )
        self._started: list[str] = []

    def declare_setup(self, *, setup: str, axis: str, position: int, heading_deg: float | None = None,
                      roll_deg: float = 0.0, pitch_deg: float = 0.0) -> None:
        """Mount the simulated sensor as an operator would: ``axis`` (a channel or X/Y/Z) along the
        tilt axis, position 1 or 2 (turned by 180°), on the set-up ``setup``."""
        m = self.world.mount
        m.setup = setup  # type: ignore[assignment]
        m.axis = axis[-1]  # type: ignore[assignment]
        m.sign = 1 if position == 1 else -1
        if heading_deg is not None:
            m.heading_deg = heading_deg
        m.roll_deg = roll_deg
        m.pitch_deg = pitch_deg
        self.world.place(pier=setup == "pier")

    @property
    def urls(self) -> dict[str, str]:
        """``{"imu": "socket://127.0.0.1:PORT", "table": ..., "temperature": ..., "multimeter": ...}``."""
        return {name: sim.url for name, sim in self.sims.items()}

    async def start(self) -> dict[str, str]:
        """Start every simulator (all or none: a failure stops those already running)."""
        try:
            for name, sim in self.sims.items():
                await sim.start()
                self._started.append(name)
        except BaseException:
            await self.stop()
            raise
        return self.urls

    async def stop(self) -> None:
        """Stop the simulators, last started first; safe to call twice."""
        while self._started:
            await self.sims[self._started.pop()].stop()

    async def __aenter__(self) -> SimulatedRig:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.stop()

"""The whole simulated rig: one :class:`World` and the simulators of the rig's instruments.

Which simulators there are is the caller's to say (rig/sim_rig.py builds them from the rig file, one
for every instrument whose driver brings one): each is a :data:`SimulatorFactory` with its own
options. Every simulator listens on its own ``socket://127.0.0.1:PORT`` (``rig sim``) or, with
``in_process=True``, on its own ``sim://NAME`` (a run in this process on virtual time), and they share
the world, so a table step tilts what the IMU measures and the heater the controller drives warms what
the multimeter reads. ``sims[name].faults`` is each one's :class:`FaultPlan`, for tests that break one
link while the others keep going.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

from drivers.clock import Clock
from drivers.sim.imperfections import RigTolerances, draw
from drivers.sim.world import FaultPlan, SensorTruth, World


class Simulator(Protocol):
    """What every simulator offers the rig."""

    faults: FaultPlan

    @property
    def url(self) -> str: ...

    async def start(self) -> Any: ...

    async def stop(self) -> None: ...


@dataclass(frozen=True)
class SimSlot:
    """Where one simulator runs and what it shares with the others: the world's clock, the simulated
    unit, the rig's seeds, and its own port."""

    name: str  # the instrument it stands in for
    clock: Clock
    truth: SensorTruth
    seed: int  # the noise of this run
    constants_seed: int  # the rig's and the unit's constants (a resumed run keeps them)
    host: str = "127.0.0.1"
    port: int = 0  # 0: any free one
    in_process: bool | None = None


#: a driver's simulator: (the shared world, its slot, its options from the rig file) -> the simulator
SimulatorFactory = Callable[[World, SimSlot, Mapping[str, Any]], Simulator]


@dataclass(frozen=True)
class SimPart:
    """One instrument of the simulated rig: its simulator, the simulator's options, and its port."""

    make: SimulatorFactory
    options: Mapping[str, Any] = field(default_factory=dict)
    port: int = 0


class SimulatedRig:
    """Builds the world and the simulators; ``start()`` opens their ports, ``stop()`` closes them."""

    def __init__(
        self,
        clock: Clock,
        truth: SensorTruth,
        parts: Mapping[str, SimPart],
        *,
        host: str = "127.0.0.1",
        in_process: bool | None = None,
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
        # built in the order given (the rig file's): each simulator's in-process name follows from it
        self.sims: dict[str, Simulator] = {
            name: part.make(self.world, SimSlot(name, clock, truth, seed, constants, host, part.port, in_process),
                            part.options)
            for name, part in parts.items()
        }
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
        """Each instrument's simulator URL: ``{"imu": "socket://127.0.0.1:PORT", "table": ..., ...}``."""
        return {name: sim.url for name, sim in self.sims.items()}

    def live(self, name: str) -> dict[str, Any] | None:
        """What the simulator of ``name`` shows of its instrument right now (its own account, with no
        bus traffic: a run that is watched repeats to the bit), or None when it keeps no such account."""
        query = getattr(self.sims.get(name), "live", None)
        return dict(query(self.clock.now())) if callable(query) else None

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


__all__ = ["SimPart", "SimSlot", "SimulatedRig", "Simulator", "SimulatorFactory"]

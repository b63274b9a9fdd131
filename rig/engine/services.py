"""What the engine is handed by the layers above it: a simulated rig's simulators and the certificate.

The engine drives the real rig and imports no simulator; the session layer above it
(:mod:`rig.sessions`) chooses the simulated rig and the certificate service and hands them down as
one :class:`RunServices`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from drivers.clock import Clock
from rig.config import RigConfig, SensorInventory, SensorSpec


class SimulatedInstruments(Protocol):
    """The simulators that stand in for a simulated rig's instruments, with the world they share."""

    world: Any

    @property
    def urls(self) -> dict[str, str]:
        """Instrument name -> the URL its driver opens."""

    async def start(self) -> object:
        """Start serving (in this process on virtual time, else on loopback TCP)."""

    async def stop(self) -> None:
        """Stop every simulator."""

    def declare_setup(self, *, setup: str, axis: str, position: int, heading_deg: float | None,
                      roll_deg: float, pitch_deg: float) -> None:
        """Mount the simulated sensor as the operator declared it."""


class Simulators(Protocol):
    """Builds the simulated instruments of a simulated rig file for one unit of the inventory."""

    def __call__(self, rig: RigConfig, clock: Clock, *, inventory: SensorInventory, sensor: SensorSpec,
                 seed: int, constants_seed: int | None) -> SimulatedInstruments: ...


#: a procedure's certificate step: (run directory, seconds an index write may wait) -> what the journal says
Certifier = Callable[[Path, float], dict[str, Any]]


@dataclass(frozen=True)
class RunServices:
    """What a run may need from above the engine; a run that needs one it was not given fails saying so."""

    simulators: Simulators | None = None
    certify: Certifier | None = None


NO_SERVICES = RunServices()

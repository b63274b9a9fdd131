"""What an instrument kind sees of the engine and of the plan: Protocols the engine implements.

The kinds sit below the engine and the procedure layer, so they name no class of either: an
executor is handed a :class:`RunContext` (the engine), an :class:`Action` (a plan's action) and
reaches the run's journal and recorder through the small interfaces below.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

from pydantic import BaseModel

from rig.config import RigConfig

if TYPE_CHECKING:
    from drivers.clock import Clock


class Journal(Protocol):
    """The run's journal, as an executor writes to it."""

    def write(self, event: str, **fields: Any) -> Any:
        """Journal one event (its fields are checked against the event's model)."""


class RecorderStats(Protocol):
    """What the recorder has counted so far."""

    @property
    def frames(self) -> int: ...


class Recorder(Protocol):
    """The IMU recorder of the run, as an executor checks on it."""

    @property
    def stats(self) -> RecorderStats: ...


class Action(Protocol):
    """One action of the plan, as its executor reads it (read-only: an executor changes no plan)."""

    @property
    def instrument(self) -> str | None: ...

    @property
    def duration(self) -> float:
        """Expected, clock seconds."""

    @property
    def source(self) -> str:
        """``file:line:column`` of the step in its procedure file."""

    @property
    def args(self) -> BaseModel:
        """The planned arguments (the kind's own model for its actions)."""


class RunContext(Protocol):
    """What an executor may use of the engine (read-only attributes: it replaces none of them)."""

    @property
    def rig(self) -> RigConfig: ...

    @property
    def clock(self) -> Clock: ...

    @property
    def journal(self) -> Journal: ...

    @property
    def recorder(self) -> Recorder | None: ...

    async def call(self, instrument: str, method: str, *args: Any) -> Any:
        """Call a driver method, journalled."""

    async def sleep(self, seconds: float) -> None:
        """Wait clock seconds; a pause or an abort takes effect at once."""

    async def read_temperatures(self) -> None:
        """Read every temperature-reading instrument once (journalled, interlock conditions updated)."""

    def temperatures_for(self, instrument: str) -> list[float]:
        """The latest readings that judge ``instrument``'s temperature: its own and the thermometers'."""

"""What an instrument kind is: one object owning everything the rig knows about one kind of instrument.

A :class:`Kind` carries its rig-file config model, its procedure actions (argument model as written,
typed arguments as planned, planner, executor), its driver factory, the simulator that stands in for
it, its expected state for planning and resume, and its safe state. The resolver, the engine and the
simulated rig only ever go through these; rig/kinds/registry.py lists the kinds.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

from pydantic import BaseModel, ConfigDict

from rig.config import InstrumentConfig, RigConfig
from rig.kinds.ports import Action, RunContext
from rig.kinds.settle import ReadBack

if TYPE_CHECKING:
    from drivers.clock import Clock
    from drivers.transport import SerialSettings


class ActionArgs(BaseModel):
    """Base of an action's arguments as a procedure writes them: unknown keys are errors."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class NoArgs(ActionArgs):
    """An action that takes no arguments."""


class PlannedArgs(BaseModel):
    """Base of an action's arguments as the plan carries them: resolved, in canonical units, plain numbers."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class NoPlannedArgs(PlannedArgs):
    """The planned arguments of an action that has none."""


class InstrumentState(BaseModel):
    """What one instrument is expected to be doing at a point of the plan (for planning and resume)."""

    model_config = ConfigDict(extra="forbid")

    kind: str

    def restore_fields(self) -> dict[str, Any]:
        """What the journal's ``restore`` event says of this state (``table_target``, ``setpoint``)."""
        return {}


@dataclass(frozen=True)
class Planned:
    """A planner's answer: the action's planned arguments, expected duration and one-line description."""

    args: PlannedArgs
    duration: float = 0.0
    description: str = ""


class PlanStep(Protocol):
    """What a planner sees of the resolver for one instrument step."""

    rig: RigConfig
    instrument: str
    config: InstrumentConfig
    state: InstrumentState | None  # the instrument's expected state before the step; the planner updates it

    def error(self, message: str, *at: str | int) -> None:
        """Report a problem at the step's arguments (``at``: a key below them, e.g. ``'setpoint'``)."""


Planner = Callable[[PlanStep, Any], Planned | None]
Executor = Callable[[RunContext, Action, Any], Awaitable[None]]


@dataclass(frozen=True)
class ActionDef:
    """One action of a kind (``table.step``): its arguments, planner and executor."""

    args: type[ActionArgs]  # as written in the procedure
    planned: type[PlannedArgs]  # as the plan carries them
    plan: Planner
    run: Executor
    references: tuple[str, ...] = ()  # reference equipment the action relies on
    summary: str = ""


@dataclass(frozen=True)
class SafeState:
    """How a kind is brought to its safe state and what the journal calls it."""

    action: str  # journalled, e.g. 'heater_off'
    unknown: str  # the message when it cannot be confirmed
    confirm: Callable[[Any, Clock], Awaitable[ReadBack]]  # send the safe command, then read the state back
    keep_trying: bool = False  # retried until the run closes its links when unconfirmed
    trips: tuple[str, ...] = ()  # the interlocks that bring it to its safe state at once (not only at the end)


@dataclass(frozen=True)
class Kind:
    """Everything about one kind of instrument."""

    name: str  # as written in the rig file ('kind: step_table')
    driver: str  # the one driver that speaks to it ('driver: zaber_ascii')
    config: type[InstrumentConfig]
    make_driver: Callable[[str, Any, str, Clock], Any]  # (name, config, url, clock) -> driver
    actions: dict[str, ActionDef] = field(default_factory=dict)
    sim_role: str | None = None  # the simulator of drivers/sim/rig_sim.py that stands in for it
    sim_settings: Callable[[Any, RigConfig, dict[str, Any]], None] | None = None  # into SimulatedRig kwargs
    initial_state: Callable[[RigConfig, Any], InstrumentState] | None = None
    state_model: type[InstrumentState] | None = None
    # a plan written before plans kept states: (state before or None, action name, planned args) -> state after
    legacy_state: Callable[[Any, str, Any], InstrumentState | None] | None = None
    restore: Callable[[RunContext, str, Any], Awaitable[None]] | None = None  # back to a state, on resume
    # on resume, whether a soak must be done again: None, or (temperatures read, setpoint) when off its band
    resoak_needed: Callable[[RunContext, str, Any, Any], Awaitable[tuple[list[float], float] | None]] | None = None
    safe_state: SafeState | None = None
    # a temperature it reads all through the run: ('controller' | 'thermometer', driver -> reading)
    temperature: tuple[str, Callable[[Any], Awaitable[Any]]] | None = None


def serial_settings(cfg: InstrumentConfig) -> SerialSettings:
    """pyserial line settings of an instrument."""
    from drivers.transport import SerialSettings  # pyserial: when a driver is made, not for a plan

    s = cfg.serial
    return SerialSettings(baudrate=s.baudrate, bytesize=s.bytesize, parity=s.parity, stopbits=s.stopbits,
                          dtr=s.dtr, rts=s.rts)


def fmt_s(seconds: float) -> str:
    """A duration as a plan description writes it."""
    if seconds >= 3600 and seconds % 3600 == 0:
        return f"{seconds / 3600:g} h"
    if seconds >= 60 and seconds % 60 == 0:
        return f"{seconds / 60:g} min"
    return f"{seconds:g} s"


__all__ = ["Action", "ActionArgs", "ActionDef", "Executor", "InstrumentState", "Kind", "NoArgs", "NoPlannedArgs",
           "PlanStep", "Planned", "PlannedArgs", "Planner", "RunContext", "SafeState", "fmt_s", "serial_settings"]

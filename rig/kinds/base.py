"""What an instrument kind is: a role on the rig, and the drivers that can fill it.

A :class:`Kind` is a role (a thermometer, a step table): its procedure actions (argument model as
written, typed arguments as planned, planner, executor), its expected state for planning and resume,
its safe state, the temperature it reads and how it shows itself on the rig panel. A :class:`Driver`
is one model of instrument in that role: its rig-file config model (the entry's ``driver:``), its
factory and the simulator that stands in for it. The resolver, the engine, the simulated rig and the
displays only ever go through these; rig/kinds/registry.py lists the kinds and the drivers.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

from pydantic import BaseModel, ConfigDict

from rig.config import InstrumentConfig, RigConfig
from rig.kinds.live import InstrumentPanel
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

    instrument: str
    config: InstrumentConfig
    state: InstrumentState | None  # the instrument's expected state before the step; the planner updates it

    @property
    def rig(self) -> RigConfig:
        """The rig file the plan is made for."""

    def error(self, message: str, *at: str | int) -> None:
        """Report a problem at the step's arguments (``at``: a key below them, e.g. ``'setpoint'``)."""


Planner = Callable[[PlanStep, Any], Planned | None]
Executor = Callable[[RunContext, Action, Any], Awaitable[None]]
#: the reference equipment an action relies on, from the rig and the instrument's entry
ReferencesOf = Callable[[RigConfig, Any], Sequence[str]]


@dataclass(frozen=True)
class ActionDef:
    """One action of a kind (``table.step``): its arguments, planner and executor."""

    args: type[ActionArgs]  # as written in the procedure
    planned: type[PlannedArgs]  # as the plan carries them
    plan: Planner
    run: Executor
    references: tuple[str, ...] | ReferencesOf = ()  # reference equipment the action relies on
    summary: str = ""

    def references_of(self, rig: RigConfig, cfg: InstrumentConfig) -> list[str]:
        """The names (in the rig file's ``references``) of the equipment this action relies on."""
        refs = self.references if isinstance(self.references, tuple) else self.references(rig, cfg)
        return list(refs)


@dataclass(frozen=True)
class SafeStateSpec:
    """How a kind is brought to its safe state and what the journal calls it."""

    action: str  # journalled, e.g. 'heater_off'
    label: str  # what a person reads for it, e.g. 'heater off'
    unknown: str  # the message when it cannot be confirmed
    confirm: Callable[[Any, Clock], Awaitable[ReadBack]]  # send the safe command, then read the state back
    keep_trying: bool = False  # retried until the run closes its links when unconfirmed
    trips: tuple[str, ...] = ()  # the interlocks that bring it to its safe state at once (not only at the end)


@dataclass(frozen=True)
class SimOptions:
    """What a driver's simulator is told of its instrument's rig-file entry: its own keyword options, and
    what the instrument sets of the world all simulators share (the table's speed, the chamber's lag)."""

    simulator: dict[str, Any] = field(default_factory=dict)
    world: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Driver:
    """One model of instrument in a kind's role: its rig-file entry, its factory and its simulator."""

    name: str  # as the rig file writes it ('driver: metrahit')
    kind: str  # the role it fills ('thermometer')
    config: type[InstrumentConfig]  # the rig-file entry, with ``driver: Literal[name]``
    make: Callable[[str, Any, str, Clock], Any]  # (name, config, url, clock) -> driver
    # 'module:function' of its simulator (a drivers.sim SimulatorFactory), loaded only for a simulated rig:
    # the real-rig path imports no simulator. None: no simulator, the instrument is reached at its own URL
    simulator: str | None = None
    sim_options: Callable[[Any, RigConfig], SimOptions] | None = None


@dataclass(frozen=True)
class Kind:
    """Everything about one role an instrument plays on the rig, whichever driver fills it."""

    name: str  # as written in the rig file ('kind: step_table')
    default_driver: str  # the driver an entry without ``driver:`` names
    config: type[InstrumentConfig]  # what every entry of this kind has, whichever its driver
    actions: dict[str, ActionDef] = field(default_factory=dict)
    initial_state: Callable[[RigConfig, Any], InstrumentState] | None = None
    state_model: type[InstrumentState] | None = None
    # a plan written before plans kept states: (state before or None, action name, planned args) -> state after
    legacy_state: Callable[[Any, str, Any], InstrumentState | None] | None = None
    restore: Callable[[RunContext, str, Any], Awaitable[None]] | None = None  # back to a state, on resume
    # on resume, whether a soak must be done again: None, or (temperatures read, setpoint) when off its band
    resoak_needed: Callable[[RunContext, str, Any, Any], Awaitable[tuple[list[float], float] | None]] | None = None
    safe_state: SafeStateSpec | None = None
    # a temperature it reads all through the run: (role, driver -> reading); the role says what the
    # reading judges: 'controller' (a controller's own probe), 'thermometer' (a reference probe)
    temperature: tuple[str, Callable[[Any], Awaitable[Any]]] | None = None
    panel: type[InstrumentPanel] = InstrumentPanel  # its live state on the rig panel, and how it reads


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


__all__ = ["Action", "ActionArgs", "ActionDef", "Driver", "Executor", "InstrumentPanel", "InstrumentState", "Kind",
           "NoArgs", "NoPlannedArgs", "PlanStep", "Planned", "PlannedArgs", "Planner", "RunContext", "SafeStateSpec",
           "SimOptions", "fmt_s", "serial_settings"]

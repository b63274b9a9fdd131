"""The engine's run state: one object holding everything about a run that changes while it goes.

The engine (:mod:`rig.engine.engine`) and its collaborators (the run control, the watchers, the
safe states, the teardown, the restore on resume) each hold a reference to the same
:class:`EngineState`; none keeps a copy of any field. Every field has its value from the start, so a
reader never has to ask whether one exists yet.
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from rig.engine import interlocks

if TYPE_CHECKING:
    from rig.procedure.plan import Action


def _set_event() -> asyncio.Event:
    event = asyncio.Event()
    event.set()
    return event


@dataclass
class EngineState:
    """Where a run is, what it was asked to do, what its watchers saw and how its rig was left."""

    # ------------------------------------------------------------------ the procedure
    status: str = "running"  # running, completed, aborted, failed, unsafe
    error: str = ""  # why the run ended other than 'completed' ('' while running or when completed)
    aborted_by: str | None = None  # who ended the run early: 'operator', 'interlock' or 'storage'
    completed_index: int = 0  # the last action done (resume continues after it)
    current: Action | None = None  # the action being executed
    action_started: float = 0.0  # clock time the current action started
    started: float = 0.0  # clock time this process started the run (or its resume)
    operator_s: float = 0.0  # clock seconds spent waiting for the operator (prompts, pauses)

    # ------------------------------------------------------------------ what the run was asked to do
    running: asyncio.Event = field(default_factory=_set_event)  # clear while paused
    control: asyncio.Event = field(default_factory=asyncio.Event)  # set by a pause or abort: wakes a waiting step
    aborted: asyncio.Event = field(default_factory=asyncio.Event)  # wakes a prompt waiting for its answer
    abort_reason: str | None = None
    failure: str | None = None  # the disk refused the run's data: the run ends 'failed'

    # ------------------------------------------------------------------ what the watchers saw
    conditions: interlocks.Conditions = field(default_factory=lambda: interlocks.Conditions(now=0.0))
    sight: interlocks.ReadingWatch = field(default_factory=lambda: interlocks.ReadingWatch(1.0))
    temperatures: dict[str, tuple[str, float]] = field(default_factory=dict)  # instrument -> (role, latest degC)
    lost: dict[str, str] = field(default_factory=dict)  # instrument -> why it is lost, until it answers again
    active_trips: set[str] = field(default_factory=set)  # the interlocks tripped and not cleared yet
    tasks: list[asyncio.Task[None]] = field(default_factory=list)  # the watchers' background tasks

    # ------------------------------------------------------------------ how the rig was left
    confirmed: dict[str, str] = field(default_factory=dict)  # instrument -> its safe action, read back
    unsafe: dict[str, str] = field(default_factory=dict)  # instrument -> its safe state that is not confirmed
    retries: dict[str, asyncio.Task[None]] = field(default_factory=dict)  # instrument -> retrying its safe state
    ended_as: tuple[str, str] = ("running", "")  # status and error of the procedure, before 'unsafe'

    @classmethod
    def begin(cls, now: float, *, reading_interval: float, start_after: int = 0) -> EngineState:
        """The state of a run that starts (or resumes after action ``start_after``) at clock time ``now``."""
        return cls(completed_index=start_after, action_started=now, started=now,
                   conditions=interlocks.Conditions(now=now), sight=interlocks.ReadingWatch(reading_interval))

    @property
    def paused(self) -> bool:
        """True while the procedure is held."""
        return not self.running.is_set()

"""The one observer interface: what the engine publishes (journal events, progress) reaches every
subscriber (the journal file, the progress display, the TUI, a test) through :class:`EventBus`.

The engine calls ``journal.write("event", **fields)`` and ``journal.progress(p)`` (a :class:`Journal`
is the bus with the journal file as its first subscriber). Each event is validated against its model
(:mod:`rig.engine.events`) once, then handed to the subscribers in order. A *durable* subscriber (the
journal file) sees it first and its failure is the writer's failure: a run must not go on unrecorded
(the run's journal file reports a failing disk to the engine instead, :mod:`rig.engine.storage`, which
ends the run at its next checkpoint; the safe state must never wait on a disk).
Any other subscriber is a display: an exception in it is logged and swallowed, since an observer must
never stop a run. Subscribers are called on the writer's thread and must not block.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from drivers.clock import Clock
from rig.engine.events import JournalEvent, make_event

if TYPE_CHECKING:
    from rig.engine.run_progress import Progress

log = logging.getLogger(__name__)


@runtime_checkable
class RunObserver(Protocol):
    """A subscriber of a run: every journal event (status changes, prompts and answers included) and
    every progress report."""

    def on_event(self, event: JournalEvent) -> None:
        """A journal event, after the journal file has it."""

    def on_progress(self, progress: Progress) -> None:
        """Where the run is (often: every progress interval of a waiting step)."""


@dataclass
class Callbacks:
    """A :class:`RunObserver` from plain functions (either may be left out)."""

    event: Callable[[JournalEvent], Any] | None = None
    progress: Callable[[Progress], Any] | None = None

    def on_event(self, event: JournalEvent) -> None:
        if self.event is not None:
            self.event(event)

    def on_progress(self, progress: Progress) -> None:
        if self.progress is not None:
            self.progress(progress)


class EventBus:
    """Makes events (stamped with ``clock``, checked against their model) and publishes them."""

    def __init__(self, clock: Clock) -> None:
        self.clock = clock
        self._durable: list[RunObserver] = []
        self._observers: list[RunObserver] = []
        self._broken: set[int] = set()  # observers whose failure was logged already

    def subscribe(self, observer: RunObserver, *, durable: bool = False) -> None:
        """Pass every event and progress report from now on to ``observer``."""
        if not isinstance(observer, RunObserver):
            raise TypeError(f"{observer!r} is not a RunObserver (on_event, on_progress)")
        (self._durable if durable else self._observers).append(observer)

    @property
    def observed(self) -> bool:
        """True when some display listens (a progress report nobody reads is not built)."""
        return bool(self._observers)

    def write(self, event: str, **fields: Any) -> JournalEvent:
        """Make one event (``ts`` defaults to the clock's now) and publish it; returns it."""
        ts = fields.pop("ts", None)
        ev = make_event(event, self.clock.now() if ts is None else float(ts), **fields)
        self.publish(ev)
        return ev

    def publish(self, ev: JournalEvent) -> None:
        """Hand an event to the durable subscribers (errors propagate), then to the displays."""
        for obs in self._durable:
            obs.on_event(ev)
        for obs in list(self._observers):
            try:
                obs.on_event(ev)
            except Exception:  # noqa: BLE001 - an observer's bug must not end the run
                self._failed(obs)

    def progress(self, p: Progress) -> None:
        """Hand a progress report to every subscriber."""
        for obs in list(self._durable) + list(self._observers):
            try:
                obs.on_progress(p)
            except Exception:  # noqa: BLE001 - an observer's bug must not end the run
                self._failed(obs)

    def _failed(self, obs: RunObserver) -> None:
        if id(obs) not in self._broken:
            self._broken.add(id(obs))
            log.exception("observer %r failed (further failures of it are not logged)", obs)

"""The run journal: append-only JSON lines, fsynced, so a crash loses nothing already written.

Each line is one event of :mod:`rig.engine.events` (the one list of event types, each a pydantic
model): ``ts`` (clock time, UNIX s), ``utc`` (ISO text of ``ts``), ``event`` and the type's fields.
:class:`Journal` is the run's :class:`~rig.engine.observer.EventBus` with the journal file as its
first, durable subscriber: ``journal.write("segment_start", label=...)`` checks the fields against
the event's model, appends the line, then publishes the event to the other observers.
:func:`read_journal` gives the events back as their models.
"""

from __future__ import annotations

import json
import os
import threading
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from drivers.clock import Clock
from rig.engine.events import JournalEvent, JournalEventError, event_record, parse_event
from rig.engine.observer import EventBus, RunObserver

if TYPE_CHECKING:
    from rig.engine.engine import Progress


def _default(o: Any) -> Any:
    if hasattr(o, "item"):  # numpy scalars (inside free-form fields: a command's reply, a result)
        return o.item()
    if hasattr(o, "isoformat"):
        return o.isoformat()
    return str(o)


class JournalFile:
    """The durable subscriber: appends each event to ``journal.jsonl``; the line is flushed (and
    fsynced, unless the rig file says ``recording.fsync: false``) before the write returns."""

    def __init__(self, path: str | Path, *, fsync: bool = True) -> None:
        self.path = Path(path)
        self.fsync = fsync
        self._lock = threading.Lock()
        self._fh = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 - kept open for the run

    def on_event(self, event: JournalEvent) -> None:
        line = json.dumps(event_record(event), default=_default, ensure_ascii=False)
        with self._lock:
            self._fh.write(line + "\n")
            self._fh.flush()
            if self.fsync:
                os.fsync(self._fh.fileno())

    def on_progress(self, progress: Progress) -> None:
        """Progress is not journalled (the step boundaries are)."""

    def close(self) -> None:
        with self._lock:
            if not self._fh.closed:
                self._fh.close()


class Journal(EventBus):
    """A run's events: checked, appended durably to ``journal.jsonl``, then passed to ``observers``."""

    def __init__(self, path: str | Path, clock: Clock, *, fsync: bool = True,
                 observers: Iterable[RunObserver] = ()) -> None:
        super().__init__(clock)
        self.file = JournalFile(path, fsync=fsync)
        self.path = self.file.path
        self.subscribe(self.file, durable=True)
        for obs in observers:
            self.subscribe(obs)

    def close(self) -> None:
        """Close the file; later writes are an error."""
        self.file.close()


def read_journal(path: str | Path) -> Iterator[JournalEvent]:
    """Events of a journal in order, as their models; a torn line (crash mid-write) is skipped.

    Fields and event types of other versions are kept but not used (see :mod:`rig.engine.events`);
    a line that is JSON but not an event is an error naming the file and line.
    """
    p = Path(path)
    if p.is_dir():
        p = p / "journal.jsonl"
    with open(p, encoding="utf-8") as fh:
        for n, line in enumerate(fh, 1):
            line = line.strip()
            if not line:
                continue
            try:
                record = json.loads(line)
            except json.JSONDecodeError:
                continue
            if not isinstance(record, dict):
                raise JournalEventError(f"{p}:{n}:1: not a journal event (a JSON object)")
            try:
                yield parse_event(record)
            except JournalEventError as exc:
                raise JournalEventError(f"{p}:{n}:1: {record.get('event')!r} event: {exc}") from None

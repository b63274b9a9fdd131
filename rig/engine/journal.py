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
import logging
import os
import threading
from collections.abc import Collection, Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO

from drivers.clock import Clock
from rig.engine.events import JournalEvent, JournalEventError, event_record, parse_event
from rig.engine.observer import EventBus, RunObserver
from rig.engine.storage import Storage
from rig.run_input import MAX_JOURNAL_LINE, MAX_JSON_DEPTH, too_deep
from rig.text_file import open_regular

if TYPE_CHECKING:
    from rig.engine.run_progress import Progress


log = logging.getLogger(__name__)


def _default(o: Any) -> Any:
    if hasattr(o, "item"):  # numpy scalars (inside free-form fields: a command's reply, a result)
        return o.item()
    if hasattr(o, "isoformat"):
        return o.isoformat()
    return str(o)


class JournalFile:
    """The durable subscriber: appends each event to ``journal.jsonl``; the line is written (and
    fsynced, unless the rig file says ``recording.fsync: false``) before the write returns.

    With a :class:`~rig.engine.storage.Storage`, a failed write does not raise: the bytes not yet
    written are kept (in order, a torn line's rest included) and written before the next line, the
    storage is told (the engine then ends the run), and :meth:`close` spills what is still unwritten
    outside the runs directory. Without one, the error propagates to the writer.
    """

    def __init__(self, path: str | Path, *, fsync: bool = True, storage: Storage | None = None) -> None:
        self.path = Path(path)
        self.fsync = fsync
        self.storage = storage
        self._lock = threading.Lock()
        self._unwritten = bytearray()  # bytes of events not on disk yet (after a failed write)
        self.spilled: tuple[Path, int] | None = None  # where close() put what it could not write, lines
        self.lost = 0  # lines that could not be written anywhere
        self._fd: int | None = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)

    @property
    def unwritten_lines(self) -> int:
        """Events (or their torn rest) kept in memory because the disk refused them."""
        return self._unwritten.count(b"\n")

    def on_event(self, event: JournalEvent) -> None:
        line = json.dumps(event_record(event), default=_default, ensure_ascii=False)
        with self._lock:
            if self._fd is None:
                raise ValueError(f"{self.path}: the journal is closed")
            self._unwritten += (line + "\n").encode("utf-8")
            self._drain()

    def _drain(self) -> None:
        """Write what is kept, in order; on a failure keep the rest (a retry when the reserve was freed)."""
        assert self._fd is not None
        while self._unwritten:
            try:
                n = os.write(self._fd, self._unwritten)
            except OSError as exc:
                if self.storage is None:
                    self._unwritten.clear()
                    raise
                if self.storage.failed(exc, self.path):
                    continue
                return
            del self._unwritten[:n]
        if self.fsync:
            try:
                os.fsync(self._fd)
            except OSError as exc:
                if self.storage is None:
                    raise
                self.storage.failed(exc, self.path)

    def on_progress(self, progress: Progress) -> None:
        """Progress is not journalled (the step boundaries are)."""

    def close(self) -> None:
        """Write what is kept one last time; what still cannot be written goes to the spill folder."""
        with self._lock:
            if self._fd is None:
                return
            if self._unwritten:
                self._drain()
            if self._unwritten and self.storage is not None:
                self._spill(self.storage.spill / "journal.jsonl")
            os.close(self._fd)
            self._fd = None

    def _spill(self, target: Path) -> None:
        lines = self.unwritten_lines
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            with open(target, "ab") as fh:
                fh.write(self._unwritten)
        except OSError as exc:
            log.error("%d journal event(s) of %s could not be written anywhere: %s", lines, self.path, exc)
            self.lost = lines
        else:
            self.spilled = (target, lines)
        self._unwritten.clear()


class Journal(EventBus):
    """A run's events: checked, appended durably to ``journal.jsonl``, then passed to ``observers``."""

    def __init__(self, path: str | Path, clock: Clock, *, fsync: bool = True,
                 observers: Iterable[RunObserver] = (), storage: Storage | None = None) -> None:
        super().__init__(clock)
        self.file = JournalFile(path, fsync=fsync, storage=storage)
        self.path = self.file.path
        self.subscribe(self.file, durable=True)
        for obs in observers:
            self.subscribe(obs)

    def close(self) -> None:
        """Close the file; later writes are an error."""
        self.file.close()


def _journal_path(path: str | Path) -> Path:
    p = Path(path)
    return p / "journal.jsonl" if p.is_dir() else p


def _event_of(line: bytes, p: Path, n: int, wanted: Collection[str] | None) -> JournalEvent | None:
    """The event of journal line ``n`` (checked by :func:`_checked_lines`), None for a blank or torn
    line (or one not ``wanted``)."""
    try:
        # decoded here rather than by json (which first guesses the encoding): 0.1 s less per 200,000 lines
        record = json.loads(line.decode())
    except ValueError:  # blank, torn (a crash mid-write), or bytes that are not UTF-8
        return None
    if not isinstance(record, dict):
        raise JournalEventError(f"{p}:{n}:1: not a journal event (a JSON object)")
    if wanted is not None and record.get("event") not in wanted:
        return None
    try:
        return parse_event(record)
    except JournalEventError as exc:
        raise JournalEventError(f"{p}:{n}:1: {record.get('event')!r} event: {exc}") from None


#: every byte but the JSON openers and the newline: what translate() drops to count openers per line
_NOT_OPENERS = bytes(b for b in range(256) if b not in b"[{\n")


def _checked_lines(block: bytes, p: Path, first: int) -> list[bytes]:
    """The lines of ``block`` (lines ``first``, ``first + 1``... of the journal, without their newline).

    A line longer than any event or nested deeper than any is an error naming the file and line:
    the journal is input like any other file of a run (:mod:`rig.run_input`). The block is looked
    at as a whole first (each line's openers counted by one translate(), at C speed: a count per
    line made reading 5 % slower), and line by line only where a line may be one of those.
    """
    lines = block.split(b"\n")
    if lines and not lines[-1]:
        lines.pop()
    if (max(map(len, lines), default=0) > MAX_JOURNAL_LINE
            or max(map(len, block.translate(None, _NOT_OPENERS).split(b"\n")), default=0) > MAX_JSON_DEPTH):
        for n, line in enumerate(lines, first):
            if len(line) > MAX_JOURNAL_LINE:
                raise JournalEventError(f"{p}:{n}:1: a line of more than {MAX_JOURNAL_LINE} bytes, longer than "
                                        "any journal event: the journal is damaged")
            if (deep := too_deep(line)) is not None:
                raise JournalEventError(f"{p}:{n}:{deep + 1}: nested more than {MAX_JSON_DEPTH} levels deep: "
                                        "not a journal event")
    return lines


def read_journal(path: str | Path) -> Iterator[JournalEvent]:
    """Events of a journal in order, as their models; a torn line (crash mid-write) is skipped.

    Fields and event types of other versions are kept but not used (see :mod:`rig.engine.events`);
    a line that is JSON but not an event, or longer or more deeply nested than any event, is an
    error naming the file and line. A FIFO or device is not opened (a NotRegularFile, an OSError).
    """
    p = _journal_path(path)
    n = 1
    with open_regular(p) as fh:
        for block in _blocks(fh):
            lines = _checked_lines(block, p, n)
            for i, line in enumerate(lines, n):
                ev = _event_of(line, p, i, None)
                if ev is not None:
                    yield ev
            n += len(lines)


def _blocks(fh: BinaryIO, size: int = 1 << 20) -> Iterator[bytes]:
    """``fh`` in blocks of whole lines, read ``size`` bytes at a time (faster than a line at a time);
    a line longer than any event is its own block once it is (its start only, to be refused)."""
    rest = b""
    while chunk := fh.read(size):
        data = rest + chunk
        end = data.rfind(b"\n") + 1
        if end:
            yield data[:end]
        rest = data[end:]
        if len(rest) > MAX_JOURNAL_LINE:
            yield rest
            rest = b""
    if rest:
        yield rest


class JournalTail:
    """Reads a journal that is still being written, a second time only from where it left off.

    A running campaign's analysis steps each need the segments so far; its journal has ~200,000
    lines by the end, and reading them all again for each of ~30 steps took a quarter of the run's
    analysis time. Only complete lines are taken (a line being written is read next time). If the
    file no longer holds what was read (a repair cut its torn tail, or it was replaced), it is read
    again from the start. ``wanted``: the event types to parse (the others are skipped unparsed).
    """

    _CHECK = 64  # bytes before the offset that must still be there

    def __init__(self, path: str | Path, wanted: Collection[str] | None = None) -> None:
        self.path = _journal_path(path)
        self.wanted = None if wanted is None else frozenset(wanted)
        self._reset()

    def _reset(self) -> None:
        self.offset = 0
        self.lines = 0
        self._tail = b""

    def new_events(self) -> tuple[list[JournalEvent], bool]:
        """Events written since the last call, and whether the journal was read again from the start
        (the caller then drops what it built from earlier events)."""
        restarted = False
        with open_regular(self.path) as fh:
            if self.offset:
                fh.seek(self.offset - len(self._tail))
                if fh.read(len(self._tail)) != self._tail:
                    self._reset()
                    restarted = True
                    fh.seek(0)
            data = fh.read()
        end = data.rfind(b"\n") + 1
        # the line being written is read next time, but none is ever this long: refused now
        lines = _checked_lines(data[:end] if len(data) - end <= MAX_JOURNAL_LINE else data, self.path, self.lines + 1)
        events = []
        for line in lines:
            self.lines += 1
            ev = _event_of(line, self.path, self.lines, self.wanted)
            if ev is not None:
                events.append(ev)
        if end:
            self.offset += end
            self._tail = (self._tail + data[:end])[-self._CHECK :]
        return events, restarted

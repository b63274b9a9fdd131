"""What the laboratory store has yet to get: the outbox in ``runs/index.sqlite`` and its sender.

A rig that writes to a laboratory store writes its own index first, and notes in the same file's
``lab_outbox`` table which run changed; a :class:`Forwarder` thread sends those runs when the server
answers, retrying with a doubling wait when it does not. Nothing here waits for the server in the
caller's thread, so a run goes on whatever the network does; what is left when the process ends
stays in the outbox for the next process, and ``rig sync`` sends every run directory again.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime

from rig.engine.runstore import IndexUnavailable, SqliteStore

SCHEMA = """
CREATE TABLE IF NOT EXISTS lab_outbox (
    kind TEXT NOT NULL,
    key TEXT NOT NULL,
    version INTEGER NOT NULL,
    queued TEXT NOT NULL,
    attempts INTEGER NOT NULL DEFAULT 0,
    error TEXT,
    PRIMARY KEY (kind, key)
);
"""

#: the first wait after the server did not answer, and the longest (seconds)
FIRST_RETRY_S = 2.0
MAX_RETRY_S = 300.0


@dataclass(frozen=True)
class OutboxItem:
    """One row to send: ``kind`` ('run') and its key (the run id); ``version`` changes when it is queued
    again, so a send that raced a newer write does not take the newer one off the outbox."""

    kind: str
    key: str
    version: int
    queued: str
    attempts: int
    error: str | None


class Outbox(SqliteStore):
    """The ``lab_outbox`` table of the run index."""

    SCHEMA = SCHEMA

    def put(self, kind: str, key: str) -> None:
        """Note that ``key`` changed (queued again if it was waiting already)."""
        with self._db() as db:
            db.execute("INSERT INTO lab_outbox (kind, key, version, queued) VALUES (?, ?, 1, ?) "
                       "ON CONFLICT (kind, key) DO UPDATE SET version = version + 1, queued = excluded.queued",
                       (kind, key, datetime.now(UTC).isoformat()))

    def pending(self) -> list[OutboxItem]:
        """Everything not yet sent, oldest first."""
        with self._db() as db:
            rows = db.execute("SELECT * FROM lab_outbox ORDER BY queued, kind, key").fetchall()
        return [OutboxItem(**dict(r)) for r in rows]

    def done(self, item: OutboxItem) -> None:
        """``item`` reached the server (kept if it was queued again meanwhile)."""
        with self._db() as db:
            db.execute("DELETE FROM lab_outbox WHERE kind = ? AND key = ? AND version = ?",
                       (item.kind, item.key, item.version))

    def failed(self, item: OutboxItem, error: str) -> None:
        """A try to send ``item`` failed: count it and keep why."""
        with self._db() as db:
            db.execute("UPDATE lab_outbox SET attempts = attempts + 1, error = ? WHERE kind = ? AND key = ?",
                       (error, item.kind, item.key))


def retry_delay(failures: int, first: float = FIRST_RETRY_S, cap: float = MAX_RETRY_S) -> float:
    """The wait after ``failures`` (>= 1) rounds in a row that did not reach the server: doubling, capped."""
    return min(cap, first * 2.0 ** (failures - 1))


@dataclass
class Flush:
    """One round of sending: how many went, how many are left, and why the first failure failed."""

    sent: int = 0
    left: int = 0
    error: str | None = None


class Forwarder:
    """Sends the outbox with ``send`` (one item; raises :class:`IndexUnavailable` when the store
    refuses it). :meth:`flush` is one round in the caller's thread; :meth:`poke` wakes a daemon
    thread that does the rounds, waiting :func:`retry_delay` after each round that failed."""

    def __init__(self, outbox: Outbox, send: Callable[[OutboxItem], None], *,
                 first_retry: float = FIRST_RETRY_S, max_retry: float = MAX_RETRY_S) -> None:
        self.outbox = outbox
        self.send = send
        self.first_retry = first_retry
        self.max_retry = max_retry
        self.failures = 0  # rounds in a row that failed
        self.last: Flush | None = None
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()  # one round at a time
        self._idle = threading.Lock()  # the thread's end against a poke

    def flush(self) -> Flush:
        """Send what the outbox holds, oldest first; stop at the first failure (the server is away or
        refused it), which is counted on that item."""
        with self._lock:
            report = Flush()
            try:
                items = self.outbox.pending()
            except IndexUnavailable as exc:
                report.error = str(exc)
                return self._note(report)
            for n, item in enumerate(items):
                try:
                    self.send(item)
                    self.outbox.done(item)
                except IndexUnavailable as exc:
                    report.error, report.left = str(exc), len(items) - n
                    try:
                        self.outbox.failed(item, str(exc))
                    except IndexUnavailable:
                        pass  # the local index refused the note too: the item stays, uncounted
                    break
                report.sent += 1
            return self._note(report)

    def _note(self, report: Flush) -> Flush:
        self.failures = self.failures + 1 if report.error else 0
        self.last = report
        return report

    def poke(self) -> None:
        """Something was queued: send it soon, in the sender thread (started if none is running; it
        ends once the outbox is empty, so a process that runs many runs keeps no idle threads)."""
        with self._idle:
            self._wake.set()
            if self._thread is None:
                self._thread = threading.Thread(target=self._loop, name="lab-store-sender", daemon=True)
                self._thread.start()

    @property
    def running(self) -> bool:
        """Is a sender thread at work (or waiting out a back-off)?"""
        return self._thread is not None

    def stop(self, timeout: float | None = None) -> None:
        """End the sender thread (what it has not sent stays in the outbox)."""
        self._stop.set()
        self._wake.set()
        thread = self._thread
        if thread is not None:
            thread.join(timeout)

    def _loop(self) -> None:
        wait = 0.0
        while True:
            self._wake.wait(wait)
            self._wake.clear()
            if self._stop.is_set():
                return
            report = self.flush()
            if report.error is None:
                with self._idle:  # a poke after the flush read the outbox finds no thread and starts one
                    if not self._wake.is_set():
                        self._thread = None
                        return
                wait = 0.0
            else:
                wait = retry_delay(self.failures, self.first_retry, self.max_retry)
                # a poke during the wait must not turn the back-off into a busy retry
                deadline = time.monotonic() + wait
                while not self._stop.is_set() and (left := deadline - time.monotonic()) > 0:
                    self._stop.wait(left)
                if self._stop.is_set():
                    return
                wait = 0.0

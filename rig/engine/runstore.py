"""Run directories and the run index (``runs/index.sqlite``): every run, sensor and result.

The index is a cache of the run directories (journal.jsonl, run.json, results/*.json are the record):
a write waits for another process's lock at most ``timeout`` seconds, and whatever the index refuses
is one of the :class:`IndexUnavailable` errors below, never a bare ``sqlite3`` one.

The file carries the version of its layout (``PRAGMA user_version``, :data:`INDEX_VERSION`), checked
when a store first opens it: an older file is migrated in place, in one transaction; a newer one,
written by a later Sixcal, is refused (:class:`IndexTooNew`) rather than read or written wrongly.
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from rig.names import check_name

SCHEMA = """
CREATE TABLE IF NOT EXISTS runs (
    id TEXT PRIMARY KEY,
    procedure TEXT NOT NULL,
    sensor TEXT,
    rig TEXT NOT NULL,
    simulated INTEGER NOT NULL,
    started TEXT NOT NULL,
    ended TEXT,
    status TEXT NOT NULL,
    directory TEXT NOT NULL,
    message TEXT
);
CREATE TABLE IF NOT EXISTS results (
    run_id TEXT NOT NULL REFERENCES runs(id),
    name TEXT NOT NULL,
    sensor TEXT,
    channel TEXT,
    value REAL,
    uncertainty REAL,
    unit TEXT,
    created TEXT NOT NULL,
    json TEXT NOT NULL,
    PRIMARY KEY (run_id, name)
);
"""


def new_run_id(runs_dir: Path, procedure: str, sensor: str | None, when: datetime) -> str:
    """``20261214T021500Z-fog_tilt_table-0083`` (with a suffix if that directory exists).

    :class:`~rig.names.UnsafeName` if the procedure's name or the serial cannot be part of a
    directory name (validation refuses both; this is for callers that did not validate)."""
    check_name(procedure, "procedure name")
    if sensor:
        check_name(sensor, "sensor serial")
    base = f"{when.astimezone(UTC):%Y%m%dT%H%M%SZ}-{procedure}" + (f"-{sensor}" if sensor else "")
    run_id, n = base, 1
    while (runs_dir / run_id).exists():
        n += 1
        run_id = f"{base}-{n}"
    return run_id


#: the layout of the index file (``PRAGMA user_version``) this code reads and writes. Version 1 is the
#: layout written before the file had a version (the run store's tables below and the history's), so a
#: file without one (``user_version`` 0) is of version 1 once it says so
INDEX_VERSION = 1

#: ``MIGRATIONS[n]``: the statements that take an index from version ``n`` to ``n + 1``, each run inside
#: the one transaction of the migration. A new version adds its step here and raises INDEX_VERSION; a
#: file with no table yet skips them (its stores create their tables as the latest version has them)
MIGRATIONS: tuple[tuple[str, ...], ...] = (
    (),  # 0 -> 1: the unversioned layout is version 1; the file only gets its number
)

#: how long an index access waits for another process's lock before it gives up (seconds)
INDEX_WAIT_S = 30.0

REPAIR_HINT = "rig runs --repair rebuilds it from the run directories"


class IndexUnavailable(RuntimeError):
    """The run index refused an access; the message names the file and says why."""


class IndexBusy(IndexUnavailable):
    """Another process held the index's lock for longer than the bounded wait."""


class IndexDamaged(IndexUnavailable):
    """The index file is not a (whole) SQLite database."""


class IndexTooNew(IndexUnavailable):
    """The index file's layout is of a later version than this code knows."""


def index_version(db: sqlite3.Connection) -> int:
    """The layout version the open index file states (0: none, a file from before versions)."""
    return int(db.execute("PRAGMA user_version").fetchone()[0])


def _too_new(path: Path, version: int) -> IndexTooNew:
    return IndexTooNew(f"{path} has index version {version}, newer than this Sixcal's {INDEX_VERSION}: it was "
                       "written by a later Sixcal; use that one (this one neither reads nor changes it)")


def migrate(db: sqlite3.Connection, path: Path) -> None:
    """Bring the index open on ``db`` to :data:`INDEX_VERSION`: every step from its version on, and the
    new version number, in one transaction that holds the write lock from the start (a process that
    migrated it meanwhile leaves nothing to do); refuses a file newer than this code."""
    db.execute("BEGIN IMMEDIATE")
    try:
        version = index_version(db)
        if version > INDEX_VERSION:
            raise _too_new(path, version)
        if db.execute("SELECT count(*) FROM sqlite_master WHERE type = 'table'").fetchone()[0]:
            for step in MIGRATIONS[version:INDEX_VERSION]:
                for statement in step:
                    db.execute(statement)
        db.execute(f"PRAGMA user_version = {INDEX_VERSION:d}")
    except BaseException:
        db.rollback()
        raise
    db.commit()


def index_error(path: Path, exc: sqlite3.Error, waited: float) -> IndexUnavailable:
    """The :class:`IndexUnavailable` of a ``sqlite3`` error on the index at ``path``."""
    code = getattr(exc, "sqlite_errorcode", None)
    if code in (sqlite3.SQLITE_BUSY, sqlite3.SQLITE_LOCKED):
        return IndexBusy(f"{path} is locked by another process (waited {waited:g} s): {exc}")
    if code in (sqlite3.SQLITE_NOTADB, sqlite3.SQLITE_CORRUPT):
        return IndexDamaged(f"{path} is damaged: {exc} ({REPAIR_HINT})")
    return IndexUnavailable(f"{path} cannot be used: {exc}")


class SqliteStore:
    """A part of ``runs/index.sqlite`` with its own tables (``SCHEMA``); one short transaction per
    call, so several processes can share the file.

    Nothing is opened until the first call, so making a store never fails; the file's version is
    checked (an older file migrated) and the store's tables are created then. ``timeout``: the
    bounded wait for another process's lock, in seconds.
    """

    SCHEMA = ""

    def __init__(self, path: str | Path, *, timeout: float = INDEX_WAIT_S) -> None:
        self.path = Path(path)
        self.timeout = timeout
        self._ready = False

    @contextmanager
    def _db(self) -> Iterator[sqlite3.Connection]:
        """One connection and transaction: committed on success, closed in any case; every sqlite3
        error comes out as an :class:`IndexUnavailable`."""
        db: sqlite3.Connection | None = None
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            db = sqlite3.connect(self.path, timeout=self.timeout)
            db.row_factory = sqlite3.Row
            if not self._ready:
                version = index_version(db)
                if version > INDEX_VERSION:
                    raise _too_new(self.path, version)
                if version < INDEX_VERSION:
                    migrate(db, self.path)
                db.executescript(self.SCHEMA)
                self._ready = True
            with db:
                yield db
        except sqlite3.Error as exc:
            raise index_error(self.path, exc, self.timeout) from None
        finally:
            if db is not None:
                db.close()

    def check(self) -> None:
        """Read the index once: raises :class:`IndexUnavailable` if it cannot be used."""
        with self._db() as db:
            db.execute("SELECT count(*) FROM sqlite_master").fetchone()


class RunRow(BaseModel):
    """A run's row in the ``runs`` table."""

    id: str
    procedure: str
    sensor: str | None
    rig: str
    simulated: bool
    started: str  # ISO 8601
    ended: str | None
    status: str
    directory: str
    message: str | None


class ResultRow(BaseModel):
    """An analysis result's row in the ``results`` table (``json``: the result file's content)."""

    name: str
    sensor: str | None
    channel: str | None
    value: float | None
    uncertainty: float | None
    unit: str | None
    created: str
    payload: dict[str, Any]


class RunIndex(SqliteStore):
    """The SQLite index of runs."""

    SCHEMA = SCHEMA

    def replace_run(self, run: RunRow, results: list[ResultRow]) -> None:
        """Write a run's row and exactly these results (rows rebuilt from its directory), in one transaction."""
        with self._db() as db:
            db.execute("INSERT OR REPLACE INTO runs VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                       (run.id, run.procedure, run.sensor, run.rig, int(run.simulated), run.started, run.ended,
                        run.status, run.directory, run.message))
            db.execute("DELETE FROM results WHERE run_id = ?", (run.id,))
            db.executemany("INSERT INTO results VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                           [_result_values(run.id, r) for r in results])

    def add_run(self, run_id: str, *, procedure: str, sensor: str | None, rig: str, simulated: bool,
                started: datetime, directory: Path) -> None:
        """Record a new run as 'running'."""
        with self._db() as db:
            db.execute(
                "INSERT OR REPLACE INTO runs (id, procedure, sensor, rig, simulated, started, status, directory)"
                " VALUES (?, ?, ?, ?, ?, ?, 'running', ?)",
                (run_id, procedure, sensor, rig, int(simulated), started.isoformat(), str(directory)),
            )

    def set_status(self, run_id: str, status: str, *, ended: datetime | None = None, message: str = "") -> None:
        """Update a run's status (running, paused, completed, aborted, failed, unsafe)."""
        with self._db() as db:
            db.execute(
                "UPDATE runs SET status = ?, ended = ?, message = ? WHERE id = ?",
                (status, ended.isoformat() if ended else None, message, run_id),
            )

    def add_result(self, run_id: str, row: ResultRow) -> None:
        """Store one analysis result (its JSON, and the headline value for drift queries)."""
        with self._db() as db:
            db.execute("INSERT OR REPLACE INTO results VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)", _result_values(run_id, row))

    def run(self, run_id: str) -> dict[str, Any] | None:
        """One run's row."""
        with self._db() as db:
            row = db.execute("SELECT * FROM runs WHERE id = ?", (run_id,)).fetchone()
        return dict(row) if row else None

    def runs(self, sensor: str | None = None) -> list[dict[str, Any]]:
        """All runs (of one sensor), oldest first."""
        with self._db() as db:
            if sensor:
                rows = db.execute("SELECT * FROM runs WHERE sensor = ? ORDER BY started", (sensor,)).fetchall()
            else:
                rows = db.execute("SELECT * FROM runs ORDER BY started").fetchall()
        return [dict(r) for r in rows]

    def results(self, run_id: str) -> list[dict[str, Any]]:
        """The results of one run."""
        with self._db() as db:
            rows = db.execute("SELECT * FROM results WHERE run_id = ? ORDER BY name", (run_id,)).fetchall()
        return [dict(r) for r in rows]

    def scale_factors(self, sensor: str) -> list[dict[str, Any]]:
        """Every result of every run of ``sensor`` with its file's content (``json``), oldest run first."""
        with self._db() as db:
            rows = db.execute(
                "SELECT r.run_id, r.name, r.channel, r.value, r.uncertainty, r.unit, r.json, u.started, u.procedure "
                "FROM results r JOIN runs u ON u.id = r.run_id WHERE r.sensor = ? "
                "ORDER BY u.started, r.name", (sensor,)).fetchall()
        return [dict(r) for r in rows]


def _result_values(run_id: str, r: ResultRow) -> tuple[Any, ...]:
    return (run_id, r.name, r.sensor, r.channel, r.value, r.uncertainty, r.unit, r.created,
            json.dumps(r.payload, default=str))

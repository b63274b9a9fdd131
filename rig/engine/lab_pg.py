"""The laboratory's PostgreSQL store: connections, its versioned schema, and the runs of every rig.

The schema is the numbered SQL files of ``lab_schema/`` (``001_runs_and_register.sql``, ...), each
applied once, in order, by ``rig db upgrade`` (:func:`upgrade`), which notes it in ``schema_version``.
A store refuses a database of another version than :data:`LAB_VERSION` (older: upgrade it; newer:
a later Sixcal made it), so no rig writes a layout it does not know.

psycopg is imported when a store first connects: a rig without a laboratory store never loads it.
Credentials come from libpq (``PGUSER``, ``PGPASSWORD``, ``~/.pgpass``, ``PGSERVICE``), never from
the URL (:mod:`rig.store_url`).
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rig.engine.runstore import IndexUnavailable, ResultRow, RunRow
from rig.engine.store import LabStoreConflict, LabStoreSchema, LabStoreUnavailable
from rig.store_url import check_store_url, server_name

if TYPE_CHECKING:
    import psycopg

SCHEMA_DIR = Path(__file__).resolve().parent / "lab_schema"

#: how long a connection attempt waits for the server (seconds; libpq counts whole seconds, 2 at least)
CONNECT_TIMEOUT_S = 5

#: how long a statement waits for another rig's row lock (the certificate counter) before it gives up
LOCK_TIMEOUT_S = 120

#: one key for the advisory lock ``rig db upgrade`` holds, so two machines do not upgrade at once
_UPGRADE_LOCK = 0x5C1CA1


def migrations() -> list[tuple[int, str, Path]]:
    """The schema's steps, ``(version, name, file)``, in order: ``NNN_name.sql`` is version NNN."""
    steps = []
    for f in sorted(SCHEMA_DIR.glob("*.sql")):
        m = re.fullmatch(r"(\d{3})_(\w+)\.sql", f.name)
        if m is None:
            raise ValueError(f"{f}: a schema file is named NNN_name.sql")
        steps.append((int(m.group(1)), m.group(2), f))
    if [v for v, _, _ in steps] != list(range(1, len(steps) + 1)):
        raise ValueError(f"{SCHEMA_DIR}: the schema files must be numbered 001, 002, ... without a gap")
    return steps


#: the schema version this code reads and writes
LAB_VERSION = len(migrations())

_VERSION_TABLE = """CREATE TABLE IF NOT EXISTS schema_version (
    version INTEGER PRIMARY KEY, name TEXT NOT NULL, applied TIMESTAMPTZ NOT NULL DEFAULT now())"""


class LabDatabase:
    """Connections to one laboratory store; nothing is opened until the first call."""

    def __init__(self, url: str, *, connect_timeout: int = CONNECT_TIMEOUT_S) -> None:
        self.url = check_store_url(url)
        self.server = server_name(url)
        self.connect_timeout = connect_timeout
        self._checked = False

    @contextmanager
    def connect(self, *, check_schema: bool = True) -> Iterator[psycopg.Connection[Any]]:
        """One connection, one transaction (committed on success); a server that does not answer, or
        goes away meanwhile, is a :class:`LabStoreUnavailable` naming it."""
        import psycopg

        try:
            with psycopg.connect(self.url, connect_timeout=max(2, self.connect_timeout),
                                 application_name="sixcal", options="-c timezone=UTC") as conn:
                if check_schema and not self._checked:
                    self._check_version(conn)
                yield conn
        except psycopg.OperationalError as exc:
            raise LabStoreUnavailable(self.server, _first_line(exc)) from None
        except psycopg.errors.UniqueViolation as exc:
            raise LabStoreConflict(f"{self.server}: {_first_line(exc)}") from None
        except psycopg.Error as exc:
            raise IndexUnavailable(f"{self.server} refused: {_first_line(exc)}") from None

    def _check_version(self, conn: psycopg.Connection[Any]) -> None:
        version = database_version(conn)
        if version < LAB_VERSION:
            raise LabStoreSchema(f"{self.server} has schema version {version}, this Sixcal needs {LAB_VERSION}: "
                                 "run `rig db upgrade`")
        if version > LAB_VERSION:
            raise LabStoreSchema(f"{self.server} has schema version {version}, newer than this Sixcal's "
                                 f"{LAB_VERSION}: it was upgraded by a later Sixcal; use that one")
        self._checked = True

    def version(self) -> int:
        """The schema version the database states (0: none yet)."""
        with self.connect(check_schema=False) as conn:
            return database_version(conn)

    def upgrade(self, up_to: int = LAB_VERSION) -> list[int]:
        """Apply every schema step after the database's version up to ``up_to``, in one transaction
        under an advisory lock; returns the versions applied (none: it was up to date)."""
        if up_to > LAB_VERSION:
            raise ValueError(f"schema version {up_to} is unknown to this Sixcal (it knows up to {LAB_VERSION})")
        with self.connect(check_schema=False) as conn, conn.transaction():
            conn.execute("SELECT pg_advisory_xact_lock(%s)", (_UPGRADE_LOCK,))
            conn.execute(_VERSION_TABLE)
            current = database_version(conn)
            if current > LAB_VERSION:
                raise LabStoreSchema(f"{self.server} has schema version {current}, newer than this Sixcal's "
                                     f"{LAB_VERSION}; it is left as it is")
            applied = []
            for version, name, path in migrations():
                if current < version <= up_to:
                    conn.execute(path.read_text())  # our own files, no parameters
                    conn.execute("INSERT INTO schema_version (version, name) VALUES (%s, %s)", (version, name))
                    applied.append(version)
        return applied


def database_version(conn: psycopg.Connection[Any]) -> int:
    """``max(schema_version.version)``, 0 for a database without the table."""
    if conn.execute("SELECT to_regclass('schema_version')").fetchone() == (None,):
        return 0
    row = conn.execute("SELECT coalesce(max(version), 0) FROM schema_version").fetchone()
    return int(row[0]) if row else 0


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _iso(value: Any) -> Any:
    return value.isoformat() if isinstance(value, datetime) else value


def _row(cur: Any, row: tuple[Any, ...]) -> dict[str, Any]:
    return {d.name: _iso(v) for d, v in zip(cur.description, row, strict=True)}


_RUN_COLUMNS = "id, procedure, sensor, rig, simulated, started, ended, status, directory, message"


class LabRunStore(LabDatabase):
    """The runs of every rig of the laboratory (:class:`~rig.engine.store.RunStore`); a run is keyed
    by its id, and a write of a run id another rig holds is refused (:class:`LabStoreConflict`)."""

    def check(self) -> None:
        with self.connect() as conn:
            conn.execute("SELECT 1")

    def replace_run(self, run: RunRow, results: list[ResultRow]) -> None:
        """Upsert the run's row and exactly these results, in one transaction (sending it again
        changes nothing)."""
        with self.connect() as conn, conn.transaction():
            cur = conn.execute(
                f"INSERT INTO runs ({_RUN_COLUMNS}) VALUES (%s, %s, %s, %s, %s, %s, %s, %s, %s, %s) "
                "ON CONFLICT (id) DO UPDATE SET procedure = EXCLUDED.procedure, sensor = EXCLUDED.sensor, "
                "simulated = EXCLUDED.simulated, started = EXCLUDED.started, ended = EXCLUDED.ended, "
                "status = EXCLUDED.status, directory = EXCLUDED.directory, message = EXCLUDED.message, "
                "received = now() WHERE runs.rig = EXCLUDED.rig",
                (run.id, run.procedure, run.sensor, run.rig, run.simulated, run.started, run.ended, run.status,
                 run.directory, run.message))
            if cur.rowcount == 0:
                raise LabStoreConflict(f"{self.server} holds run {run.id} of another rig; not replaced by rig "
                                       f"{run.rig}'s")
            conn.execute("DELETE FROM results WHERE run_id = %s", (run.id,))
            with conn.cursor() as c:
                c.executemany("INSERT INTO results VALUES (%s, %s, %s, %s, %s, %s, %s, %s, %s)",
                              [(run.id, r.name, r.sensor, r.channel, r.value, r.uncertainty, r.unit, r.created,
                                json.dumps(r.payload, default=str)) for r in results])

    def add_run(self, run_id: str, *, procedure: str, sensor: str | None, rig: str, simulated: bool,
                started: datetime, directory: Path) -> None:
        self.replace_run(RunRow(id=run_id, procedure=procedure, sensor=sensor, rig=rig, simulated=simulated,
                                started=started.isoformat(), ended=None, status="running", directory=str(directory),
                                message=None), [])

    def set_status(self, run_id: str, status: str, *, ended: datetime | None = None, message: str = "") -> None:
        with self.connect() as conn:
            conn.execute("UPDATE runs SET status = %s, ended = %s, message = %s, received = now() WHERE id = %s",
                         (status, ended, message, run_id))

    def add_result(self, run_id: str, row: ResultRow) -> None:
        with self.connect() as conn:
            conn.execute("INSERT INTO results VALUES (%s, %s, %s, %s, %s, %s, %s, %s, %s) ON CONFLICT (run_id, name) "
                         "DO UPDATE SET sensor = EXCLUDED.sensor, channel = EXCLUDED.channel, value = EXCLUDED.value, "
                         "uncertainty = EXCLUDED.uncertainty, unit = EXCLUDED.unit, created = EXCLUDED.created, "
                         "json = EXCLUDED.json",
                         (run_id, row.name, row.sensor, row.channel, row.value, row.uncertainty, row.unit, row.created,
                          json.dumps(row.payload, default=str)))

    def _select(self, sql: str, params: tuple[Any, ...] = ()) -> list[dict[str, Any]]:
        with self.connect() as conn:
            cur = conn.execute(sql, params)  # our own statements
            return [_row(cur, r) for r in cur.fetchall()]

    def run(self, run_id: str) -> dict[str, Any] | None:
        rows = self._select(f"SELECT {_RUN_COLUMNS} FROM runs WHERE id = %s", (run_id,))
        return rows[0] if rows else None

    def runs(self, sensor: str | None = None) -> list[dict[str, Any]]:
        if sensor:
            return self._select(f"SELECT {_RUN_COLUMNS} FROM runs WHERE sensor = %s ORDER BY started, id", (sensor,))
        return self._select(f"SELECT {_RUN_COLUMNS} FROM runs ORDER BY started, id")

    def results(self, run_id: str) -> list[dict[str, Any]]:
        rows = self._select("SELECT run_id, name, sensor, channel, value, uncertainty, unit, created, json::text AS json "
                            "FROM results WHERE run_id = %s ORDER BY name", (run_id,))
        return rows

    def scale_factors(self, sensor: str) -> list[dict[str, Any]]:
        return self._select(
            "SELECT r.run_id, r.name, r.channel, r.value, r.uncertainty, r.unit, r.json::text AS json, u.started, "
            "u.procedure, u.rig FROM results r JOIN runs u ON u.id = r.run_id WHERE r.sensor = %s "
            "ORDER BY u.started, r.run_id, r.name", (sensor,))

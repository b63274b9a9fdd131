"""Run directories and the run index (``runs/index.sqlite``): every run, sensor and result."""

from __future__ import annotations

import json
import sqlite3
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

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


class SqliteStore:
    """A part of ``runs/index.sqlite`` with its own tables (``SCHEMA``); one short transaction per
    call, so several processes can share the file."""

    SCHEMA = ""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self._connect() as db:
            db.executescript(self.SCHEMA)

    def _connect(self) -> sqlite3.Connection:
        db = sqlite3.connect(self.path, timeout=30)
        db.row_factory = sqlite3.Row
        return db


class RunIndex(SqliteStore):
    """The SQLite index of runs."""

    SCHEMA = SCHEMA

    def add_run(self, run_id: str, *, procedure: str, sensor: str | None, rig: str, simulated: bool,
                started: datetime, directory: Path) -> None:
        """Record a new run as 'running'."""
        with self._connect() as db:
            db.execute(
                "INSERT OR REPLACE INTO runs (id, procedure, sensor, rig, simulated, started, status, directory)"
                " VALUES (?, ?, ?, ?, ?, ?, 'running', ?)",
                (run_id, procedure, sensor, rig, int(simulated), started.isoformat(), str(directory)),
            )

    def set_status(self, run_id: str, status: str, *, ended: datetime | None = None, message: str = "") -> None:
        """Update a run's status (running, paused, completed, aborted, failed, unsafe)."""
        with self._connect() as db:
            db.execute(
                "UPDATE runs SET status = ?, ended = ?, message = ? WHERE id = ?",
                (status, ended.isoformat() if ended else None, message, run_id),
            )

    def add_result(self, run_id: str, name: str, payload: dict[str, Any], *, sensor: str | None = None,
                   channel: str | None = None, value: float | None = None, uncertainty: float | None = None,
                   unit: str | None = None) -> None:
        """Store one analysis result (its JSON, and the headline value for drift queries)."""
        with self._connect() as db:
            db.execute(
                "INSERT OR REPLACE INTO results VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (run_id, name, sensor, channel, value, uncertainty, unit,
                 datetime.now(UTC).isoformat(), json.dumps(payload, default=str)),
            )

    def run(self, run_id: str) -> dict[str, Any] | None:
        """One run's row."""
        with self._connect() as db:
            row = db.execute("SELECT * FROM runs WHERE id = ?", (run_id,)).fetchone()
        return dict(row) if row else None

    def runs(self, sensor: str | None = None) -> list[dict[str, Any]]:
        """All runs (of one sensor), oldest first."""
        with self._connect() as db:
            if sensor:
                rows = db.execute("SELECT * FROM runs WHERE sensor = ? ORDER BY started", (sensor,)).fetchall()
            else:
                rows = db.execute("SELECT * FROM runs ORDER BY started").fetchall()
        return [dict(r) for r in rows]

    def results(self, run_id: str) -> list[dict[str, Any]]:
        """The results of one run."""
        with self._connect() as db:
            rows = db.execute("SELECT * FROM results WHERE run_id = ? ORDER BY name", (run_id,)).fetchall()
        return [dict(r) for r in rows]

"""Calibration history and certificate numbers in the run index (``runs/index.sqlite``).

Two tables of their own beside the run store's: ``certificate_numbers`` hands out numbers (an
AUTOINCREMENT key, so a number is never handed out twice even after rows are deleted) and
``calibration_history`` keeps every certified scale factor per sensor and axis, so a later
certificate can show the previous calibration and the drift.
"""

from __future__ import annotations

import json
import sqlite3
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from rig.engine.runstore import RunIndex, SqliteStore
from rig.engine.store import RunStore
from rig.result_text import shown_of_row

SCHEMA = """
CREATE TABLE IF NOT EXISTS certificate_numbers (
    number INTEGER PRIMARY KEY AUTOINCREMENT,
    serial TEXT NOT NULL,
    issued TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS calibration_history (
    certificate TEXT NOT NULL,
    serial TEXT NOT NULL,
    channel TEXT NOT NULL,
    method TEXT NOT NULL,
    scale_factor REAL NOT NULL,
    expanded_uncertainty REAL NOT NULL,
    unit TEXT NOT NULL,
    calibration_start TEXT NOT NULL,
    calibration_end TEXT NOT NULL,
    issued TEXT NOT NULL,
    runs TEXT NOT NULL,
    PRIMARY KEY (certificate, channel, method)
);
CREATE INDEX IF NOT EXISTS calibration_history_serial ON calibration_history (serial, channel, calibration_end);
"""

NUMBER_PREFIX = "SXC"


class HistoryEntry(BaseModel):
    certificate: str
    serial: str
    channel: str
    method: str
    scale_factor: float
    expanded_uncertainty: float
    unit: str
    calibration_start: str
    calibration_end: str
    issued: str
    runs: list[str]


class History(SqliteStore):
    """Certificate numbers and the calibration history (its own tables in the run index's file)."""

    SCHEMA = SCHEMA

    def next_number(self, serial: str, when: datetime | None = None) -> str:
        """A new certificate number, ``SXC-2026-000007``: the counter is global and never reused."""
        when = when or datetime.now(UTC)
        with self._db() as db:
            # BEGIN IMMEDIATE takes the write lock first, so two processes cannot draw the same number
            db.execute("BEGIN IMMEDIATE")
            cur = db.execute("INSERT INTO certificate_numbers (serial, issued) VALUES (?, ?)",
                             (serial, when.isoformat()))
            n = int(cur.lastrowid or 0)
        return f"{NUMBER_PREFIX}-{when:%Y}-{n:06d}"

    def record(self, entries: list[HistoryEntry]) -> None:
        """Store the certified results of one certificate."""
        with self._db() as db:
            _insert_entries(db, entries)

    def restore(self, issued: list[tuple[str, str, str]], entries: list[HistoryEntry]) -> None:
        """Put back what certificate files hold into a rebuilt index: their numbers ((number, serial,
        issued) each), so the counter continues after the highest and none is handed out again, and
        their certified results."""
        with self._db() as db:
            db.executemany("INSERT OR IGNORE INTO certificate_numbers (number, serial, issued) VALUES (?, ?, ?)",
                           [(number_of(n), serial, when) for n, serial, when in issued])
            _insert_entries(db, entries)

    def entries(self, serial: str) -> list[HistoryEntry]:
        """Every certified result of a sensor, oldest calibration first."""
        with self._db() as db:
            rows = db.execute("SELECT * FROM calibration_history WHERE serial = ? "
                              "ORDER BY calibration_end, certificate, channel, method", (serial,)).fetchall()
        return [_entry(r) for r in rows]

    def same_runs(self, serial: str, runs: list[str]) -> str | None:
        """The first certificate of ``serial`` made from exactly ``runs``, None if there is none: a
        certificate made from them again re-issues it (no new calibration, no drift)."""
        wanted = sorted(runs)
        with self._db() as db:
            rows = db.execute("SELECT DISTINCT certificate, runs FROM calibration_history WHERE serial = ? "
                              "ORDER BY certificate", (serial,)).fetchall()
        return next((r["certificate"] for r in rows if sorted(json.loads(r["runs"])) == wanted), None)

    def previous(self, serial: str, channel: str, before: str) -> HistoryEntry | None:
        """The latest certified result of ``channel`` whose calibration ended before ``before`` (ISO).

        Only calibrations that ended before this one started count, so re-issuing a certificate from the
        same runs shows the same previous calibration, not itself.
        """
        with self._db() as db:
            row = db.execute(
                "SELECT * FROM calibration_history WHERE serial = ? AND channel = ? AND calibration_end < ? "
                "ORDER BY calibration_end DESC, certificate DESC LIMIT 1", (serial, channel, before)).fetchone()
        return _entry(row) if row else None


def run_results(index: str | Path | RunStore, serial: str) -> list[dict[str, Any]]:
    """Every scale factor of every run of ``serial`` that the engine stored in the run store's
    ``results`` table (certified or not), oldest run first, as :func:`rig.result_text.shown_of_row`
    shows it (one row per channel: a multi-position result has three). ``index``: the run index's
    file, or a run store (the laboratory's)."""
    store = RunIndex(index) if isinstance(index, str | Path) else index
    out = []
    for r in store.scale_factors(serial):
        for s in shown_of_row(r):
            out.append({"run_id": r["run_id"], "procedure": r["procedure"], "started": r["started"],
                        "name": r["name"], "channel": s.channel, "value": s.value, "uncertainty": s.expanded,
                        "unit": s.unit, "text": s.text()})
    return out


def reissue_text(original: str) -> str:
    """What a certificate made again from the same runs is: said by ``rig certificate`` and the TUI."""
    return f"a re-issue of {original} from the same runs: it replaces no calibration and adds no drift"


def number_of(certificate: str) -> int:
    """The counter value of a certificate number: ``SXC-2026-000007`` -> 7."""
    return int(certificate.rsplit("-", 1)[1])


def _insert_entries(db: sqlite3.Connection, entries: list[HistoryEntry]) -> None:
    db.executemany(
        "INSERT OR REPLACE INTO calibration_history VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
        [(e.certificate, e.serial, e.channel, e.method, e.scale_factor, e.expanded_uncertainty, e.unit,
          e.calibration_start, e.calibration_end, e.issued, json.dumps(e.runs)) for e in entries],
    )


def _entry(row: Any) -> HistoryEntry:
    d = dict(row)
    d["runs"] = json.loads(d["runs"])
    return HistoryEntry(**d)


def drift_table(entries: list[HistoryEntry]) -> list[dict[str, Any]]:
    """Per channel and method, each calibration with its drift from the one before (value, per year,
    and in units of the combined U). A certificate made from the same runs as one before re-issues it
    (``reissue_of``): the same calibration, so no drift, and the next drift is from the first."""
    out: list[dict[str, Any]] = []
    last: dict[tuple[str, str], HistoryEntry] = {}
    for e in entries:
        key = (e.channel, e.method)
        prev = last.get(key)
        row: dict[str, Any] = e.model_dump()
        if prev is not None and sorted(prev.runs) == sorted(e.runs):
            row["reissue_of"] = prev.certificate
            out.append(row)
            continue
        if prev is not None:
            row.update(drift_values(e.scale_factor, e.expanded_uncertainty, e.calibration_end, prev))
        out.append(row)
        last[key] = e
    return out


def drift_values(value: float, expanded: float | None, end: str, prev: HistoryEntry) -> dict[str, float | None]:
    """Drift of ``value`` from ``prev``: difference, per year, and over √(U₁² + U₂²) (None where a value
    states no U: an indicative result)."""
    drift = value - prev.scale_factor
    days = (datetime.fromisoformat(end) - datetime.fromisoformat(prev.calibration_end)).total_seconds() / 86400.0
    u = None if expanded is None else (expanded**2 + prev.expanded_uncertainty**2) ** 0.5
    return {"drift": drift, "drift_per_year": drift / (days / 365.25) if days > 1.0 else None,
            "drift_en": drift / u if u else None}

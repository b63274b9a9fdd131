"""The certificate register and calibration history, one interface for one rig and for a laboratory.

:class:`LocalRegister` is the embedded one (``runs/index.sqlite``, :class:`rig.history.History`);
:class:`LabRegister` is the laboratory's PostgreSQL store, shared by every rig: its numbers come from
one counter row, taken with ``SELECT ... FOR UPDATE`` in the transaction that registers the
certificate, so numbers are unique and without a gap across the rigs (a certificate whose files
cannot be written, or whose transaction does not commit, takes no number and leaves no file).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any, Protocol

from rig.engine.lab_pg import LOCK_TIMEOUT_S, LabDatabase
from rig.engine.runstore import INDEX_WAIT_S
from rig.engine.store import LabStoreConflict
from rig.history import NUMBER_PREFIX, History, HistoryEntry, number_of


@dataclass
class Registration:
    """What the register keeps of a certificate whose files were written with its number."""

    serial: str
    runs: list[str]
    issued: str
    provisional: bool
    certificate: dict[str, Any]  # the certificate's JSON
    files: dict[str, Path] = field(default_factory=dict)  # kind ('pdf', ...) -> the file written
    entries: list[HistoryEntry] = field(default_factory=list)  # its certified results (none if provisional)


#: writes a certificate's files under the number it is given and says what to register
Writer = Callable[[str], Registration]


class Register(Protocol):
    """Certificate numbers and the calibration history per sensor."""

    def issue(self, serial: str, when: datetime, write: Writer) -> str:
        """A new number, handed to ``write``; what it returns is registered. Returns the number."""

    def same_runs(self, serial: str, runs: list[str]) -> str | None:
        """The first certificate of ``serial`` made from exactly ``runs``."""

    def previous(self, serial: str, channel: str, before: str) -> HistoryEntry | None:
        """The latest certified result of ``channel`` whose calibration ended before ``before``."""

    def entries(self, serial: str) -> list[HistoryEntry]:
        """Every certified result of a sensor, oldest calibration first."""


def certificate_number(seq: int, when: datetime) -> str:
    """``SXC-2026-000007``: the counter value with the year of issue."""
    return f"{NUMBER_PREFIX}-{when:%Y}-{seq:06d}"


class LocalRegister(History):
    """One rig's register in ``runs/index.sqlite``: a number is drawn in its own short transaction
    (the index's lock is not held while the files are made) and never reused; the certified results
    are recorded once the files are written."""

    def issue(self, serial: str, when: datetime, write: Writer) -> str:
        number = self.next_number(serial, when)
        self.record(write(number).entries)
        return number


def file_hashes(files: dict[str, Path]) -> dict[str, str]:
    """``{file name: SHA-256}`` of a certificate's files."""
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in files.values()}


_HISTORY_COLUMNS = ("certificate, serial, channel, method, scale_factor, expanded_uncertainty, unit, "
                    "calibration_start, calibration_end, issued, runs")


class LabRegister(LabDatabase):
    """The laboratory's register (PostgreSQL), shared by its rigs."""

    def issue(self, serial: str, when: datetime, write: Writer) -> str:
        reg: Registration | None = None
        try:
            with self.connect() as conn, conn.transaction():
                conn.execute(f"SET LOCAL lock_timeout = '{LOCK_TIMEOUT_S:d}s'")
                row = conn.execute("SELECT last FROM certificate_counter WHERE id = 1 FOR UPDATE").fetchone()
                seq = int(row[0]) + 1 if row else 1
                number = certificate_number(seq, when)
                reg = write(number)
                _insert_certificate(conn, number, seq, reg, file_hashes(reg.files))
                conn.execute("UPDATE certificate_counter SET last = %s WHERE id = 1", (seq,))
        except BaseException:
            # the number was not registered, so it is handed out again: files bearing it are no certificate
            for p in (reg.files.values() if reg is not None else ()):
                p.unlink(missing_ok=True)
            raise
        return number

    def register_existing(self, number: str, reg: Registration) -> str:
        """Register a certificate issued before (``rig sync`` of a rig's own certificates): 'added',
        'present' (the same certificate is there) or raises :class:`LabStoreConflict` (another
        certificate has that number). The counter goes on after the highest number registered."""
        with self.connect() as conn, conn.transaction():
            conn.execute(f"SET LOCAL lock_timeout = '{LOCK_TIMEOUT_S:d}s'")
            conn.execute("SELECT last FROM certificate_counter WHERE id = 1 FOR UPDATE")
            row = conn.execute("SELECT serial, runs FROM certificates WHERE number = %s", (number,)).fetchone()
            if row is not None:
                if row[0] == reg.serial and sorted(row[1]) == sorted(reg.runs):
                    return "present"
                raise LabStoreConflict(f"{self.server}: certificate number {number} is registered for sensor "
                                       f"{row[0]} from runs {', '.join(row[1])}, not for this one of sensor "
                                       f"{reg.serial}")
            seq = number_of(number)
            _insert_certificate(conn, number, seq, reg, file_hashes(reg.files))
            conn.execute("UPDATE certificate_counter SET last = greatest(last, %s) WHERE id = 1", (seq,))
        return "added"

    def certificates(self) -> list[dict[str, Any]]:
        """The register: every certificate's number, sensor, runs, issue date and files, by number."""
        with self.connect() as conn:
            cur = conn.execute("SELECT number, seq, serial, runs, issued, provisional, files FROM certificates "
                               "ORDER BY seq")
            names = [d.name for d in cur.description or ()]
            return [dict(zip(names, r, strict=True)) for r in cur.fetchall()]

    def _history(self, where: str, params: tuple[Any, ...], tail: str = "") -> list[HistoryEntry]:
        with self.connect() as conn:
            cur = conn.execute(f"SELECT {_HISTORY_COLUMNS} FROM calibration_history WHERE {where} {tail}",
                               params)  # our own statements
            names = [d.name for d in cur.description or ()]
            return [HistoryEntry(**dict(zip(names, r, strict=True))) for r in cur.fetchall()]

    def entries(self, serial: str) -> list[HistoryEntry]:
        return self._history("serial = %s", (serial,), "ORDER BY calibration_end, certificate, channel, method")

    def previous(self, serial: str, channel: str, before: str) -> HistoryEntry | None:
        rows = self._history("serial = %s AND channel = %s AND calibration_end < %s", (serial, channel, before),
                             "ORDER BY calibration_end DESC, certificate DESC LIMIT 1")
        return rows[0] if rows else None

    def same_runs(self, serial: str, runs: list[str]) -> str | None:
        with self.connect() as conn:
            rows = conn.execute("SELECT DISTINCT certificate, runs FROM calibration_history WHERE serial = %s "
                                "ORDER BY certificate", (serial,)).fetchall()
        return next((c for c, r in rows if sorted(r) == sorted(runs)), None)


def _insert_certificate(conn: Any, number: str, seq: int, reg: Registration, hashes: dict[str, str]) -> None:
    conn.execute("INSERT INTO certificates (number, seq, serial, runs, issued, provisional, certificate, files) "
                 "VALUES (%s, %s, %s, %s::jsonb, %s, %s, %s::jsonb, %s::jsonb)",
                 (number, seq, reg.serial, json.dumps(reg.runs), reg.issued, reg.provisional,
                  json.dumps(reg.certificate, default=str), json.dumps(hashes)))
    with conn.cursor() as cur:
        cur.executemany(
            f"INSERT INTO calibration_history ({_HISTORY_COLUMNS}) VALUES (%s, %s, %s, %s, %s, %s, %s, %s, %s, %s, "
            "%s::jsonb) ON CONFLICT DO NOTHING",
            [(number, e.serial, e.channel, e.method, e.scale_factor, e.expanded_uncertainty, e.unit,
              e.calibration_start, e.calibration_end, e.issued, json.dumps(e.runs)) for e in reg.entries])


def open_register(index: Path, lab_url: str | None, *, timeout: float = INDEX_WAIT_S) -> LocalRegister | LabRegister:
    """The register certificates are numbered in: the laboratory's if ``lab_url``, else ``index``'s."""
    return LabRegister(lab_url) if lab_url else LocalRegister(index, timeout=timeout)

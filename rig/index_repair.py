"""``rig runs --repair``: the run index rebuilt from the run directories.

The run directories are the record; the index (``runs/index.sqlite``) is their cache. Every run
directory's rows (its run and its results) are written again from its ``run.json``, journal and
``results/*.json`` (:func:`~rig.engine.index_sync.rows_of_run`, as a run catches up at its end);
rows of runs whose directory is not there are left as they are. A damaged file is moved aside, never
deleted, and the new index also gets back what the certificate files in the run directories hold:
their numbers (so the counter goes on after the highest and none is handed out twice) and their
certified results (the calibration history).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from pydantic import ValidationError

from rig.engine.index_sync import rows_of_run
from rig.engine.runstore import IndexDamaged, RunIndex
from rig.history import History, HistoryEntry, number_of
from rig.run_input import load_run_json
from rig.run_segments import is_run_dir


@dataclass
class Repair:
    """What a rebuild did."""

    index: Path
    runs: int = 0
    results: int = 0
    skipped: list[str] = field(default_factory=list)  # "<dir>: why"
    damaged_copy: Path | None = None  # where the damaged file went
    certificates: list[str] = field(default_factory=list)  # numbers found (a new index only)

    def lines(self) -> list[str]:
        """The report, as the command prints it."""
        out = [f"{self.index}: rebuilt the rows of {self.runs} run(s) and {self.results} result(s) "
               "from the run directories"]
        if self.damaged_copy is not None:
            out.append(f"the damaged file is kept as {self.damaged_copy}")
            if self.certificates:
                last = max(self.certificates, key=number_of)
                out.append(f"{len(self.certificates)} certificate file(s) found, numbers continue after {last}; "
                           "certificates written outside the run directories (--out) are not in the history")
            else:
                out.append("no certificate file found in the run directories: numbers start again at 1 unless "
                           "certificates were written elsewhere (--out)")
        out += [f"skipped {s}" for s in self.skipped]
        return out


def repair_index(runs_dir: Path, *, timeout: float | None = None) -> Repair:
    """Rebuild ``runs_dir/index.sqlite`` from the run directories in ``runs_dir``."""
    path = runs_dir / "index.sqlite"
    kw = {} if timeout is None else {"timeout": timeout}
    report = Repair(index=path)
    index = RunIndex(path, **kw)
    fresh = not path.exists()
    if not fresh:
        try:
            index.check()
        except IndexDamaged:
            report.damaged_copy = _move_aside(path)
            index, fresh = RunIndex(path, **kw), True
    for run_dir in sorted(d for d in runs_dir.iterdir() if d.is_dir() and is_run_dir(d)):
        try:
            row, results = rows_of_run(run_dir)
        except (OSError, ValueError, KeyError) as exc:  # one unreadable run does not stop the others
            report.skipped.append(f"{run_dir}: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}")
            continue
        index.replace_run(row, results)
        report.runs += 1
        report.results += len(results)
    if fresh:
        _restore_certificates(runs_dir, History(path, **kw), report)
    return report


def _move_aside(path: Path) -> Path:
    """Move the damaged index and its journal files aside (a hot ``-journal`` left beside a new file
    would be rolled back into it)."""
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    target = path.with_name(f"{path.name}.damaged-{stamp}")
    for suffix in ("", "-journal", "-wal", "-shm"):
        src = path.with_name(path.name + suffix)
        if src.exists():
            src.rename(target.with_name(target.name + suffix))
    return target


def _restore_certificates(runs_dir: Path, history: History, report: Repair) -> None:
    from rig.certificate.compose import history_entries
    from rig.certificate.model import Certificate

    issued: list[tuple[str, str, str]] = []
    entries: list[HistoryEntry] = []
    for f in sorted(runs_dir.glob("*/certificate-*.json")):
        try:
            cert = Certificate.model_validate(load_run_json(f.parent, f.name))
            number_of(cert.number)
        except (OSError, ValueError, ValidationError, IndexError) as exc:
            report.skipped.append(f"{f}: not a certificate this version reads ({str(exc).splitlines()[0]})")
            continue
        issued.append((cert.number, cert.item.serial, cert.dates.issued))
        if cert.provisional is None:  # as when issued: a provisional one is no calibration of record
            entries += history_entries(cert)
        report.certificates.append(cert.number)
    if issued:
        history.restore(issued, entries)

"""``rig sync``: what a rig's run directories hold, (re)sent to the laboratory store.

Every run directory's rows (as ``rig runs --repair`` rebuilds them: :func:`rows_of_run`) are upserted
by run id, every certificate file of a run directory is registered by its number if the register
does not have it (:meth:`~rig.lab_register.LabRegister.register_existing`), and the outbox is
emptied of what was sent. Sending twice changes nothing; a server that does not answer stops the
sync with the server named, and everything stays where it was for the next one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from pydantic import ValidationError

from rig.engine.index_sync import rows_of_run
from rig.engine.lab_link import LinkedIndex
from rig.engine.lab_pg import LabRunStore
from rig.engine.runstore import INDEX_WAIT_S
from rig.engine.store import LabStoreConflict
from rig.lab_register import LabRegister, Registration
from rig.run_input import load_run_json
from rig.run_segments import is_run_dir


@dataclass
class SyncReport:
    """What a sync sent."""

    server: str
    runs: int = 0
    results: int = 0
    certificates_added: int = 0
    certificates_present: int = 0
    outbox_left: int = 0
    skipped: list[str] = field(default_factory=list)  # "<file>: why"

    def lines(self) -> list[str]:
        out = [f"{self.server}: {self.runs} run(s) with {self.results} result(s) sent; certificates: "
               f"{self.certificates_added} registered, {self.certificates_present} already there"]
        if self.outbox_left:
            out.append(f"{self.outbox_left} queued row(s) left in the outbox")
        return out + [f"skipped {s}" for s in self.skipped]


def sync_runs_dir(runs_dir: Path, lab_url: str, *, timeout: float = INDEX_WAIT_S) -> SyncReport:
    """Send every run and certificate of ``runs_dir`` to the laboratory store at ``lab_url``."""
    store = LabRunStore(lab_url)
    report = SyncReport(server=store.server)
    store.check()  # a server that does not answer (or an old schema) is said before anything is read
    for run_dir in sorted(d for d in runs_dir.iterdir() if d.is_dir() and is_run_dir(d)):
        try:
            row, results = rows_of_run(run_dir)
        except (OSError, ValueError, KeyError) as exc:  # one unreadable run does not stop the others
            report.skipped.append(f"{run_dir}: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}")
            continue
        try:
            store.replace_run(row, results)
        except LabStoreConflict as exc:
            report.skipped.append(f"{run_dir}: {exc}")
            continue
        report.runs += 1
        report.results += len(results)
    _sync_certificates(runs_dir, LabRegister(lab_url), report)
    index = runs_dir / "index.sqlite"
    if index.is_file():  # what the outbox still holds went above, from the directories; what is left is retried
        report.outbox_left = LinkedIndex(index, lab=store, timeout=timeout).forwarder.flush().left
    return report


def _sync_certificates(runs_dir: Path, register: LabRegister, report: SyncReport) -> None:
    from rig.certificate.compose import history_entries
    from rig.certificate.model import Certificate

    for f in sorted(runs_dir.glob("*/certificate-*.json")):
        try:
            cert = Certificate.model_validate(load_run_json(f.parent, f.name))
        except (OSError, ValueError, ValidationError) as exc:
            report.skipped.append(f"{f}: not a certificate this version reads ({str(exc).splitlines()[0]})")
            continue
        files = {p.suffix[1:]: p for p in (f.with_suffix(s) for s in (".json", ".pdf", ".xml")) if p.is_file()}
        reg = Registration(serial=cert.item.serial, runs=[p.run_id for p in cert.procedures], issued=cert.dates.issued,
                           provisional=cert.provisional is not None, certificate=cert.model_dump(mode="json"),
                           files=files, entries=history_entries(cert) if cert.provisional is None else [])
        try:
            outcome = register.register_existing(cert.number, reg)
        except LabStoreConflict as exc:
            report.skipped.append(f"{f}: {exc}")
            continue
        if outcome == "added":
            report.certificates_added += 1
        else:
            report.certificates_present += 1

"""A rig's run index linked to the laboratory store: local first, the laboratory when it answers.

:func:`open_run_index` is what a run writes to: the plain ``runs/index.sqlite`` when no laboratory
store is configured, else a :class:`LinkedIndex`, which writes the same index and queues the run in
its outbox (:mod:`rig.engine.outbox`) for the sender thread. A write never waits for the server.
"""

from __future__ import annotations

import json
from datetime import datetime
from pathlib import Path

from rig.engine.lab_pg import LabRunStore
from rig.engine.outbox import Forwarder, Outbox, OutboxItem
from rig.engine.runstore import INDEX_WAIT_S, ResultRow, RunIndex, RunRow


def rows_of_index(index: RunIndex, run_id: str) -> tuple[RunRow, list[ResultRow]] | None:
    """A run's row and results as the index holds them (None: it holds no such run)."""
    row = index.run(run_id)
    if row is None:
        return None
    run = RunRow(**{**row, "simulated": bool(row["simulated"])})
    results = [ResultRow(name=r["name"], sensor=r["sensor"], channel=r["channel"], value=r["value"],
                         uncertainty=r["uncertainty"], unit=r["unit"], created=r["created"],
                         payload=json.loads(r["json"])) for r in index.results(run_id)]
    return run, results


class LinkedIndex(RunIndex):
    """``runs/index.sqlite`` whose every write of a run also queues it for the laboratory store."""

    def __init__(self, path: str | Path, *, lab: LabRunStore, timeout: float = INDEX_WAIT_S) -> None:
        super().__init__(path, timeout=timeout)
        self.lab = lab
        self.outbox = Outbox(path, timeout=timeout)
        self.forwarder = Forwarder(self.outbox, self.send)

    def send(self, item: OutboxItem) -> None:
        """Send one queued run to the laboratory store, as the index holds it now."""
        rows = rows_of_index(self, item.key)
        if rows is not None:  # a row the index lost (rebuilt without it) is sent by rig sync, from its directory
            self.lab.replace_run(*rows)

    def _queued(self, run_id: str) -> None:
        self.outbox.put("run", run_id)
        self.forwarder.poke()

    def replace_run(self, run: RunRow, results: list[ResultRow]) -> None:
        super().replace_run(run, results)
        self._queued(run.id)

    def add_run(self, run_id: str, *, procedure: str, sensor: str | None, rig: str, simulated: bool,
                started: datetime, directory: Path) -> None:
        super().add_run(run_id, procedure=procedure, sensor=sensor, rig=rig, simulated=simulated,
                        started=started, directory=directory)
        self._queued(run_id)

    def set_status(self, run_id: str, status: str, *, ended: datetime | None = None, message: str = "") -> None:
        super().set_status(run_id, status, ended=ended, message=message)
        self._queued(run_id)

    def add_result(self, run_id: str, row: ResultRow) -> None:
        super().add_result(run_id, row)
        self._queued(run_id)


def open_run_index(runs_dir: Path, *, timeout: float = INDEX_WAIT_S, lab_url: str | None = None) -> RunIndex:
    """The index a run of ``runs_dir`` writes: linked to the laboratory store at ``lab_url`` if given."""
    path = runs_dir / "index.sqlite"
    if lab_url is None:
        return RunIndex(path, timeout=timeout)
    return LinkedIndex(path, lab=LabRunStore(lab_url), timeout=timeout)

"""The run store as the engine and its readers see it: one interface, two places.

:class:`~rig.engine.runstore.RunIndex` keeps one rig's runs in ``runs/index.sqlite`` (the default);
:class:`~rig.engine.lab_pg.LabRunStore` keeps every rig's runs of a laboratory in PostgreSQL. A rig
pointed at a laboratory store still writes its own index first (:mod:`rig.engine.lab_link`): the
run directory is the record, the index its local cache, and the laboratory's copy follows when the
server answers.
"""

from __future__ import annotations

from datetime import datetime
from pathlib import Path
from typing import Any, Protocol

from rig.engine.runstore import IndexUnavailable, ResultRow, RunRow


class RunStore(Protocol):
    """Runs and their results, by run id; each call one transaction."""

    def check(self) -> None:
        """Raise :class:`IndexUnavailable` if the store cannot be used."""

    def add_run(self, run_id: str, *, procedure: str, sensor: str | None, rig: str, simulated: bool,
                started: datetime, directory: Path) -> None:
        """Record a new run as 'running'."""

    def set_status(self, run_id: str, status: str, *, ended: datetime | None = None, message: str = "") -> None:
        """Update a run's status."""

    def add_result(self, run_id: str, row: ResultRow) -> None:
        """Store one analysis result."""

    def replace_run(self, run: RunRow, results: list[ResultRow]) -> None:
        """Write a run's row and exactly these results."""

    def run(self, run_id: str) -> dict[str, Any] | None:
        """One run's row."""

    def runs(self, sensor: str | None = None) -> list[dict[str, Any]]:
        """All runs (of one sensor), oldest first."""

    def results(self, run_id: str) -> list[dict[str, Any]]:
        """The results of one run."""

    def scale_factors(self, sensor: str) -> list[dict[str, Any]]:
        """Every result of every run of ``sensor``, oldest run first."""


class LabStoreUnavailable(IndexUnavailable):
    """The laboratory's PostgreSQL store did not answer (the message names the server)."""

    def __init__(self, server: str, why: str) -> None:
        super().__init__(f"the laboratory store {server} cannot be reached: {why}")
        self.server = server


class LabStoreSchema(IndexUnavailable):
    """The laboratory store's schema is older (``rig db upgrade``) or newer than this code's."""


class LabStoreConflict(IndexUnavailable):
    """A row the laboratory store already holds differently (e.g. a run id of another rig)."""

"""The run index's layout version (``PRAGMA user_version``): an index as the code before versions wrote
it is migrated in place, a migration is one transaction, and an index of a later version is refused
with the file named (exit 2 on the command line) and left as it was."""

from __future__ import annotations

import re
import sqlite3
from datetime import UTC, datetime
from pathlib import Path

import pytest

from rig.cli import main
from rig.engine import runstore
from rig.engine.runstore import INDEX_VERSION, IndexTooNew, IndexUnavailable, RunIndex
from rig.history import History

# runs/index.sqlite exactly as the code before versions created it (RunIndex's and History's SCHEMA),
# with a run, its result, a certificate number and a certified result in it
UNVERSIONED_INDEX = """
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
INSERT INTO runs VALUES ('20261201T080000Z-fog_tilt_table-0083', 'fog_tilt_table', '0083', 'rig.sim.yaml', 1,
    '2026-12-01T08:00:00+00:00', '2026-12-01T08:40:00+00:00', 'completed', 'runs/20261201T080000Z-fog_tilt_table-0083',
    '');
INSERT INTO results VALUES ('20261201T080000Z-fog_tilt_table-0083', 'tilt_HJY', '0083', 'HJY', 200501.0, 41.0,
    'counts/(rad/s)', '2026-12-01T08:40:00+00:00', '{"scale_factor": 200501.0}');
INSERT INTO certificate_numbers (number, serial, issued) VALUES (7, '0083', '2026-12-01T09:00:00+00:00');
INSERT INTO calibration_history VALUES ('SXC-2026-000007', '0083', 'HJY', 'tilt', 200501.0, 82.0, 'counts/(rad/s)',
    '2026-12-01T08:00:00+00:00', '2026-12-01T08:40:00+00:00', '2026-12-01T09:00:00+00:00',
    '["20261201T080000Z-fog_tilt_table-0083"]');
"""
RUN_ID = "20261201T080000Z-fog_tilt_table-0083"


def unversioned_index(path: Path) -> Path:
    """An index file as the code before versions left it (``user_version`` 0)."""
    db = sqlite3.connect(path)
    db.executescript(UNVERSIONED_INDEX)
    db.close()
    return path


def version_of(path: Path) -> int:
    db = sqlite3.connect(path)
    try:
        return int(db.execute("PRAGMA user_version").fetchone()[0])
    finally:
        db.close()


def columns(path: Path, table: str) -> list[str]:
    db = sqlite3.connect(path)
    try:
        return [r[1] for r in db.execute(f"PRAGMA table_info({table})")]
    finally:
        db.close()


def test_an_index_without_a_version_is_migrated_in_place(tmp_path: Path) -> None:
    path = unversioned_index(tmp_path / "index.sqlite")
    assert version_of(path) == 0
    index = RunIndex(path)
    assert [r["id"] for r in index.runs()] == [RUN_ID]
    assert version_of(path) == INDEX_VERSION
    assert [r["name"] for r in index.results(RUN_ID)] == ["tilt_HJY"]
    history = History(path)
    assert [e.certificate for e in history.entries("0083")] == ["SXC-2026-000007"]
    assert history.next_number("0083", datetime(2026, 12, 2, tzinfo=UTC)) == "SXC-2026-000008"
    index.add_run("20261202T080000Z-self_noise-0083", procedure="self_noise", sensor="0083", rig="rig.sim.yaml",
                  simulated=True, started=datetime(2026, 12, 2, 8, tzinfo=UTC), directory=tmp_path / "r")
    assert len(RunIndex(path).runs("0083")) == 2


def test_a_new_index_is_written_with_the_current_version(tmp_path: Path) -> None:
    path = tmp_path / "index.sqlite"
    History(path).next_number("0083")
    assert version_of(path) == INDEX_VERSION
    assert RunIndex(path).runs() == []
    assert version_of(path) == INDEX_VERSION


def test_a_migration_step_runs_in_place_and_keeps_the_rows(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A later version's step (here a made-up version 2 adding a column) on a file from before versions."""
    path = unversioned_index(tmp_path / "index.sqlite")
    monkeypatch.setattr(runstore, "INDEX_VERSION", 2)
    monkeypatch.setattr(runstore, "MIGRATIONS", ((), ("ALTER TABLE runs ADD COLUMN note TEXT",)))
    assert [r["id"] for r in RunIndex(path).runs()] == [RUN_ID]
    assert version_of(path) == 2
    assert "note" in columns(path, "runs")


def test_a_failed_migration_leaves_the_file_as_it_was(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = unversioned_index(tmp_path / "index.sqlite")
    monkeypatch.setattr(runstore, "INDEX_VERSION", 2)
    monkeypatch.setattr(runstore, "MIGRATIONS", ((), ("ALTER TABLE runs ADD COLUMN note TEXT", "NOT SQL AT ALL")))
    with pytest.raises(IndexUnavailable, match=re.escape(str(path))):
        RunIndex(path).runs()
    assert version_of(path) == 0
    assert "note" not in columns(path, "runs")  # the first statement was rolled back with the second


def test_an_index_of_a_later_version_is_refused_and_left_alone(tmp_path: Path) -> None:
    path = unversioned_index(tmp_path / "index.sqlite")
    db = sqlite3.connect(path)
    db.execute(f"PRAGMA user_version = {INDEX_VERSION + 1}")
    db.close()
    before = path.read_bytes()
    for store in (RunIndex(path), History(path)):
        with pytest.raises(IndexTooNew, match=rf"{re.escape(str(path))} has index version {INDEX_VERSION + 1}, newer than"):
            store.check()
    with pytest.raises(IndexTooNew):
        RunIndex(path).add_run("x", procedure="p", sensor=None, rig="r", simulated=True,
                               started=datetime(2026, 12, 2, tzinfo=UTC), directory=tmp_path)
    assert path.read_bytes() == before


def test_the_command_line_refuses_a_later_index_with_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = unversioned_index(tmp_path / "index.sqlite")
    db = sqlite3.connect(path)
    db.execute(f"PRAGMA user_version = {INDEX_VERSION + 1}")
    db.close()
    assert main(["runs", "--runs-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"rig runs: error: {path} has index version {INDEX_VERSION + 1}"), err
    assert "Traceback" not in err

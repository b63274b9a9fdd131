"""One status vocabulary (rig/engine/run_state.py): ``rig runs``, ``rig show``, the run summary and the
TUI's History say the same of a run, from its directory, whatever the run index was left saying."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rig.cli import main
from rig.config import REPO_ROOT
from rig.engine.run_state import STATUSES
from rig.engine.runstore import RunIndex
from rig.run_summary import summary_lines
from rig.tui.history_view import shown_status


def _statuses(run_dir: Path, capsys) -> dict[str, str]:
    """What each view says of the run's status."""
    runs = run_dir.parent
    capsys.readouterr()
    assert main(["runs", "--runs-dir", str(runs), "--json"]) == 0
    listed = {r["id"]: r["status"] for r in json.loads(capsys.readouterr().out)}
    assert main(["show", str(run_dir), "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)["status"]
    head = summary_lines(run_dir)[0][0]
    row = RunIndex(runs / "index.sqlite").run(run_dir.name)
    assert row is not None
    return {"rig runs": listed[run_dir.name], "rig show": shown,
            "summary": head.split(": ", 1)[1].split(" (")[0], "tui": shown_status(row, None)}


def test_after_kill_9_every_view_says_interrupted(tmp_path, capsys):
    from tests.kill_runs import run_and_kill

    killed = run_and_kill(tmp_path / "runs", 30.0, speed=50.0)
    # the dead process left the index at 'running'
    assert RunIndex(tmp_path / "runs" / "index.sqlite").run(killed.run_dir.name)["status"] == "running"
    said = _statuses(killed.run_dir, capsys)
    assert set(said.values()) == {"interrupted"}, said
    capsys.readouterr()
    assert main(["runs", "--runs-dir", str(tmp_path / "runs"), "--status", "interrupted"]) == 0
    assert killed.run_dir.name in capsys.readouterr().out


@pytest.mark.skipif(Path("/dev/ttyUSB0").exists(), reason="a real IMU port exists on this machine")
def test_a_real_rig_run_that_cannot_connect_says_failed_everywhere(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(REPO_ROOT)
    rc = main(["run", "procedures/self_noise.yaml", "--sensor", "0083", "--yes", "--set", "duration=5 min",
               "--runs-dir", str(tmp_path / "runs")])
    err = capsys.readouterr().err
    assert rc == 1
    (run_dir,) = [p for p in (tmp_path / "runs").iterdir() if p.is_dir()]
    assert f"run {run_dir.name}: failed (could not connect the rig: imu" in err
    assert "unknown" not in err.split(f"run {run_dir.name}: failed", 1)[1]
    said = _statuses(run_dir, capsys)
    assert set(said.values()) == {"failed"}, said


def test_the_vocabulary():
    assert STATUSES == ("running", "completed", "failed", "aborted", "interrupted", "unsafe", "invalid")


def test_history_of_an_unknown_serial_exits_2(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(REPO_ROOT)
    assert main(["run", "procedures/self_noise.yaml", "--sim", "--sensor", "0083", "--yes",
                 "--set", "duration=1 min", "--runs-dir", str(tmp_path / "runs")]) == 0
    capsys.readouterr()
    assert main(["history", "9999", "--runs-dir", str(tmp_path / "runs")]) == 2
    err = capsys.readouterr().err
    assert "no run and no calibration of sensor '9999'" in err and "sensors there: 0083" in err
    assert main(["history", "0083", "--runs-dir", str(tmp_path / "runs")]) == 0

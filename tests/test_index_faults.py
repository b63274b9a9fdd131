"""A locked or damaged run index during and after a run: the analyses and the run go on (the run
directory is the record), the index catches up at the end of the run or with ``rig runs --repair``,
and every command on a damaged index says so in one line, exit 2."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from rig.cli import main
from rig.config import DEFAULT_SIM_RIG, REPO_ROOT
from rig.engine.events import Analysis
from rig.engine.journal import read_journal
from rig.engine.runstore import RunIndex
from tests.engine_runs import go, journal_dicts, plan_for, run

TILT = """
    procedure: tilt_twice
    requires: [imu, table]
    steps:
      - table.home
      - wait: 30 s
      - segment:
          label: tilt/HJY/pos1
          steps:
            - record: 20 s
            - repeat:
                count: 4
                as: n
                steps:
                  - segment:
                      label: "tilt/HJY/pos1/step{n:02d}"
                      steps:
                        - table.step: {direction: alternate}
                        - record: 20 s
      - analyze: {method: tilt, channel: HJY, segments: tilt/HJY/pos1}
      - record: 1 min
      # another result of the same steps, written after the lock has gone (HNX from the tilt: not a
      # second scale factor of HJY, which the certificate would refuse to pool with the first)
      - analyze: {method: accelerometer-tilt, channel: HNX, segments: tilt/HJY/pos1, name: tilt-again}
    """
FIRST = "tilt-HJY-tilt_HJY_pos1"
GARBAGE = b"this is no sqlite file\n" * 40
HOLDER = textwrap.dedent("""
    import sqlite3, sys
    db = sqlite3.connect(sys.argv[1], isolation_level=None)
    db.execute("BEGIN EXCLUSIVE")  # readers and writers of the index wait, then fail
    print("locked", flush=True)
    sys.stdin.read()  # until the test closes our stdin
""")


def _analyses(run_dir: Path) -> dict[str, Analysis]:
    return {e.result["name"]: e for e in read_journal(run_dir) if isinstance(e, Analysis) and e.result}


def _when_analysed(name: str, then):
    """A hook that calls ``then()`` once the analysis ``name`` has written its result file."""
    async def hook(engine):
        while not (engine.run_dir / "results" / f"{name}.json").exists():
            await engine.clock.sleep(5.0)
        then(engine)

    def on_engine(engine):
        import asyncio

        asyncio.get_running_loop().create_task(hook(engine))

    return on_engine


def test_a_locked_index_does_not_fail_the_analyses_and_catches_up_at_the_end(tmp_path):
    index = tmp_path / "runs" / "index.sqlite"
    RunIndex(index).runs()  # the file exists before the other process locks it
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(index)], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "locked"

        def release(engine):  # the other process lets go between the two analyses
            assert holder.stdin is not None
            holder.stdin.close()
            holder.wait(30)

        # a short bounded wait instead of the 30 s default: the test holds the lock for real
        out = run(plan_for(tmp_path, TILT), tmp_path, index_wait=0.2, on_engine=_when_analysed(FIRST, release))
    finally:
        if holder.poll() is None:
            holder.kill()
        holder.wait(10)
    assert (out.status, out.message) == ("completed", ""), out.message  # caught up: nothing to say
    events = journal_dicts(out.run_dir)
    refused = [e for e in events if e["event"] == "index"]
    assert [(e["write"], e["ok"]) for e in refused] == [("run", False), ("catch-up", True)]
    assert "is locked by another process (waited 0.2 s)" in refused[0]["message"]
    first = _analyses(out.run_dir)[FIRST]
    assert first.status == "ok" and first.result["index"].startswith("not in the run index: ")  # was: failed
    assert "index" not in _analyses(out.run_dir)["tilt-again"].result  # written when the lock had gone
    assert events[-2]["event"] == "run_end" and events[-1] == refused[-1]
    idx = RunIndex(index)
    row = idx.run(out.run_id)
    assert row is not None and row["status"] == "completed" and row["directory"] == str(out.run_dir)
    rows = {r["name"]: r for r in idx.results(out.run_id)}
    assert set(rows) == {FIRST, "tilt-again"}
    payload = json.loads((out.run_dir / "results" / f"{FIRST}.json").read_text())
    r = rows[FIRST]
    assert (r["channel"], r["value"], r["uncertainty"], r["unit"], r["sensor"]) == (
        "HJY", payload["scale_factor"], payload["uncertainty"]["expanded"], payload["unit"], "0083")
    assert json.loads(r["json"]) == payload


@pytest.fixture(scope="module")
def damaged(tmp_path_factory):
    """A run whose index was overwritten with garbage while it ran (before its analyses)."""
    tmp = tmp_path_factory.mktemp("damaged")

    async def spoil(engine):
        await engine.clock.sleep(40.0)
        (tmp / "runs" / "index.sqlite").write_bytes(GARBAGE)

    out = go(plan_for(tmp, TILT), DEFAULT_SIM_RIG, tmp, spoil)
    return out, tmp / "runs"


def test_garbage_in_the_index_mid_run_leaves_the_results_and_says_how_to_repair(damaged, capsys):
    from rig.run_summary import print_summary

    out, runs = damaged
    assert out.status == "completed"
    assert out.message == (f"the run index was not updated: {runs}/index.sqlite is damaged: file is not a database "
                           "(rig runs --repair rebuilds it from the run directories)")
    analyses = _analyses(out.run_dir)
    assert all(a.status == "ok" for a in analyses.values()), analyses  # was: FAILED file is not a database
    end = [e for e in journal_dicts(out.run_dir) if e["event"] == "index"][-1]
    assert (end["write"], end["ok"]) == ("catch-up", False) and "rig runs --repair" in end["message"]
    capsys.readouterr()
    print_summary(out.run_dir)  # the run's summary, as `rig run` ends with
    text = capsys.readouterr().err
    assert f"run {out.run_id}: completed" in text and FIRST in text and "FAILED" not in text


def _copy(damaged, tmp_path: Path) -> tuple[Path, Path]:
    out, runs = damaged
    copy = tmp_path / "runs"
    shutil.copytree(runs, copy)
    return copy, copy / out.run_dir.name


def test_every_command_on_a_damaged_index_says_so_in_one_line(damaged, tmp_path, capsys, monkeypatch):
    runs, run_dir = _copy(damaged, tmp_path)
    monkeypatch.chdir(REPO_ROOT)
    line = (f"{runs}/index.sqlite is damaged: file is not a database "
            "(rig runs --repair rebuilds it from the run directories)")
    commands = {
        "runs": ["runs", "--runs-dir", str(runs)],
        "runs --json": ["runs", "--runs-dir", str(runs), "--json"],
        "show": ["show", str(run_dir)],
        "show id": ["show", run_dir.name, "--runs-dir", str(runs), "--json"],
        "history": ["history", "0083", "--runs-dir", str(runs)],
        "certificate": ["certificate", str(run_dir)],
        "certificate --all": ["certificate", "--all", str(runs)],
        "run": ["run", "procedures/self_noise.yaml", "--sim", "--sensor", "0083", "--runs-dir", str(runs)],
        "resume": ["resume", str(run_dir)],
        "batch": ["batch", "examples/batch.yaml", "--sim", "--yes", "--runs-dir", str(runs)],
    }
    before = sorted(runs.iterdir())
    for what, argv in commands.items():
        capsys.readouterr()
        assert main(argv) == 2, what
        err = capsys.readouterr().err
        assert err == f"rig {argv[0]}: error: {line}\n", (what, err)
    assert sorted(runs.iterdir()) == before  # `rig run` refused before it made a run directory


def test_repair_rebuilds_the_index_from_the_run_directories_and_keeps_certificate_numbers(damaged, tmp_path, capsys):
    runs, run_dir = _copy(damaged, tmp_path)
    capsys.readouterr()
    assert main(["runs", "--repair", "--runs-dir", str(runs), "--json"]) == 0
    captured = capsys.readouterr()
    assert f"{runs}/index.sqlite: rebuilt the rows of 1 run(s) and 2 result(s) from the run directories" in captured.err
    (aside,) = runs.glob("index.sqlite.damaged-*")
    assert aside.read_bytes() == GARBAGE  # kept, not deleted
    (row,) = json.loads(captured.out)
    assert (row["id"], row["status"], row["directory"]) == (run_dir.name, "completed", str(run_dir))
    assert main(["show", str(run_dir), "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    payload = json.loads((run_dir / "results" / f"{FIRST}.json").read_text())
    again = json.loads((run_dir / "results" / "tilt-again.json").read_text())
    assert {(r["name"], r["value"]) for r in shown["results"]} == {
        (FIRST, payload["scale_factor"]), ("tilt-again", again["scale_factor"])}

    # a certificate, then the index is lost again: its number and certified values come back
    assert main(["certificate", str(run_dir)]) == 0
    (first,) = [Path(p) for p in capsys.readouterr().out.split() if p.endswith(".json")]
    number = json.loads(first.read_text())["number"]
    (runs / "index.sqlite").write_bytes(GARBAGE)
    assert main(["runs", "--repair", "--runs-dir", str(runs)]) == 0
    assert f"1 certificate file(s) found, numbers continue after {number}" in capsys.readouterr().err
    assert main(["history", "0083", "--runs-dir", str(runs), "--json"]) == 0
    assert [c["certificate"] for c in json.loads(capsys.readouterr().out)["calibrations"]] == [number]
    assert main(["certificate", str(run_dir), "--out", str(tmp_path / "next")]) == 0
    (second,) = (tmp_path / "next").glob("*.json")
    assert int(json.loads(second.read_text())["number"].rsplit("-", 1)[1]) == int(number.rsplit("-", 1)[1]) + 1

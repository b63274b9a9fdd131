"""Running, interrupted or ended: one test on the run directory (lock, then journal) for the TUI's
history and ``rig certificate``; the index's 'running' is only a cache of it."""

from __future__ import annotations

import json
import os
import threading
import time
from pathlib import Path

import pytest

from rig.engine.events import event_record, make_event
from rig.engine.runlock import RunLock

T0 = 1_800_000_000.0


def _run_dir(tmp_path: Path, *events: tuple[str, dict]) -> Path:
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.json").write_text(json.dumps({"run_id": "run", "sensor": "0083"}))
    lines = [json.dumps(event_record(make_event(name, T0 + i, **fields))) for i, (name, fields) in enumerate(events)]
    (run / "journal.jsonl").write_text("\n".join(lines) + "\n")
    return run


START = ("run_start", {"run_id": "run", "procedure": "p", "sensor": "0083", "rig": "sim", "simulated": True,
                       "actions": 3})
NOISE = ("action_start", {"index": 1, "kind": "record"})
END = ("run_end", {"status": "completed"})
RESUME = ("resume", {"after_index": 1, "crashed_at": T0})


@pytest.mark.parametrize(("events", "state", "status"), [
    ((START, NOISE), "interrupted", None),  # the process died: no run_end
    ((START, NOISE, END), "ended", "completed"),
    ((START, ("run_end", {"status": "failed", "message": "x"}), RESUME, NOISE), "interrupted", None),
    ((START, NOISE, RESUME, NOISE, END), "ended", "completed"),
])
def test_the_journal_says_whether_a_run_ended(tmp_path, events, state, status):
    from rig.engine.run_state import run_state

    s = run_state(_run_dir(tmp_path, *events))
    assert (s.state, s.status) == (state, status)


def test_a_run_whose_lock_is_held_is_running_whatever_its_journal_says(tmp_path):
    from rig.engine.run_state import run_state

    run = _run_dir(tmp_path, START, NOISE)
    with RunLock(run, "run"):  # flock belongs to the open file: held even by this process
        s = run_state(run)
        assert s.state == "running" and "`rig run`" in s.holder and "still running" in s.why_not_complete()
    assert run_state(run).state == "interrupted"


def test_a_torn_last_line_and_a_long_journal_are_read_from_the_end(tmp_path):
    from rig.engine.run_state import run_state

    run = _run_dir(tmp_path, START, *[NOISE] * 5000, END)
    with open(run / "journal.jsonl", "a") as fh:
        fh.write('{"ts": 1, "event": "run_st')  # the process died writing its next line
    assert run_state(run).state == "ended"


def test_tui_history_shows_the_run_directory_state(tmp_path):
    from rig.tui.app import shown_status

    ended = _run_dir(tmp_path, START, NOISE, END)
    row = {"id": "run", "status": "running", "directory": str(ended)}
    # the index missed the run's end (it was locked then): the journal's end is shown, not 'interrupted'
    assert shown_status(row, None) == "completed"
    assert shown_status(row, "run") == "running"  # the TUI's own active run
    (ended / "journal.jsonl").write_text((ended / "journal.jsonl").read_text().rsplit("\n", 2)[0] + "\n")
    assert shown_status(row, None) == "interrupted"
    gone = {"id": "old", "status": "completed", "directory": str(tmp_path / "moved-away")}
    assert shown_status(gone, None) == "completed"  # no directory to ask: the index's word


def test_the_last_marker_skips_a_huge_last_line_without_gathering_it(tmp_path):
    from rig.engine.run_state import last_marker

    run = _run_dir(tmp_path, START, NOISE, END)
    with open(run / "journal.jsonl", "ab") as fh:
        fh.write(b'{"event": "run_end", "x": "' + b"z" * (64 << 20))  # a torn 64 MB line
    t0 = time.perf_counter()
    marker = last_marker(run / "journal.jsonl")
    took = time.perf_counter() - t0
    assert marker is not None and marker["event"] == "run_end" and marker["status"] == "completed"
    assert took < 5, f"{took:.1f} s: the line was gathered block by block (quadratic)"


def test_a_fifo_for_run_lock_or_journal_is_never_opened(tmp_path):
    from rig.engine.run_state import run_state

    run = _run_dir(tmp_path, START, NOISE, END)
    os.mkfifo(run / "run.lock")
    states = []
    probe = threading.Thread(target=lambda: states.append(run_state(run)), daemon=True)
    probe.start()
    probe.join(10)
    if probe.is_alive():  # the old probe waits in open() for a writer: give it one, then fail
        os.close(os.open(run / "run.lock", os.O_WRONLY | os.O_NONBLOCK))
        pytest.fail("run_state blocked on a FIFO run.lock")
    assert states[0].state == "ended"  # nobody holds a FIFO's lock: the journal decides
    (run / "journal.jsonl").unlink()
    os.mkfifo(run / "journal.jsonl")
    assert run_state(run).state == "interrupted"  # no journal to read: no run_end

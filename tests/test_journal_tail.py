"""A journal read while it grows: each call reads only what was added, and a rewritten file from the start;
a line longer or deeper than any event is an error naming the file and line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from drivers.clock import ManualClock
from rig.engine.events import event_record, make_event
from rig.engine.journal import Journal, JournalTail, read_journal
from rig.run_input import MAX_JOURNAL_LINE
from rig.run_segments import journal_readings, load_segments


def _journal(tmp_path, clock):
    return Journal(tmp_path / "journal.jsonl", clock, fsync=False)


def test_new_events_come_once_and_a_line_being_written_waits_for_its_end(tmp_path):
    clock = ManualClock(1_700_000_000.0)
    j = _journal(tmp_path, clock)
    j.write("segment_start", label="noise/a")
    tail = JournalTail(tmp_path)
    first, restarted = tail.new_events()
    assert [e.event for e in first] == ["segment_start"] and not restarted
    assert tail.new_events() == ([], False)
    clock.advance(5.0)
    j.write("segment_end", label="noise/a")
    path = tmp_path / "journal.jsonl"
    with open(path, "ab") as fh:  # half a line: the writer is in the middle of it
        fh.write(b'{"ts": 1700000006.0, "utc": "2023-11-14T22:13:26+00:00", "event": "segm')
    events, _ = tail.new_events()
    assert [e.event for e in events] == ["segment_end"]
    with open(path, "ab") as fh:
        fh.write(b'ent_start", "label": "noise/b"}\n')
    events, _ = tail.new_events()
    assert [(e.event, e.label) for e in events] == [("segment_start", "noise/b")]
    assert [e.event for e in read_journal(path)] == ["segment_start", "segment_end", "segment_start"]


def test_a_journal_cut_and_written_again_is_read_from_the_start(tmp_path):
    clock = ManualClock(1_700_000_000.0)
    j = _journal(tmp_path, clock)
    j.write("segment_start", label="noise/a")
    clock.advance(10.0)
    j.write("segment_end", label="noise/a")
    j.close()
    assert [s.label for s in load_segments(tmp_path)] == ["noise/a"]
    path = tmp_path / "journal.jsonl"
    text = path.read_text().splitlines(keepends=True)
    path.write_text(text[0].replace("noise/a", "noise/z") + text[1].replace("noise/a", "noise/z"))
    assert [s.label for s in load_segments(tmp_path)] == ["noise/z"]  # not the stale noise/a


def test_segments_and_readings_follow_a_growing_journal(tmp_path):
    clock = ManualClock(1_700_000_000.0)
    j = _journal(tmp_path, clock)
    j.write("reading", instrument="multimeter", quantity="temperature", value=21.5, unit="degC")
    j.write("segment_start", label="noise/21C")
    assert load_segments(tmp_path) == []  # still open
    assert journal_readings(tmp_path, "multimeter") == [(1_700_000_000.0, 21.5)]
    clock.advance(60.0)
    j.write("reading", instrument="multimeter", quantity="temperature", value=21.7, unit="degC")
    j.write("segment_end", label="noise/21C")
    (seg,) = load_segments(tmp_path)
    assert (seg.label, seg.end - seg.start) == ("noise/21C", 60.0)
    assert [v for _, v in journal_readings(tmp_path, "multimeter")] == [21.5, 21.7]
    assert journal_readings(tmp_path, "temperature") == []


def _nested(depth: int) -> bytes:
    return b"[" * depth + b"]" * depth


def _journal_file(tmp_path: Path, *extra: bytes) -> Path:
    events = [make_event("run_start", 1.0, run_id="r", procedure="p", sensor="0083", rig="sim", simulated=True,
                         actions=1), make_event("run_end", 2.0, status="completed")]
    path = tmp_path / "journal.jsonl"
    path.write_bytes(b"".join(json.dumps(event_record(e)).encode() + b"\n" for e in events) + b"".join(extra))
    return path


def test_journal_lines_are_bounded_in_size_and_nesting(tmp_path):
    ok = json.dumps({"ts": 3.0, "utc": "x", "event": "note", "x": "y" * (MAX_JOURNAL_LINE - 100)}).encode()
    path = _journal_file(tmp_path, ok + b"\n", b"\xff\xfe torn\n")  # not UTF-8: skipped as a torn line
    assert [e.event for e in read_journal(path)] == ["run_start", "run_end", "note"]
    path = _journal_file(tmp_path, b'{"event": "note", "text": "' + b"y" * MAX_JOURNAL_LINE + b'"}\n')
    with pytest.raises(ValueError, match=r"journal.jsonl:3:1: a line of more than 1048576 bytes"):
        list(read_journal(path))
    with pytest.raises(ValueError, match=r"journal.jsonl:3:1: a line of more than 1048576 bytes"):
        JournalTail(path).new_events()
    path = _journal_file(tmp_path, b'{"ts": 3, "utc": "x", "event": "note", "x": ' + _nested(65) + b"}\n")
    with pytest.raises(ValueError, match=r"journal.jsonl:3:\d+: nested more than 64 levels deep"):
        list(read_journal(path))

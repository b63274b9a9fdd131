"""Whether a run is going, was interrupted or is over, decided from its directory alone.

Running: a process holds its OS lock (:func:`~rig.engine.runlock.lock_holder`). Interrupted: nobody
holds it and its journal's last run_start or resume has no run_end after it (the process died; a
crash never writes run_end, and ``rig resume`` writes a resume line before it goes on). Ended: the
last of those lines is a run_end. The index's status is not asked: it is a cache that a dead process
leaves at 'running'. The TUI's history, ``rig certificate`` and the index rebuild use this one test.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from rig.engine.runlock import lock_holder
from rig.run_input import MAX_JOURNAL_LINE, too_deep
from rig.run_statuses import ENDED, STATUSES  # noqa: F401 - the vocabulary, re-exported for the engine's readers
from rig.text_file import open_regular

#: the journal lines that open or close a run's process
_MARKERS = ("run_start", "resume", "run_end")
_BLOCK = 1 << 16


@dataclass(frozen=True)
class RunState:
    """``state`` with what names it: the lock's ``holder`` while running, the run_end's ``status``,
    ``message`` and time (``ended``, ISO 8601) once ended."""

    state: Literal["running", "interrupted", "ended"]
    holder: str | None = None
    status: str | None = None
    message: str = ""
    ended: str | None = None

    def why_not_complete(self) -> str | None:
        """A short reason when the run is not over, else None."""
        if self.state == "running":
            return f"it is still running, held by {self.holder}"
        if self.state == "interrupted":
            return "it was interrupted (its journal has no run_end: the process died); rig resume continues it"
        return None


def run_state(run_dir: Path) -> RunState:
    """The state of the run in ``run_dir`` (see the module's docstring)."""
    holder = lock_holder(run_dir)
    if holder is not None:
        return RunState("running", holder=holder)
    last = last_marker(run_dir / "journal.jsonl")
    if last is None or last.get("event") != "run_end":
        return RunState("interrupted")
    return RunState("ended", status=str(last.get("status", "")), message=str(last.get("message") or ""),
                    ended=str(last["utc"]) if "utc" in last else None)


def run_status(run_dir: Path, recorded: str | None = None) -> tuple[str, str]:
    """The run's status in :data:`STATUSES` and its reason, from its directory alone: a process that
    died leaves the index at 'running' and its journal without run_end, which is 'interrupted'.
    ``recorded``: the index's status, the word kept for a run whose directory is gone (moved away)."""
    if not run_dir.exists() and recorded in STATUSES:
        return str(recorded), f"{run_dir} is gone: the run index's word"
    if not (run_dir / "journal.jsonl").is_file():
        return "invalid", f"no journal in {run_dir}" + (f" (the run index says {recorded})" if recorded else "")
    state = run_state(run_dir)
    if state.state == "running":
        return "running", f"held by {state.holder}"
    if state.state == "interrupted":
        return "interrupted", "the process stopped without a run_end; rig resume continues it"
    if state.status not in ENDED:
        return "invalid", f"its journal ends with status {state.status!r}"
    return str(state.status), state.message


def last_marker(journal: Path) -> dict | None:
    """The record of the journal's last run_start, resume or run_end line, None if there is none.

    Read backwards a block at a time: the answer is near the end of a finished run's journal, and a
    campaign's journal has ~200,000 lines that a listing of every run must not parse. A line longer
    than any event is skipped without being kept (gathering a 200 MB line block by block would copy
    it thousands of times), and a FIFO or device is never opened (the TUI asks this of every run).
    """
    try:
        fh = open_regular(journal)
    except OSError:  # no journal (yet), or not a file: no marker
        return None
    with fh:
        pos = fh.seek(0, 2)
        rest = b""  # the start of the line that the blocks read so far end
        long_line = False  # rest belongs to a line longer than any event: its bytes are not kept
        while pos > 0:
            n = min(_BLOCK, pos)
            pos -= n
            fh.seek(pos)
            pieces = fh.read(n).split(b"\n")
            head = pieces.pop(0)  # the end of a line that began in an earlier block (or the first line)
            if pieces:  # the block ends the line that rest began
                pieces[-1] = b"" if long_line else pieces[-1] + rest
                for line in reversed(pieces):
                    if (record := _marker(line)) is not None:
                        return record
                rest, long_line = head, False
            elif not long_line:
                rest = head + rest
            if len(rest) > MAX_JOURNAL_LINE:
                rest, long_line = b"", True
    return None if long_line else _marker(rest)


def _marker(line: bytes) -> dict | None:
    if not any(m.encode() in line for m in _MARKERS):
        return None
    if too_deep(line) is not None:
        return None  # no event nests so deep (read_journal names the line)
    try:
        record = json.loads(line)
    except ValueError:  # a torn line (the process died while writing it)
        return None
    return record if isinstance(record, dict) and record.get("event") in _MARKERS else None

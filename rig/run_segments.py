"""What analysis needs from a run's journal: its segments and the temperature readings inside them."""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from analysis.io import AnalysisInputError, Segment
from rig.engine.events import Reading, SegmentEnd, SegmentStart
from rig.engine.journal import read_journal


def is_run_dir(path: str | Path) -> bool:
    """True when ``path`` is a run directory (it holds a journal)."""
    return (Path(path) / "journal.jsonl").is_file()


def _journal_key(run_dir: str | Path) -> tuple[str, int, int] | None:
    path = Path(run_dir) / "journal.jsonl"
    try:
        st = path.stat()
    except OSError:
        return None  # read_journal names the problem
    return str(path.resolve()), st.st_size, st.st_mtime_ns


#: what was last taken from each journal, by its path, size and modification time: a campaign's
#: journal has ~200,000 lines, and its temperature analysis and certificate asked for the readings
#: and segments of one run over a hundred times (two minutes of JSON parsing)
_from_journal: dict[tuple, Any] = {}


def _cached(run_dir: str | Path, what: tuple, make: Callable[[], Any]) -> Any:
    key = _journal_key(run_dir)
    if key is None:
        return make()
    full = (*key, *what)
    if full not in _from_journal:
        for old in [k for k in _from_journal if k[0] == key[0] and k[1:3] != key[1:3]]:
            del _from_journal[old]  # the journal has grown since
        _from_journal[full] = make()
    return _from_journal[full]


def load_segments(run_dir: str | Path) -> list[Segment]:
    """Closed segments of a run, from ``segment_start``/``segment_end`` journal events.

    A segment still open when the journal ends (a crash) is dropped; ``rig resume`` closes it where
    the data stopped and opens it again, so one label may give several segments.
    """
    return [s.model_copy() for s in _cached(run_dir, ("segments",), lambda: _load_segments(run_dir))]


def _load_segments(run_dir: str | Path) -> list[Segment]:
    open_: dict[str, float] = {}
    out: list[Segment] = []
    for ev in read_journal(run_dir):
        if isinstance(ev, SegmentStart):
            open_[ev.label] = ev.ts
        elif isinstance(ev, SegmentEnd) and ev.label in open_:
            out.append(Segment(label=ev.label, start=open_.pop(ev.label), end=ev.ts))
    out.sort(key=lambda s: s.start)
    return out


def journal_readings(run_dir: str | Path, instrument: str, quantity: str = "temperature") -> list[tuple[float, float]]:
    """(ts, value) of the journal's reading lines of one instrument."""
    return list(_cached(run_dir, ("readings", instrument, quantity),
                        lambda: _journal_readings(run_dir, instrument, quantity)))


def _journal_readings(run_dir: str | Path, instrument: str, quantity: str) -> list[tuple[float, float]]:
    return [(ev.ts, ev.value) for ev in read_journal(run_dir)
            if isinstance(ev, Reading) and ev.instrument == instrument and ev.quantity == quantity
            and ev.value is not None]


def segment_temperature(
    run_dir: str | Path, label: str, start: float, end: float, note: Callable[[str], None] | None = None
) -> tuple[float, float | None]:
    """Mean and std of the multimeter inside a segment (else the controller PV, else the label's '45C')."""
    for instrument in ("multimeter", "temperature"):
        vals = [v for t, v in journal_readings(run_dir, instrument) if start <= t < end]
        if vals:
            if instrument != "multimeter" and note:
                note(f"{label}: no multimeter readings, using the temperature controller's PV")
            return float(np.mean(vals)), float(np.std(vals, ddof=1)) if len(vals) > 1 else None
    tail = label.rsplit("/", 1)[-1].upper().removesuffix("C").removesuffix("DEG")
    try:
        value = float(tail)
    except ValueError:
        raise AnalysisInputError(f"{run_dir}: segment {label}: no temperature readings and none in the label") from None
    if note:
        note(f"{label}: no temperature readings, using {value:g} °C from the label")
    return value, None


def describe_labels(labels: Sequence[str], limit: int = 12) -> str:
    """The distinct segment labels, with runs of numbered siblings folded: ``tilt/HJY/pos1/step01..16``."""
    groups: dict[str, list[str]] = {}
    order: list[str] = []
    for lab in sorted(set(labels)):
        m = re.fullmatch(r"(.*?)(\d+)", lab)
        key = m.group(1) if m else lab
        if key not in groups:
            order.append(key)
        groups.setdefault(key, []).append(lab)
    shown = []
    for key in order:
        members = groups[key]
        shown.append(members[0] if len(members) == 1 else f"{members[0]}..{members[-1][len(key):]}")
    more = f" ... ({len(shown) - limit} more)" if len(shown) > limit else ""
    return ", ".join(shown[:limit]) + more if shown else "none"


def no_segments(runs: Sequence[str | Path], patterns: Sequence[str], segments: Sequence[Segment]) -> AnalysisInputError:
    """The refusal when a run has none of the segments an analysis needs: it says what the run has."""
    wanted = " or ".join(repr(p) for p in patterns)
    where = ", ".join(str(r) for r in runs)
    return AnalysisInputError(f"no segment matches {wanted} in {where}; the run has the segments: "
                              f"{describe_labels([s.label for s in segments])} (choose with --segment)")

"""What analysis needs from a run's journal: its segments and the temperature readings inside them."""

from __future__ import annotations

import re
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from analysis.io import AnalysisInputError, Segment
from rig.config import DEFAULT_RIG, load_rig
from rig.engine.events import Reading, Resume, RunStart
from rig.engine.journal import JournalTail
from rig.engine.segment_windows import SegmentWindows
from rig.kinds.registry import temperature_readers
from rig.run_dir import RunDir


def is_run_dir(path: str | Path) -> bool:
    """True when ``path`` is a run directory (it holds a journal)."""
    return RunDir(path).is_run()


class _Digest:
    """What analysis takes from one journal, kept up to date as the journal grows (see JournalTail)."""

    def __init__(self, path: Path) -> None:
        self.tail = JournalTail(path, wanted=("segment_start", "segment_end", "segment_cut", "reading", "run_start",
                                              "resume"))
        self._clear()

    def _clear(self) -> None:
        self.windows = SegmentWindows()
        self.starts: list[float] = []  # when the process (and with it the IMU on a simulated rig) started
        self.readings: dict[tuple[str, str], list[tuple[float, float]]] = {}

    def update(self) -> _Digest:
        events, restarted = self.tail.new_events()
        if restarted:
            self._clear()
        for ev in events:
            self.windows.feed(ev)
            if isinstance(ev, Reading) and ev.value is not None and ev.instrument is not None:
                self.readings.setdefault((ev.instrument, ev.quantity), []).append((ev.ts, ev.value))
            elif isinstance(ev, RunStart | Resume):
                self.starts.append(ev.ts)
        return self


_digests: dict[str, _Digest] = {}
_DIGESTS_MAX = 16
_digest_lock = threading.Lock()


def _digest(run_dir: str | Path) -> _Digest:
    path = RunDir(run_dir).journal_file
    key = str(path.resolve())
    with _digest_lock:
        d = _digests.get(key)
        if d is None:
            if len(_digests) >= _DIGESTS_MAX:
                _digests.pop(next(iter(_digests)))
            d = _digests[key] = _Digest(path)
        return d.update()


def load_segments(run_dir: str | Path | RunDir) -> list[Segment]:
    """Closed segments of a run, from ``segment_start``/``segment_end`` journal events.

    A segment still open when the journal ends (a crash) is dropped; ``rig resume`` closes it where
    the data stopped and opens it again, so one label may give several segments (a position: each
    window holds whole steps), and it drops the windows of steps it runs again (``segment_cut``), so
    a step's label gives one window (:mod:`rig.engine.segment_windows`).
    """
    if isinstance(run_dir, RunDir):  # a run read whole: its events, read once
        return run_dir.segments()
    return sorted((s.model_copy() for s in _digest(run_dir).windows.closed), key=lambda s: s.start)


def power_on_before(run_dir: str | Path, t: float) -> float | None:
    """When the run's process last started (or resumed) before clock time ``t``: the earliest the IMU
    can have been powered on for the data there, as far as the run knows (None without a journal start)."""
    earlier = [s for s in _digest(run_dir).starts if s <= t]
    return max(earlier) if earlier else None


def journal_readings(run_dir: str | Path | RunDir, instrument: str,
                     quantity: str = "temperature") -> list[tuple[float, float]]:
    """(ts, value) of the journal's reading lines of one instrument."""
    if isinstance(run_dir, RunDir):
        return run_dir.readings(instrument, quantity)
    return list(_digest(run_dir).readings.get((instrument, quantity), []))


def temperature_instruments(run_dir: str | Path | RunDir, role: str) -> list[str]:
    """The names the run's own rig file gives its instruments that read a temperature in ``role``
    (``thermometer``: a reference probe; ``controller``: a controller's own): a lab's rig file names them
    as it likes, and the journal's readings go by those names. A directory without its rig file (made by
    another program) is read with the lab's default rig file, as for the calibration context."""
    run = run_dir if isinstance(run_dir, RunDir) else RunDir(run_dir)
    return temperature_readers(run.rig() if run.rig_file.is_file() else load_rig(DEFAULT_RIG), role)


def segment_temperature(
    run_dir: str | Path | RunDir, label: str, start: float, end: float, note: Callable[[str], None] | None = None
) -> tuple[float, float | None]:
    """Mean and std of the reference thermometers inside a segment (else the temperature controllers'
    PV, else the label's '45C')."""
    for role in ("thermometer", "controller"):
        vals = [v for name in temperature_instruments(run_dir, role)
                for t, v in journal_readings(run_dir, name) if start <= t < end]
        if vals:
            if role != "thermometer" and note:
                note(f"{label}: no reference thermometer readings, using the temperature controller's PV")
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

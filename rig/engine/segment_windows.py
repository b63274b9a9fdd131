"""The segment windows a journal's events make, read in order: the one pairing of its readers.

``segment_start`` opens a label's window (a second start of an open label moves its start: a journal
of an earlier version reopened a segment so), ``segment_end`` closes it, and ``segment_cut`` (written
by ``rig resume``) takes back the end of a window whose data never reached the disk: the window of
that label and start now ends at ``until``, or, when ``until`` is at or before its start, is gone
(open or closed), because the steps in it are run again. The analysis' segments
(:mod:`rig.run_segments`) and the resume point (:mod:`rig.engine.resume_point`) read them here.
"""

from __future__ import annotations

from analysis.io import Segment
from rig.engine.events import JournalEvent, SegmentCut, SegmentEnd, SegmentStart


class SegmentWindows:
    """Open and closed windows so far; :meth:`feed` each event in journal order."""

    def __init__(self) -> None:
        self.open: dict[str, float] = {}  # label -> start
        self.closed: list[Segment] = []

    def feed(self, ev: JournalEvent) -> None:
        if isinstance(ev, SegmentStart):
            self.open[ev.label] = ev.ts
        elif isinstance(ev, SegmentEnd) and ev.label in self.open:
            self.closed.append(Segment(label=ev.label, start=self.open.pop(ev.label), end=ev.ts))
        elif isinstance(ev, SegmentCut):
            self._cut(ev)

    def _cut(self, ev: SegmentCut) -> None:
        if self.open.get(ev.label) == ev.start:
            start = self.open.pop(ev.label)
            if ev.until > start:
                self.closed.append(Segment(label=ev.label, start=start, end=ev.until))
            return
        for i, s in enumerate(self.closed):
            if s.label == ev.label and s.start == ev.start:
                if ev.until > s.start:
                    self.closed[i] = s.model_copy(update={"end": min(s.end, ev.until)})
                else:
                    del self.closed[i]
                return

"""Where a resumed run goes on: at the first step whose data did not all reach the disk.

A process that dies has journalled steps whose samples it had not yet written: the journal is
written line by line, the archive a chunk (or, with a tail file, a batch) at a time. Going on after
the last completed action would leave those steps with a gap, or without the data after their
movement; so the resume compares each action the dead process completed with the end of what the
archive holds (after :func:`rig.engine.repair.repair_archive`, the shortest channel's end) and
goes on from the first action that needs data (a ``record``, or anything inside a segment) and
ended after it. A step is a leaf ``segment`` block (one holding no other segment): it is run again
from its start, never from its middle, since its movement and the quiet time after it are measured
together.

The journal's windows from the restart on are void (``segment_cut``): windows that start there are
dropped, and the enclosing ones (a position holding the steps) end there and are opened again after
the rig is restored, so the restore's movements lie outside every window. Before the step it runs
again, the resumed run records inside the reopened windows the quiet time the plan had before it
(the record just before it: the previous step's dwell, or the position's lead-in), so that the first
step redone has its flat before it like every other step.

A run never goes back before a prompt the operator answered: the set-up has changed since. Steps
whose data did not reach the disk before such a prompt are dropped and named as missing.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from rig.engine.events import ActionEnd, ActionStart, JournalEvent, Resume, RunStart
from rig.engine.segment_windows import SegmentWindows
from rig.procedure.plan import Action, Plan, SegmentArgs

#: how far an action may end after the archive's end and still count as on disk: a sample at 100 Hz
#: (the journal's times and the data's meet on the same clock, to a fraction of a sample)
DATA_TOLERANCE_S = 0.01


@dataclass(frozen=True)
class WindowCut:
    """A window of the journal that reaches past the restart: it ends at ``until`` (dropped when it
    starts there or later); ``open``: it was still open at the crash."""

    label: str
    start: float
    until: float
    open: bool

    @property
    def dropped(self) -> bool:
        return self.until <= self.start


@dataclass(frozen=True)
class ResumePoint:
    """What ``rig resume`` does: the first action it runs, and what the journal says of the crash."""

    restart: Action
    completed: int  # the last action the journal records as done
    crashed_at: float  # the dead process's last journal line
    data_end: dict[str, float]  # where each channel of the archive ends
    void_from: float  # the journal's windows end here (the restart's start, or the end of the data)
    cuts: list[WindowCut] = field(default_factory=list)
    reopen: list[str] = field(default_factory=list)  # segments the engine opens again before the restart
    lead_in: float = 0.0  # seconds recorded at rest inside them first
    redone: list[str] = field(default_factory=list)  # steps whose windows were dropped and are run again
    missing: list[str] = field(default_factory=list)  # steps whose windows were dropped for good
    missing_reason: str | None = None

    @property
    def after(self) -> int:
        """The engine's ``start_after``: every action up to this index is done."""
        return self.restart.index - 1

    @property
    def reopened(self) -> list[str]:
        """Segments open at the crash that the resumed run continues (its journal's ``reopened_segments``)."""
        going_on = {*self.reopen, *([self.restart.label] if self.restart.label else [])}
        return [c.label for c in self.cuts if c.open and not c.dropped and c.label in going_on]


def needs_data(a: Action) -> bool:
    """Does the action's time need the IMU's data on disk (a recording, or a step inside a segment)?"""
    return a.kind == "record" or bool(a.segments)


def resume_point(plan: Plan, events: Sequence[JournalEvent], data_end: Mapping[str, float], *,
                 records: bool) -> ResumePoint | None:
    """Where to go on after the crash the journal ``events`` end with; None when every action is done.

    ``data_end``: each channel's end in the archive (empty when it holds none); ``records``: the dead
    process recorded the IMU (without, nothing needs data and the journal alone counts).
    """
    completed = max((e.index for e in events if isinstance(e, ActionEnd)), default=0)
    following = plan.next_after(completed)
    if following is None:
        return None
    crashed_at = max((e.ts for e in events), default=0.0)
    # the dead process's actions: those after its start (the last run_start or resume)
    since = max((i for i, e in enumerate(events) if isinstance(e, RunStart | Resume)), default=0)
    started = {e.index: e.ts for e in events[since:] if isinstance(e, ActionStart)}
    ended = {e.index: e.ts for e in events[since:] if isinstance(e, ActionEnd)}
    windows = SegmentWindows()
    for e in events:
        windows.feed(e)
    data = min(data_end.values()) if data_end else (-math.inf if records else math.inf)
    # the journal's windows hold data until here at most; nothing the dead process opened before it began
    alive = max(min(data, crashed_at), events[since].ts if events else 0.0)
    by_index = {a.index: a for a in plan.actions}

    lost = next((by_index[i] for i in sorted(ended)
                 if i in by_index and needs_data(by_index[i]) and ended[i] > data + DATA_TOLERANCE_S), None)
    restart = lost or following
    # a recording cut short is good data up to the end of the data; anything else is void from its start
    void = alive if restart.kind == "record" else min(alive, started.get(restart.index, math.inf))
    step = _step_start(plan, restart)
    if step is not None:
        restart, void = step, min(alive, started.get(step.index, alive))

    missing: list[str] = []
    reason = None
    answered = max((a.index for a in plan.actions if a.kind == "prompt" and a.index <= completed), default=0)
    if restart.index <= answered:
        prompt_at = started.get(answered, -math.inf)
        missing = [s.label for s in windows.closed if s.start >= void and s.start < prompt_at]
        missing += [label for label, start in windows.open.items() if void <= start < prompt_at]
        reason = (f"their data did not reach the disk before the prompt of step {answered} was answered, and "
                  "the set-up has changed since")
        nxt = plan.next_after(answered)
        assert nxt is not None  # the prompt is done and some action is not
        restart = nxt

    cuts = [WindowCut(s.label, s.start, void, open=False) for s in windows.closed if s.end > void]
    cuts += [WindowCut(label, start, void, open=True) for label, start in windows.open.items()]
    reopen = list(restart.segments)
    # the windows dropped are run again: steps, and positions begun after the restart (not the
    # positions the run goes on in, which reopen)
    redone = [c.label for c in cuts if c.dropped and c.label not in missing and c.label not in reopen]
    lead_in = _lead_in(plan, restart) if reopen and restart.kind != "record" else 0.0
    return ResumePoint(restart=restart, completed=completed, crashed_at=crashed_at, data_end=dict(data_end),
                       void_from=void, cuts=cuts, reopen=reopen, lead_in=lead_in, redone=redone,
                       missing=missing, missing_reason=reason if missing else None)


def _label(a: Action) -> str | None:
    return a.args.label if isinstance(a.args, SegmentArgs) else None


def _step_start(plan: Plan, a: Action) -> Action | None:
    """The ``segment_start`` of the step (a segment block holding no other segment) ``a`` lies in, or None."""
    if not a.segments:
        return None
    label, outer = a.segments[-1], a.segments[:-1]
    actions = plan.actions
    at = actions.index(a)
    start = next((j for j in range(at - 1, -1, -1) if actions[j].kind == "segment_start"
                  and _label(actions[j]) == label and actions[j].segments == outer), None)
    if start is None:
        return None
    for b in actions[start + 1:]:
        if b.kind == "segment_end" and _label(b) == label and b.segments == outer:
            return actions[start]
        if b.kind == "segment_start" or b.label:
            return None  # it holds segments: a position, not a step
    return None


def _lead_in(plan: Plan, restart: Action) -> float:
    """The quiet time the plan records before ``restart`` inside its segments (0 when it records none)."""
    for a in reversed([b for b in plan.actions if b.index < restart.index]):
        if a.kind in ("segment_start", "segment_end"):
            continue
        inside = a.segments[: len(restart.segments)] == restart.segments
        return a.duration if a.kind == "record" and inside else 0.0
    return 0.0

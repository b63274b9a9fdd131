"""The one progress display on a terminal, and the two things that feed it.

:class:`ProgressDisplay` is the display: a live bar (rich) redrawn on a terminal, plain lines on
anything else (a log, CI, ``make``). Everything that shows progress goes through it:

- :class:`ProgressPrinter`, a :class:`~rig.engine.observer.RunObserver` of a run (``rig run``,
  ``rig resume``, ``rig batch``): step, percentage and ETA of the plan's machine time. The percentage
  counts the plan's expected machine time (waits for the operator move it not at all, and a resumed
  run continues where it stopped); operator time is shown apart. Without a terminal (a log, ``make``)
  a line is written at the first report, when a new tenth of the plan is reached, when the status
  changes (running, paused), at each prompt, at a step that starts a new procedure (another file
  than the step before) or a new segment group (its outermost segment) — unless the line just written
  is the prompt that set the group up (it names the position already) — and after ``heartbeat``
  seconds of wall time without a line: a log follows the person reading it, not the simulated
  clock, which passes a 31 h campaign in two minutes. The engine reports often (every simulated 10 s on uncapped virtual
  time, i.e. hundreds of times a real second), so a report that prints nothing does only a few
  comparisons.
- :class:`FractionProgress`, the fraction-done callback of a long computation (``rig analyze allan``,
  ``psd``): percentage and ETA from the process's own run time, after 2 s, at most once a second.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TextIO

from rig.engine.events import JournalEvent, Prompt, RunEnd
from rig.procedure.plan import Action, SegmentArgs
from rig.units import format_duration

if TYPE_CHECKING:
    from rich.progress import Progress as RichProgress
    from rich.progress import TaskID

    from rig.engine.run_progress import Progress


class ProgressDisplay:
    """A live bar on a terminal (``live``, default: ``stream`` is a terminal), else plain lines."""

    def __init__(self, stream: TextIO | None = None, *, live: bool | None = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.live = self.stream.isatty() if live is None else live
        self._bar: RichProgress | None = None
        self._task: TaskID | None = None

    def update(self, fraction: float, description: str, eta: str, extra: str = "") -> None:
        """Redraw the live bar (``fraction`` 0..1)."""
        if self._bar is None:
            self._start()
        assert self._bar is not None and self._task is not None
        self._bar.update(self._task, completed=min(1.0, max(0.0, fraction)) * 1000.0, description=description,
                         eta=eta, extra=extra)

    def line(self, text: str) -> None:
        """Write one line (below a live bar, which goes on being redrawn)."""
        if self._bar is not None:
            self._bar.console.print(text, markup=False, highlight=False)
            return
        self.stream.write(text + "\n")
        self.stream.flush()

    def _start(self) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, TaskProgressColumn, TextColumn
        from rich.progress import Progress as RichProgress

        console: Any = Console(file=self.stream)
        self._bar = RichProgress(TextColumn("{task.description}"), BarColumn(), TaskProgressColumn(),
                                 TextColumn("ETA {task.fields[eta]}{task.fields[extra]}"),
                                 console=console, transient=False)
        self._task = self._bar.add_task("", total=1000.0, eta="", extra="")
        self._bar.start()

    @property
    def drawing(self) -> bool:
        """True while the live bar is shown."""
        return self._bar is not None

    def done(self) -> None:
        """End the live bar (it is drawn again at the next ``update``); nothing to do for lines."""
        if self._bar is not None:
            self._bar.stop()
            self._bar, self._task = None, None


def _state(p: Progress) -> str:
    if p.action.kind == "prompt":
        return "waiting for the operator"
    return p.status


def progress_line(p: Progress) -> str:
    """One line: step, percentage of machine time, ETA, operator time, the step."""
    line = (f"[{p.index:>4}/{p.total}] {p.fraction * 100:5.1f}%  ETA {format_duration(p.eta)}"
            f"  elapsed {format_duration(p.elapsed)}")
    if p.operator >= 1.0:
        line += f" (operator {format_duration(p.operator)})"
    line += f"  {p.action.kind}: {p.action.description}"
    state = _state(p)
    return line if state == "running" else f"{line}  ({state})"


def _procedure(action: Action) -> str:
    """The procedure file a step comes from (its ``source`` is ``file:line:column``)."""
    return action.source.rsplit(":", 2)[0]


def _group(action: Action) -> str | None:
    """The segment group a step belongs to: its outermost open segment, or the segment it opens."""
    if action.segments:
        return action.segments[0]
    if isinstance(action.args, SegmentArgs) and action.kind == "segment_start":
        return action.args.label
    return action.label


_PROMPT_REACH = 5  # steps after a prompt within which a new segment group is the one it set up


class ProgressPrinter:
    """A run's progress on the display: a live bar on a terminal, else plain lines (see the module's
    docstring for when). A run observer: subscribe it (``start_run(observers=[printer])``).

    ``now`` is the wall clock of the plain lines' heartbeat: a person reading a log waits in real
    time, and a simulated run's clock can pass a minute in a millisecond.
    """

    def __init__(self, stream: TextIO | None = None, *, heartbeat: float = 60.0, live: bool | None = None,
                 now: Callable[[], float] = time.monotonic) -> None:
        self.display = ProgressDisplay(stream, live=live)
        self.heartbeat = heartbeat
        self._now = now
        self._index = -1
        self._decile = -1
        self._status = ""
        self._procedure: str | None = None
        self._group: str | None = None
        self._last_line_at: float | None = None  # wall-clock seconds of the last line written
        self._prompt_line: int | None = None  # the step of the last line if a prompt's, until a group starts

    @property
    def tty(self) -> bool:
        """True when the live bar is used."""
        return self.display.live

    def on_event(self, event: JournalEvent) -> None:
        # the prompt is asked on this terminal: stop redrawing over it; the run's end ends the bar
        if isinstance(event, Prompt | RunEnd):
            self.display.done()

    def on_progress(self, p: Progress) -> None:
        if self.tty:
            self._live(p)
        elif self._due(p):
            self._last_line_at = self._now()
            self._prompt_line = p.index if p.action.kind == "prompt" else None
            self.display.line(progress_line(p))

    def _due(self, p: Progress) -> bool:
        """Whether this report gets a line: the first, a new tenth, a new status, a prompt, a step that
        starts a new procedure or segment group (not one the prompt just printed set up), or a heartbeat
        minute of wall time without a line."""
        due = self._last_line_at is None
        decile = int(p.fraction * 10)
        if decile != self._decile or p.status != self._status:
            self._decile, self._status, due = decile, p.status, True
        if p.index != self._index:  # the engine reports each step's start first
            self._index = p.index
            procedure, group = _procedure(p.action), _group(p.action)
            if procedure != self._procedure:
                self._procedure, due = procedure, True
            if group is not None and group != self._group:
                # the prompt's line, just written a few steps before, stands for the group the
                # operator set up (it names the position)
                set_up = self._prompt_line is not None and p.index - self._prompt_line <= _PROMPT_REACH
                self._group, due = group, due or not set_up
                self._prompt_line = None
            due = due or p.action.kind == "prompt"  # where the run waited for the operator
        if not due and self._last_line_at is not None:
            due = self._now() - self._last_line_at >= self.heartbeat
        return due

    def _live(self, p: Progress) -> None:
        if p.action.kind == "prompt":
            self.display.done()
            self.display.line(progress_line(p))
            return
        extra = f" operator {format_duration(p.operator)}" if p.operator >= 1.0 else ""
        state = "" if p.status == "running" else f" ({p.status})"
        self.display.update(p.fraction, f"[{p.index}/{p.total}] {p.action.kind}{state}", format_duration(p.eta),
                            extra)

    def done(self) -> None:
        """End the live bar (nothing to do for plain lines)."""
        self.display.done()


class FractionProgress:
    """Fraction-done reports of a computation (``progress(f)``, 0..1) on the display, with an ETA
    from its run time: nothing in the first 2 s, then at most once a second."""

    def __init__(self, what: str, stream: TextIO | None = None, *, live: bool | None = None,
                 now: Any = time.monotonic) -> None:
        self.what = what
        self.display = ProgressDisplay(stream, live=live)
        self._now = now  # real time: an analysis of recorded data runs on no rig clock
        self.t0 = now()
        self.last = 0.0

    def __call__(self, fraction: float) -> None:
        now = self._now()
        elapsed = now - self.t0
        if elapsed < 2.0 or now - self.last < 1.0 or fraction <= 0:
            return
        self.last = now
        eta = elapsed * (1.0 - min(fraction, 1.0)) / fraction
        if self.display.live:
            self.display.update(fraction, self.what, format_duration(eta))
        else:
            self.display.line(f"{self.what}: {100 * min(fraction, 1.0):5.1f} % done, ETA {format_duration(eta)}")

    def done(self) -> None:
        """End the live bar."""
        self.display.done()

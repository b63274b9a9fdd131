"""The Run tab: the run's status and progress, its steps, its log (wrapped, never cut) and the
Pause / Continue / Abort buttons (the app acts on them)."""

from __future__ import annotations

from rich.text import Text
from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.widgets import Button, DataTable, ProgressBar, RichLog, Static

from rig.engine.events import JournalEvent
from rig.procedure import Plan
from rig.tui.journal_text import SHOWN, describe
from rig.tui.redraw import ChangedOnly


class RunTab(Vertical):
    """What the run does now; fed by the app from the engine's events and progress."""

    DEFAULT_CSS = """
    RunTab { height: 1fr; }
    RunTab #run-status { height: auto; }
    RunTab #rig-summary { height: auto; color: $text-muted; }
    RunTab #run-main { height: 1fr; }
    RunTab #steps { width: 30; height: 1fr; overflow-x: hidden; }
    RunTab #journal { width: 1fr; height: 1fr; overflow-x: hidden; margin-left: 1; }
    RunTab #run-buttons { height: 3; }
    RunTab #run-buttons Button { margin: 0 1 0 0; min-width: 12; }
    """

    def __init__(self, *, id: str | None = None) -> None:  # noqa: A002 - Textual's name
        super().__init__(id=id)
        self._redraw = ChangedOnly(self)

    def compose(self) -> ComposeResult:
        yield Static("no run", id="run-status", markup=False)
        yield ProgressBar(total=100, show_eta=False, id="progress")
        yield Static("", id="rig-summary", markup=False)
        with Horizontal(id="run-main"):
            yield DataTable(id="steps", cursor_type="row")
            # min_width 1: a line is wrapped to the log's own width (the default, 78 columns, is wider
            # than the log at 80x24 and cut its lines)
            yield RichLog(id="journal", wrap=True, min_width=1, max_lines=2000, markup=False)
        with Horizontal(id="run-buttons"):
            yield Button("Pause (p)", id="pause", variant="warning", disabled=True)
            yield Button("Continue (c)", id="continue", variant="primary", disabled=True)
            yield Button("Abort (a)", id="abort", variant="error", disabled=True)

    def on_mount(self) -> None:
        """The steps' columns."""
        self.query_one("#steps", DataTable).add_columns("#", "step")

    def begin(self, plan: Plan) -> None:
        """A new run of ``plan``: its steps, an empty log."""
        steps = self.query_one("#steps", DataTable)
        steps.clear()
        for a in plan.actions:
            steps.add_row(str(a.index), (a.description or a.kind)[:60], key=str(a.index))
        self.query_one("#journal", RichLog).clear()
        self._redraw.put("progress", 0)

    def at_step(self, index: int) -> None:
        """The step the run is at."""
        steps = self.query_one("#steps", DataTable)
        if 0 < index <= steps.row_count:
            steps.move_cursor(row=index - 1)

    def write_event(self, ev: JournalEvent) -> None:
        """One journal event in the log, if it is one the log shows."""
        if isinstance(ev, SHOWN):
            self.query_one("#journal", RichLog).write(describe(ev))

    def show(self, status: Text, progress: float | None, summary: str) -> None:
        """The status lines, the progress (percent, None: unchanged) and the one-line rig summary."""
        self._redraw.put("run-status", status)
        if progress is not None:
            self._redraw.put("progress", progress)
        self._redraw.put("rig-summary", summary)

    def set_buttons(self, active: bool, paused: bool) -> None:
        """Pause while running, Continue while paused, Abort while active."""
        self.query_one("#pause", Button).disabled = not active or paused
        self.query_one("#continue", Button).disabled = not active or not paused
        self.query_one("#abort", Button).disabled = not active

    def focus_steps(self) -> None:
        """The steps take the keys."""
        self.query_one("#steps", DataTable).focus()

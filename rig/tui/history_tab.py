"""The History tab: the runs of the run index, newest first, and the highlighted one's detail (its
results, certificates and noise figures, scrolled when they are more than the screen holds);
Resume and Certificate act on it (the app does both)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rich.text import Text
from textual import on
from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.widgets import Button, DataTable, Static

from rig.tui.history_view import detail_lines
from rig.tui.run_files_view import RunsView, shown_status

STATUS_STYLE = {"completed": "green", "aborted": "yellow", "failed": "red", "unsafe": "bold red",
                "interrupted": "bold yellow"}


class HistoryTab(Vertical):
    """The list and the detail; :meth:`poll` picks up runs started by another process."""

    DEFAULT_CSS = """
    HistoryTab { height: 1fr; }
    HistoryTab #runs { height: 1fr; min-height: 4; }
    HistoryTab #run-detail-box { height: 1fr; min-height: 4; }
    HistoryTab #run-detail { height: auto; }
    HistoryTab #history-buttons { height: 3; }
    HistoryTab #history-buttons Button { margin: 0 1 0 0; }
    """

    def __init__(self, runs_dir: Path, *, id: str | None = None) -> None:  # noqa: A002 - Textual's name
        super().__init__(id=id)
        self.view = RunsView(runs_dir)
        self.row: dict[str, Any] | None = None  # the run under the cursor
        self.active_id: str | None = None  # the app's own run while it is active
        self.busy = False  # a run is active: Resume and Certificate are off
        self._stamp: tuple[int, ...] | None = None

    def compose(self) -> ComposeResult:
        yield DataTable(id="runs", cursor_type="row", zebra_stripes=True)
        # a campaign has a few dozen results: the detail scrolls (Tab to it, then the arrow keys)
        with VerticalScroll(id="run-detail-box"):
            yield Static("", id="run-detail", markup=False)
        with Horizontal(id="history-buttons"):
            yield Button("Resume (r)", id="resume", disabled=True)
            yield Button("Certificate (m)", id="certificate", disabled=True)

    def on_mount(self) -> None:
        """The columns and the runs."""
        self.query_one("#runs", DataTable).add_columns("run", "status", "started")
        self.reload()

    def reload(self, select: str | None = None) -> None:
        """The runs of the index, newest first; the cursor on ``select`` or on the run it was on."""
        table = self.query_one("#runs", DataTable)
        keep = select or (self.row["id"] if self.row is not None else None)
        self._stamp = self.view.stamp()
        rows = self.view.runs()
        table.clear()
        for r in rows:
            status = shown_status(r, self.active_id)
            table.add_row(r["id"], Text(status, style=STATUS_STYLE.get(status, "")), (r["started"] or "")[:19],
                          key=r["id"])
        at = next((i for i, r in enumerate(rows) if r["id"] == keep), None)
        if at is not None:
            table.move_cursor(row=at)
        self.show_detail()

    def poll(self) -> bool:
        """Reload if the runs directory or its index changed since (a run started, ended or wrote a
        result, here or from ``rig run``); True if it did."""
        if self.view.stamp() == self._stamp:
            return False
        self.reload()
        return True

    def _row_under_cursor(self) -> dict[str, Any] | None:
        table = self.query_one("#runs", DataTable)
        if table.row_count == 0:
            return None
        try:
            key = table.coordinate_to_cell_key(table.cursor_coordinate).row_key.value
        except Exception:  # noqa: BLE001 - no row under the cursor
            return None
        return self.view.run(str(key)) if key else None

    @on(DataTable.RowHighlighted, "#runs")
    def _highlighted(self, event: DataTable.RowHighlighted) -> None:
        self.show_detail()

    def show_detail(self) -> None:
        """The highlighted run's detail (or why there is none)."""
        row = self.row = self._row_under_cursor()
        detail = self.query_one("#run-detail", Static)
        if row is None:
            empty = "" if self.view.exists() else f"no runs in {self.view.index_path} yet"
            detail.update(self.view.problem or empty)
        else:
            row["shown"] = shown_status(row, self.active_id)
            detail.update("\n".join(detail_lines(row, self.view.results(row["id"]))))
        self.set_busy(self.busy)

    def set_busy(self, busy: bool) -> None:
        """Resume an interrupted run, certify a completed one, while no run is active."""
        self.busy = busy
        row = self.row
        self.query_one("#resume", Button).disabled = busy or row is None or row.get("shown") != "interrupted"
        self.query_one("#certificate", Button).disabled = busy or row is None or row["status"] != "completed"

    def focus_runs(self) -> None:
        """The list takes the keys."""
        self.query_one("#runs", DataTable).focus()

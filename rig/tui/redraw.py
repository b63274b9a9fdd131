"""Redraw only what changed: the app samples the rig a few times a second, and an idle TUI must not
keep a core busy repainting the same text."""

from __future__ import annotations

from typing import Any

from textual.css.query import NoMatches
from textual.widget import Widget
from textual.widgets import ProgressBar, Sparkline, Static


class ChangedOnly:
    """Puts a value into a child widget of ``owner`` (by id) only when it differs from the last one."""

    def __init__(self, owner: Widget) -> None:
        self.owner = owner
        self.shown: dict[str, Any] = {}

    def put(self, widget_id: str, value: Any) -> None:
        """Show ``value`` in ``#widget_id`` (a Static's text, a Sparkline's data, a ProgressBar's percent)."""
        if self.shown.get(widget_id) == value:
            return
        try:
            w = self.owner.query_one(f"#{widget_id}")
        except NoMatches:  # the app is closing
            return
        self.shown[widget_id] = value
        if isinstance(w, Sparkline):
            w.data = value
        elif isinstance(w, ProgressBar):
            w.update(total=100, progress=value)
        elif isinstance(w, Static):
            w.update(value)

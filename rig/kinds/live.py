"""An instrument's live state as its kind keeps and shows it: the rig panel of the TUI asks each
instrument's panel for its line, instead of knowing what a table or a controller is.

A panel is fed from three sides: the run's journal events of its instrument (a reading, a command, its
safe state), a sample of the instrument (on a real rig :meth:`InstrumentPanel.poll` asks the driver;
on a simulated rig the simulator's own account is taken, so a watched run repeats to the bit), and
nothing else. It renders plain text (Rich markup allowed), so the TUI and a text summary show the same.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar


def fmt(value: Any, spec: str, unit: str = "") -> str:
    """A value as the panel shows it: ``-`` while none is known."""
    if value is None:
        return "-"
    text = f"{value:{spec}}"
    return f"{text} {unit}" if unit else text


class InstrumentPanel:
    """The live state of one instrument; each kind subclasses it with what it shows."""

    label: ClassVar[str] = "instrument"  # the panel's first column: what the instrument is

    def __init__(self, name: str) -> None:
        self.name = name
        self.values: dict[str, Any] = {}

    # ------------------------------------------------------------------ what changes it
    def on_reading(self, quantity: str, value: float) -> None:
        """A reading of the instrument was journalled."""
        self.values[quantity] = value

    def on_command(self, method: str, args: list[Any]) -> None:
        """A command was sent to the instrument (journalled with its arguments)."""

    def on_safe_state(self, action: str) -> None:
        """The instrument was brought to its safe state (``action``: the kind's, e.g. ``heater_off``)."""

    def update(self, values: Mapping[str, Any]) -> None:
        """A sample of the instrument (from :meth:`poll` or from its simulator)."""
        self.values.update(values)

    async def poll(self, driver: Any) -> dict[str, Any]:
        """Ask a real instrument for what the panel shows (nothing, unless the kind samples it)."""
        return {}

    # ------------------------------------------------------------------ what it shows
    def line(self) -> str:
        """The panel's line for the instrument (without its label)."""
        return ", ".join(f"{k} {v}" for k, v in self.values.items()) or "-"

    def brief(self) -> str | None:
        """What the one-line summary above the panel shows of it (None: nothing)."""
        return None

    def state(self) -> dict[str, Any]:
        """The live state as plain data (for a summary or a test)."""
        return dict(self.values)


__all__ = ["InstrumentPanel", "fmt"]

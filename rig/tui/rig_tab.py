"""The Rig tab: every instrument's state ("connected", "not connected: <reason>"), the table, the
chamber, the reference thermometer and the IMU's channels as traces, live with or without a run."""

from __future__ import annotations

from rich.text import Text
from textual.app import ComposeResult
from textual.containers import Horizontal, VerticalScroll
from textual.widgets import Sparkline, Static

from rig.tui.bridge import CHANNELS, LiveState
from rig.tui.redraw import ChangedOnly


def _fmt(v: float | None, fmt: str, unit: str) -> str:
    return "-" if v is None else f"{v:{fmt}} {unit}"


def summary_line(live: LiveState) -> str:
    """The rig in one line, for the Run tab: each instrument's brief, as its kind gives it."""
    briefs = [brief for panel in live.instruments.values() if (brief := panel.brief())]
    return " | ".join([*briefs, f"IMU {_fmt(live.frame_rate, '.0f', 'Hz')} drop {live.dropped}"])


def reading_lines(live: LiveState, instruments: dict[str, str], source: str, absent: str) -> Text:
    """The panel's text: where the values come from, each instrument's state, then the readings.

    ``instruments``: name -> kind, from the rig file; ``source``: e.g. "live from run 2026-...";
    ``absent``: the state of an instrument nobody connected (e.g. "not used by this run").
    """
    panels = live.instruments
    state = [f"  {name:<12} {(panels[name].label if name in panels else kind):<11} {live.connected.get(name, absent)}"
             for name, kind in instruments.items()] or ["  none configured"]
    return Text.assemble((source, "bold"), "\n", "\n".join([
        "instruments",
        *state,
        *(f"{panel.label:<13} {panel.line()}" for panel in panels.values()),
        f"recording     {_fmt(live.frame_rate, '.1f', 'frames/s')}  frames {live.frames}  dropped {live.dropped}",
        "channel traces (physical units, mean of each batch):",
    ]))


class RigTab(VerticalScroll):
    """The panel; the app hands it the state to show a few times a second."""

    DEFAULT_CSS = """
    RigTab { height: 1fr; }
    RigTab #rig-readings { height: auto; }
    RigTab .trace-row { height: 1; }
    RigTab .trace-label { width: 26; }
    RigTab .trace-row Sparkline { width: 1fr; }
    """

    def __init__(self, *, id: str | None = None) -> None:  # noqa: A002 - Textual's name
        super().__init__(id=id)
        self._redraw = ChangedOnly(self)

    def compose(self) -> ComposeResult:
        yield Static("", id="rig-readings", markup=False)
        for ch in CHANNELS:
            with Horizontal(classes="trace-row"):
                yield Static(ch, id=f"trace-label-{ch}", classes="trace-label", markup=False)
                yield Sparkline([], id=f"trace-{ch}")

    def show(self, live: LiveState, instruments: dict[str, str], source: tuple[str, str],
             scales: dict[str, float | None]) -> None:
        """Redraw what changed of ``live`` (``source``: where it comes from, and the state of an
        instrument it does not have)."""
        self._redraw.put("rig-readings", reading_lines(live, instruments, *source))
        for ch in CHANNELS:
            trace = list(live.traces[ch])
            unit = "rad/s" if ch.startswith("HJ") else "m/s2"
            if scales.get(ch, 0) is None:
                text = f"{ch} nc"
            elif trace:
                text = f"{ch} {trace[-1]:+.3e} {unit}"
            else:
                text = f"{ch} -"
            self._redraw.put(f"trace-label-{ch}", text)
            self._redraw.put(f"trace-{ch}", trace)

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


BUSY = {True: "BUSY", False: "IDLE", None: "-"}


def summary_line(live: LiveState) -> str:
    """The rig in one line, for the Run tab."""
    table = "-" if live.table_um is None else f"{live.table_um / 1000:.3f} mm {BUSY[live.table_busy]}"
    return (f"table {table}"
            f" | SP {_fmt(live.setpoint_c, '.1f', 'C')} PV {_fmt(live.pv_c, '.2f', 'C')}"
            f" out {_fmt(live.output_pct, '.0f', '%')} | IMU {_fmt(live.frame_rate, '.0f', 'Hz')}"
            f" drop {live.dropped}")


def kind_label(kind: str) -> str:
    """What an instrument of ``kind`` is, in the panel's words."""
    return {"imu": "IMU", "step_table": "step table", "temperature_controller": "controller",
            "thermometer": "thermometer"}.get(kind, kind)


def reading_lines(live: LiveState, instruments: dict[str, str], source: str, absent: str) -> Text:
    """The panel's text: where the values come from, each instrument's state, then the readings.

    ``instruments``: name -> kind, from the rig file; ``source``: e.g. "live from run 2026-...";
    ``absent``: the state of an instrument nobody connected (e.g. "not used by this run").
    """
    heater = {True: "running", False: "off", None: "-"}[live.heater_running]
    state = [f"  {name:<12} {kind_label(kind):<11} {live.connected.get(name, absent)}"
             for name, kind in instruments.items()] or ["  none configured"]
    return Text.assemble((source, "bold"), "\n", "\n".join([
        "instruments",
        *state,
        "step table    " + ("-" if live.table_um is None
                            else f"position {live.table_um / 1000:.3f} mm  {BUSY[live.table_busy]}"),
        f"controller    setpoint {_fmt(live.setpoint_c, '.2f', 'degC')}  PV {_fmt(live.pv_c, '.2f', 'degC')}"
        f"  output {_fmt(live.output_pct, '.1f', '%')}  heater {heater}",
        f"thermometer   {_fmt(live.multimeter_c, '.3f', 'degC')}   IMU internal {_fmt(live.imu_c, '.2f', 'degC')}",
        f"IMU           {_fmt(live.frame_rate, '.1f', 'frames/s')}  frames {live.frames}  dropped {live.dropped}",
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

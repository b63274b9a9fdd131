"""Journal events and run outcomes in the plain words of the Run tab's log and status line."""

from __future__ import annotations

from rich.text import Text

from rig.engine.events import (
    Abort,
    ActionStart,
    Analysis,
    Answer,
    Continue,
    Error,
    Interlock,
    InterlockBlind,
    InterlockClear,
    InterlockSighted,
    JournalEvent,
    LinkLost,
    LinkRestored,
    Pause,
    Prompt,
    Recording,
    Repair,
    Resume,
    RunEnd,
    SafeState,
    SegmentStart,
    Stable,
)
from rig.engine.session import RunOutcome
from rig.kinds.registry import safe_state_label
from rig.result_text import shown_results

# journal events the run log shows (the rest are counted, not shown: commands are many)
SHOWN: tuple[type[JournalEvent], ...] = (
    ActionStart, Prompt, Answer, Pause, Continue, Interlock, InterlockClear, Error, Abort, SafeState, RunEnd,
    Analysis, Stable, SegmentStart, Resume, Repair, Recording, LinkLost, LinkRestored, InterlockBlind,
    InterlockSighted)

def safe_state_text(ev: SafeState) -> tuple[str, str]:
    """A safe-state event's words and style: "confirmed" only when the read-back confirmed it."""
    what = safe_state_label(ev.action)
    if ev.confirmed is True:
        return f"safe state: {what} (confirmed)", "green"
    if ev.confirmed is False:
        return f"safe state: {what} NOT confirmed by the read-back - check the rig", "bold red"
    return f"safe state: {what} (not read back)", "yellow"


def describe(ev: JournalEvent) -> Text:
    """One journal event as a log line, in plain words; trips and failures in red."""
    t = ev.utc[11:19]
    style = ""
    match ev:
        case ActionStart():
            msg = f"step {ev.index}: {ev.description or ev.kind}"
        case Prompt():
            msg, style = f"asks: {ev.message}", "yellow"
        case Answer():
            msg = f"answered: {ev.answer}"
        case Pause():
            msg, style = f"PAUSED ({ev.reason})", "yellow"
        case Continue():
            msg = "continued"
        case Interlock():
            msg, style = f"INTERLOCK {ev.name}: {ev.message} -> {ev.reaction}", "bold red"
        case InterlockClear():
            msg, style = f"interlock {ev.name} cleared", "green"
        case LinkLost():
            msg, style = f"LINK LOST {ev.instrument}: {ev.reason}", "red"
        case LinkRestored():
            msg, style = f"link {ev.instrument} back after {ev.outage_s:.1f} s", "green"
        case InterlockBlind():
            msg, style = f"INTERLOCKS BLIND: no reading of {ev.instrument} for {', '.join(ev.interlocks)}", "bold red"
        case InterlockSighted():
            msg, style = f"reading of {ev.instrument} again, after {ev.blind_s:.1f} s without", "green"
        case Error():
            msg, style = f"ERROR: {ev.message}", "bold red"
        case Abort():
            msg, style = f"ABORTED: {ev.reason}", "bold red"
        case SafeState():
            msg, style = safe_state_text(ev)
        case RunEnd():
            msg = f"run {ev.status}" + (f": {ev.message}" if ev.message else "")
            style = "bold green" if ev.status == "completed" else "bold red"
        case Analysis():
            res = ev.result or {}
            shown = shown_results(res, str(res.get("channel") or res.get("channels") or ""))
            msg = f"analysis {ev.method}: {ev.status}" + "".join(f" - {s.text()}" for s in shown)
            if ev.status == "failed":
                msg, style = msg + f" ({ev.message})", "red"
        case Stable():
            msg = f"temperature stable at {ev.setpoint} degC"
        case SegmentStart():
            msg = f"recording {ev.label}"
        case Recording():
            msg = f"recorded {ev.frames} frames, {ev.dropped} dropped"
        case _:
            msg = ev.event
    return Text(f"{t} {msg}", style=style)


def plain_outcome(outcome: RunOutcome | None, error: str, reason: str = "") -> str:
    """How the run ended, for the status line (``reason``: the journal's abort reason)."""
    if outcome is None:
        return f"The run could not start: {error}"
    words = {"completed": "Run completed.", "aborted": "Run aborted", "failed": "Run failed",
             "unsafe": "Run ended UNSAFE - check the rig"}
    text = words.get(outcome.status, f"Run {outcome.status}")
    if outcome.message:
        text += f": {outcome.message}"
    elif reason and outcome.status != "completed":
        text += f": {reason}"
    elif outcome.status != "completed":
        text += "."
    return text

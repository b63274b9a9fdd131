"""The summary a run ends with on the terminal, built only from what the run directory holds.

Each analysis the journal records (in order) with its headline value, expanded uncertainty U and a
guarded-acceptance verdict against the sensor model's limits (``config/limits/<MODEL>.yaml``, as the
certificate judges it), the time the run took on the rig's clock, interlock trips, instrument link
outages and the intervals the interlocks had no temperature reading to judge, operator deviations (an
answer other than the prompt's first choice, a pause, an abort, a resume), the recorder's account of
the IMU frames (recorded, dropped, corrupted, gaps in the data), each resume with the gap it left in
every channel (read from the archive's record headers) and the steps it ran again or lost, then the
run directory and the certificate PDF where one was made. ``rig run``/``rig resume`` print it at the end; it reads
the files again rather than trusting the process's memory, so it shows what a later reader will find.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, TextIO

from rig.engine.archive_files import data_after
from rig.engine.events import (
    Abort,
    Analysis,
    Answer,
    Interlock,
    InterlockBlind,
    InterlockSighted,
    LinkLost,
    LinkRestored,
    Pause,
    Prompt,
    Recording,
    Resume,
    RunEnd,
    RunStart,
    utc_text,
)
from rig.noise_text import noise_texts, run_limits
from rig.result_text import shown_results
from rig.run_dir import RESULTS, RunDir
from rig.run_segments import describe_labels

RECORDING_FIELDS = ("frames", "dropped", "corrupted", "gaps")


@dataclass
class _Journal:
    start: float | None = None
    end: float | None = None
    procedure: str = ""
    sensor: str = ""
    simulated: bool = False
    analyses: list[Analysis] = field(default_factory=list)
    trips: list[str] = field(default_factory=list)
    outages: list[str] = field(default_factory=list)
    blind: list[str] = field(default_factory=list)
    deviations: list[str] = field(default_factory=list)
    resumes: list[Resume] = field(default_factory=list)
    #: the recorder's frame accounting, summed over the processes of the run (each writes its own)
    recording: dict[str, int] = field(default_factory=dict)


def _read(run: RunDir) -> _Journal:
    j = _Journal()
    choices: dict[str, list[str]] = {}
    down: dict[str, LinkLost] = {}  # instrument -> the outage not yet over
    blind: dict[str, InterlockBlind] = {}
    last = 0.0
    for ev in run.events():
        when = ev.utc[:19]
        last = max(last, ev.ts)
        match ev:
            case RunStart():
                j.start = j.start if j.start is not None else ev.ts
                j.procedure, j.sensor, j.simulated = ev.procedure, ev.sensor, ev.simulated
            case RunEnd():
                j.end = ev.ts
            case Analysis():
                j.analyses.append(ev)
            case Interlock():
                j.trips.append(f"{when} {ev.name}: {ev.message} (reaction {ev.reaction})")
            case LinkLost():
                down.setdefault(ev.instrument, ev)
            case LinkRestored() if ev.instrument in down:
                j.outages.append(_outage(down.pop(ev.instrument), f"back after {ev.outage_s:.1f} s"))
            case InterlockBlind():
                blind.setdefault(ev.instrument, ev)
            case InterlockSighted() if ev.instrument in blind:
                j.blind.append(_blind(blind.pop(ev.instrument), ev.blind_s, ""))
            case Prompt():
                choices[ev.message] = list(ev.choices)
            case Answer():
                offered = choices.get(ev.message, [])
                if offered and ev.answer != offered[0]:
                    j.deviations.append(f"{when} answered {ev.answer!r} (not {offered[0]!r}) to: {ev.message}")
            case Pause() | Abort():
                j.deviations.append(f"{when} {ev.event}: {ev.reason}".rstrip(": "))
            case Recording():
                for k in RECORDING_FIELDS:
                    j.recording[k] = j.recording.get(k, 0) + int(getattr(ev, k))
            case Resume():
                j.deviations.append(f"{when} resumed after the process stopped")
                j.resumes.append(ev)
    end = j.end if j.end is not None else last
    j.outages += [_outage(ev, "not back when the run ended") for ev in down.values()]
    j.blind += [_blind(ev, end - ev.since, " (until the run ended)") for ev in blind.values()]
    j.outages.sort()  # each line starts with its UTC time: in the order they began
    j.blind.sort()
    return j


def _outage(lost: LinkLost, how: str) -> str:
    return f"{lost.utc[:19]} {lost.instrument}: {lost.reason}; {how}"


def _blind(ev: InterlockBlind, seconds: float, note: str) -> str:
    return (f"{utc_text(ev.since)[:19]} {ev.instrument}: {', '.join(ev.interlocks)} had no reading for "
            f"{max(0.0, seconds):.1f} s{note}")


def _duration(seconds: float) -> str:
    s = int(round(seconds))
    d, s = divmod(s, 86400)
    h, s = divmod(s, 3600)
    m, s = divmod(s, 60)
    return (f"{d}d " if d else "") + f"{h}:{m:02d}:{s:02d}"


def _verdict(limits: Any, channel: str, value: float, expanded: float | None) -> str:
    from rig.certificate.limits import verdict

    lim = limits.scale_factor(channel) if limits is not None else None
    if lim is None:
        return "no limit"
    half = lim.nominal * lim.tolerance
    w = limits.guard_band_k * (expanded or 0.0)
    return verdict(value, lim.nominal - half, lim.nominal + half, w).upper()


def _payload(run: RunDir, res: dict[str, Any]) -> dict[str, Any] | None:
    """The content of the result file the journal names (a regular file inside ``results/``), None if
    it cannot be read."""
    try:
        data = run.result(run.inside(str(res.get("file")), folder=RESULTS))
    except (OSError, TypeError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _result_lines(run: RunDir, ev: Analysis, limits: Any) -> list[str]:
    res = ev.result or {}
    name = str(res.get("name") or ev.method)
    if ev.status != "ok":
        return [f"  {name:<34} {ev.status.upper()}: {ev.message or ev.reason or res.get('reason') or ''}"]
    if ev.method == "certificate":
        v = res.get("verdicts") or {}
        return [f"  {'certificate':<34} {res.get('number')}: {v.get('pass', 0)} PASS, {v.get('marginal', 0)} "
                f"MARGINAL, {v.get('fail', 0)} FAIL"]
    payload = _payload(run, res)
    channel = str(res.get("channels", ""))
    shown = shown_results(payload, channel) if payload is not None else shown_results(res, channel)
    noise = noise_texts(payload, limits) if payload is not None and not shown else []
    if noise:  # the fitted figures with their verdicts, as the certificate's noise and conformity tables
        return [f"  {name:<34} {text}" for text in noise]
    if not shown:
        return [f"  {name:<34} {res.get('file', '')} ({channel}; self-noise curves)"]
    out = []
    for s in shown:
        if s.expanded is None:  # one orientation without bias limits: a value, no uncertainty, no verdict
            out.append(f"  {name:<34} {s.text()}  indicative — bias not separated, no verdict")
        else:
            k = f"{s.k:.3g}" if s.k is not None else "2"
            out.append(f"  {name:<34} {s.text()} (k = {k})  {_verdict(limits, s.channel, s.value, s.expanded)}")
    return out


def _recording_line(rec: dict[str, int], resumed: int) -> str:
    """The IMU data as the recorder accounted it (its count of dropped frames is the run's), and the
    gaps between its processes, which no recorder sees (``resumed``)."""
    if not rec:
        return "  recording: no account (the run wrote none)"
    where = f" ({resumed} where the run was resumed)" if resumed else ""
    return (f"  recording: {rec['frames']} frames, {rec['dropped']} dropped, {rec['corrupted']} corrupted, "
            f"{rec['gaps'] + resumed} gap(s) in the data{where}")


def _clock(ts: float) -> str:
    """The UTC time of day of ``ts`` to the hundredth of a second."""
    return datetime.fromtimestamp(round(ts, 2), tz=UTC).strftime("%H:%M:%S.%f")[:11]


def _resume_line(run: RunDir, ev: Resume, following: Resume | None) -> tuple[str, bool]:
    """What one resume left: each channel's gap from the end of the data to where they begin again
    (the archive says), and the steps run again or lost; and whether it left a gap of its own (a
    resumed process that died before it wrote anything leaves the next resume the same gap)."""
    head = f"  {ev.utc[:19]} after the process stopped at {_clock(ev.crashed_at)}"
    if not ev.data_end:
        return f"{head}: no account of the data (a resume before they were kept)", False
    same_gap = following is not None and following.data_end == ev.data_end
    again = {cha: data_after(run.data_dir, cha, end) for cha, end in ev.data_end.items()}
    gaps = {cha: t - ev.data_end[cha] for cha, t in again.items() if t is not None}
    ends = sorted(ev.data_end.values())
    text = f"{head}: the data end at {_clock(ends[0])}" + (f"-{_clock(ends[-1])}" if ends[-1] - ends[0] >= 0.01 else "")
    if same_gap:
        text += ", and the resumed process stopped before it wrote any (the next resume's gap)"
    elif gaps:
        spans = sorted(gaps.values())
        each = f"{spans[0]:.2f} s" if spans[-1] - spans[0] < 0.01 else f"{spans[0]:.2f}-{spans[-1]:.2f} s"
        text += f", again from {_clock(min(t for t in again.values() if t is not None))}: a gap of {each} in "
        text += ", ".join(sorted(gaps)) if len(gaps) < len(again) else f"each of {', '.join(sorted(gaps))}"
    else:
        text += ", no data after them"
    text += f"; went on from step {ev.after_index + 1}"
    if ev.redone:
        text += f", running again {describe_labels(ev.redone)}"
    if ev.missing:
        text += f"; lost for good: {describe_labels(ev.missing)} ({ev.missing_reason})"
    return text, bool(gaps) and not same_gap


def summary_lines(run_dir: str | Path) -> tuple[list[str], Path | None]:
    """The summary of a run (lines for the terminal) and its certificate PDF, if one was made."""
    run = RunDir(run_dir)
    run_dir = run.path
    j = _read(run)
    limits = run_limits(run_dir)
    took = _duration(j.end - j.start) if j.start is not None and j.end is not None else "unknown (no run_end)"
    clock = "simulated clock" if j.simulated else "rig clock"
    status, reason = run.status()
    lines = [f"run {run_dir.name}: {status}" + (f" ({reason})" if reason else ""),
             f"  procedure {j.procedure}, sensor {j.sensor}, took {took} ({clock})"]
    following: list[Resume | None] = [*j.resumes[1:], None]
    resumed = [_resume_line(run, ev, following[i]) for i, ev in enumerate(j.resumes)]
    lines.append(_recording_line(j.recording, sum(1 for _, gap in resumed if gap)))
    if resumed:
        lines.append(f"resumes: {len(resumed)}")
        lines += [text for text, _ in resumed]
    lines.append(f"results ({len(j.analyses)}; U expanded with the coverage factor k shown; verdict by guarded acceptance):"
                 if j.analyses else "results: none")
    lines += [line for ev in j.analyses for line in _result_lines(run, ev, limits)]
    lines.append(f"interlock trips: {len(j.trips)}")
    lines += [f"  {t}" for t in j.trips]
    lines.append(f"link outages: {len(j.outages)}")
    lines += [f"  {o}" for o in j.outages]
    lines.append(f"interlocks without a reading: {len(j.blind)}")
    lines += [f"  {b}" for b in j.blind]
    lines.append(f"operator deviations: {len(j.deviations)}")
    lines += [f"  {d}" for d in j.deviations]
    pdf = None
    for ev in j.analyses:
        files = (ev.result or {}).get("files") or {}
        if ev.method == "certificate" and ev.status == "ok" and files.get("pdf"):
            pdf = run_dir / str(files["pdf"])
    return lines, pdf


def print_summary(run_dir: str | Path, out: TextIO | None = None, err: TextIO | None = None) -> None:
    """The summary on stderr, then the run directory (and the certificate PDF) on stdout, so that a
    script reading stdout gets the paths alone."""
    out = out or sys.stdout  # looked up at the call: tests and redirections replace sys.stdout
    err = err or sys.stderr
    try:
        lines, pdf = summary_lines(run_dir)
    except (OSError, ValueError) as exc:  # a run directory without a readable journal: paths only
        lines, pdf = [f"no summary: {exc}"], None
    print("\n".join(lines), file=err, flush=True)
    print(run_dir, file=out, flush=True)
    if pdf is not None:
        print(pdf, file=out, flush=True)

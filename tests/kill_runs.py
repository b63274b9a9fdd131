"""Kill a simulated tilt run with SIGKILL at a moment of its life, resume it, and read what it gives.

Shared by ``tests/test_resume_kills.py`` (a few moments) and ``bench/bench_resume_kills.py`` (20).
The run is ``fog_tilt_table.yaml`` as shipped (16 steps of 20 s in each of both positions) in a
subprocess capped at ``--speed``, so that the journal can be watched: the kill comes when the
journal shows an event at or after the chosen simulated moment (not after a wall-clock sleep), and
what the process did after that event until the signal landed is a fraction of a simulated second
per 10 ms of real time.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rig.config import REPO_ROOT

PROCEDURE = "procedures/fog_tilt_table.yaml"
CHANNEL = "HJY"
POSITIONS = (1, 2)
STEPS = 16


def rig_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "rig.cli", *args]


def _events(journal: Path) -> list[dict]:
    """The journal's whole lines so far (another process is writing it)."""
    try:
        data = journal.read_bytes()
    except FileNotFoundError:
        return []
    lines = data[: data.rfind(b"\n") + 1].splitlines()
    return [json.loads(line) for line in lines if line.strip()]


@dataclass
class Killed:
    """A run killed at ``offset`` simulated seconds after its start (the first action)."""

    run_dir: Path
    offset: float
    last_event: dict  # the last whole journal line when the process was dead


def run_and_kill(runs_dir: Path, offset: float, *, speed: float, axis: str = CHANNEL,
                 timeout: float = 180.0) -> Killed:
    """Start the tilt run of ``axis``, SIGKILL it when its journal reaches ``offset`` simulated seconds
    after its first action, and return the dead run."""
    runs_dir.mkdir(parents=True, exist_ok=True)
    before = set(runs_dir.iterdir())
    proc = subprocess.Popen(rig_command("run", PROCEDURE, "--sim", "--sensor", "0083", "--yes", "--speed",
                                        f"{speed:g}", "--runs-dir", str(runs_dir), "--set", f"axis={axis}"),
                            cwd=REPO_ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        end = time.monotonic() + timeout
        run_dir: Path | None = None
        t0: float | None = None
        while time.monotonic() < end:
            if proc.poll() is not None:
                raise AssertionError(f"the run ended before its kill at +{offset:.1f} s: "
                                     f"{proc.stderr.read().decode()[-2000:] if proc.stderr else ''}")
            if run_dir is None:
                new = [p for p in set(runs_dir.iterdir()) - before if p.is_dir()]
                run_dir = new[0] if new else None
            if run_dir is not None:
                events = _events(run_dir / "journal.jsonl")
                if t0 is None:
                    t0 = next((e["ts"] for e in events if e["event"] == "action_start"), None)
                if t0 is not None and events and events[-1]["ts"] >= t0 + offset:
                    break
            time.sleep(0.01)
        else:
            raise AssertionError(f"the run's journal never reached +{offset:.1f} s")
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
        if proc.stderr is not None:
            proc.stderr.close()
    assert run_dir is not None
    return Killed(run_dir, offset, _events(run_dir / "journal.jsonl")[-1])


def resume_and_kill(run_dir: Path, kind: str, *, speed: float, timeout: float = 180.0) -> None:
    """``rig resume`` of a dead run, SIGKILLed in turn when its journal shows the start of its first
    action of ``kind`` (``table.step``: the step it runs again, its lead-in recorded)."""
    proc = subprocess.Popen(rig_command("resume", str(run_dir), "--yes", "--speed", f"{speed:g}"), cwd=REPO_ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    journal = run_dir / "journal.jsonl"
    seen = len([e for e in _events(journal) if e["event"] == "resume"])
    try:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            assert proc.poll() is None, "the resume ended before its kill"
            events = _events(journal)
            at = [i for i, e in enumerate(events) if e["event"] == "resume"]
            if len(at) > seen and any(e["event"] == "action_start" and e["kind"] == kind for e in events[at[-1]:]):
                break
            time.sleep(0.01)
        else:
            raise AssertionError(f"the resume's journal never showed a {kind}")
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)


def resume(run_dir: Path, timeout: float = 300.0) -> subprocess.CompletedProcess[str]:
    """``rig resume`` of a dead run, uncapped, to its end."""
    return subprocess.run(rig_command("resume", str(run_dir), "--yes"), cwd=REPO_ROOT, capture_output=True,
                          text=True, timeout=timeout)


def clean_run(runs_dir: Path, timeout: float = 300.0) -> Path:
    """The tilt run to its end, uncapped."""
    res = subprocess.run(rig_command("run", PROCEDURE, "--sim", "--sensor", "0083", "--yes", "--runs-dir",
                                     str(runs_dir)), cwd=REPO_ROOT, capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, res.stderr[-3000:]
    return Path(res.stdout.strip().splitlines()[0])


#: the moments of the tilt run's life at which it is killed: seconds after its first action, drawn
#: once from a seeded generator over 5 s .. 840 s (the run's steps end at about 848 s of its 868 s plan)
KILL_MOMENTS = tuple(float(x) for x in np.sort(np.random.default_rng(30).uniform(5.0, 840.0, 20)).round(1))
#: the longest data loss a kill may cause, simulated seconds (the simulated adapter's burst)
MAX_LOSS_S = 10.0


@dataclass
class Resumed:
    """What a killed and resumed tilt run gave, against the clean run."""

    offset: float
    last_event: str
    restart: int  # the first action the resume ran
    redone: list[str]
    steps: dict[int, tuple[int, int]]  # position -> (steps measured, rejected)
    difference: dict[int, tuple[float, float]]  # position -> (resumed - clean, U of the resumed)
    loss: float  # the journal's last line minus the archive's end, s
    step_windows: dict[int, int]  # position -> step segments the analysis sees (one window per label)
    restore_outside: bool  # the restore's table commands come before the windows were reopened
    summary: list[str]

    def problems(self) -> list[str]:
        out = []
        for pos, (n, rejected) in self.steps.items():
            if (n, rejected) != (STEPS, 0):
                out.append(f"position {pos}: {n} steps measured and {rejected} rejected, not {STEPS}")
            if self.step_windows[pos] != STEPS:
                out.append(f"position {pos}: {self.step_windows[pos]} step windows")
            d, u = self.difference[pos]
            if abs(d) > u:
                out.append(f"position {pos}: {d:+.0f} from the clean run, beyond U = {u:.0f}")
        if self.loss > MAX_LOSS_S:
            out.append(f"a kill lost {self.loss:.2f} s of data")
        if not self.restore_outside:
            out.append("the restore moved the table inside a reopened window")
        if not any(line.startswith("resumes: 1") for line in self.summary):
            out.append("the summary does not report the resume")
        return out


def inspect(killed: Killed, clean: dict[int, dict]) -> Resumed:
    """Measure a resumed run (its results, journal and summary) against the clean run's results."""
    from rig.engine.journal import read_journal
    from rig.run_segments import load_segments
    from rig.run_summary import summary_lines

    run_dir = killed.run_dir
    results = tilt_results(run_dir)
    events = list(read_journal(run_dir))
    at = next(i for i, e in enumerate(events) if e.event == "resume")
    resume_ev = events[at]
    after = events[at:]
    reopened = next((i for i, e in enumerate(after) if e.event == "segment_start" and e.reopened), len(after))
    moves = [i for i, e in enumerate(after) if e.event == "command" and e.method in ("home", "move_absolute")
             and i < next((k for k, e2 in enumerate(after) if e2.event == "action_start"), len(after))]
    labels = [s.label for s in load_segments(run_dir)]
    return Resumed(
        offset=killed.offset, last_event=killed.last_event["event"], restart=resume_ev.after_index + 1,
        redone=list(getattr(resume_ev, "redone", [])),
        steps={p: (r["n_steps"], r["n_rejected"]) for p, r in results.items()},
        difference={p: (r["scale_factor"] - clean[p]["scale_factor"], expanded(r)) for p, r in results.items()},
        loss=resume_ev.crashed_at - _data_end_before(run_dir, resume_ev.ts),
        step_windows={p: sum(1 for lab in labels if lab.startswith(f"tilt/{CHANNEL}/pos{p}/step")) for p in POSITIONS},
        restore_outside=all(i < reopened for i in moves),
        summary=summary_lines(run_dir)[0],
    )


def _data_end_before(run_dir: Path, t: float) -> float:
    """Where the archive's channels stopped before ``t`` (the resume): the earliest channel's last
    record ending before it, read from the record headers."""
    from analysis.mseed_records import scan_file

    ends = []
    for cha in ("HJX", "HJY", "HJZ", "HNX", "HNY", "HNZ"):
        spans = [scan_file(f) for f in sorted((run_dir / "data").rglob(f"*.{cha}.D.*"))]
        end = [float(e) for r in spans for e in r.end[: r.good_prefix()] if e <= t]
        ends.append(max(end, default=float("-inf")))
    return min(ends)


def tilt_results(run_dir: Path, axis: str = CHANNEL) -> dict[int, dict]:
    """The tilt result of each position: its JSON (``n_steps``, ``n_rejected``, ``scale_factor``, U)."""
    out = {}
    for pos in POSITIONS:
        path = run_dir / "results" / f"tilt-{axis}-tilt_{axis}_pos{pos}.json"
        out[pos] = json.loads(path.read_text())
    return out


def expanded(result: dict) -> float:
    return float(result["uncertainty"]["expanded"])

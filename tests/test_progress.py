"""Progress: percentage and ETA over the plan's machine time, a line at least every 10 % or minute, resume continues."""

from __future__ import annotations

import asyncio
import io
import json

from drivers.virtual_time import run_virtual
from rig.config import DEFAULT_SIM_RIG
from rig.engine.engine import Progress
from rig.engine.observer import Callbacks
from rig.engine.operator import ScriptedOperator
from rig.engine.progress import FractionProgress, ProgressPrinter
from rig.procedure.plan import Action
from rig.sessions import resume_run
from tests.engine_runs import go, plan_for


def _progress(elapsed: float, eta: float, planned: float, index: int = 3, kind: str = "record") -> Progress:
    action = Action(index=index, kind=kind, description="record 2 h", duration=planned, source="p.yaml:1:1")
    return Progress(index, 6, action, elapsed, eta, "running", "", planned, 0.0)


def test_operator_time_does_not_count_toward_the_percentage(tmp_path):
    # before the fix: '[ 2/23] 89.4% ... ETA 0:02:39' right after the first prompt
    plan = plan_for(tmp_path, """
        procedure: ask
        requires: [imu]
        steps:
          - record: 10 min
          - prompt: {message: "turn the sensor", choices: [done]}
          - record: 10 min
        """)
    seen: list[Progress] = []

    class Slow:
        async def ask(self, message, choices):
            await asyncio.sleep(3600.0)  # the operator takes an hour
            return choices[0]

    async def hook(engine):
        engine.operator = Slow()
        engine.journal.subscribe(Callbacks(progress=seen.append))

    out = go(plan, DEFAULT_SIM_RIG, tmp_path, hook)
    assert out.status == "completed"
    after = next(p for p in seen if p.index == 3)
    assert after.operator >= 3600.0
    assert 0.45 < after.fraction < 0.55  # half the machine time is done, whatever the operator took
    assert 550.0 < after.eta < 650.0


def test_without_a_terminal_a_line_every_tenth_and_every_minute():
    # before the fix: nothing between 0.0 % and 99.7 % during a 2 h record
    out = io.StringIO()
    printer = ProgressPrinter(out, live=False)
    planned = 7200.0
    for t in range(0, 7200, 10):  # the engine reports every 10 simulated seconds
        printer.on_progress(_progress(float(t), planned - t, planned))
    lines = out.getvalue().splitlines()
    elapsed = [int(h) * 3600 + int(m) * 60 + int(s) for h, m, s in
               (line.split("elapsed ")[1].split()[0].split(":") for line in lines)]
    assert max(b - a for a, b in zip(elapsed, elapsed[1:], strict=False)) <= 60
    tenths = {int(float(line.split("]")[1].split("%")[0]) // 10) for line in lines}
    assert tenths == set(range(10))


def test_a_cheap_call_prints_nothing_between_lines():
    out = io.StringIO()
    printer = ProgressPrinter(out, live=False)
    printer.on_progress(_progress(0.0, 7200.0, 7200.0))
    n = len(out.getvalue())
    printer.on_progress(_progress(10.0, 7190.0, 7200.0))
    assert len(out.getvalue()) == n


def test_the_live_bar_stops_for_a_prompt():
    out = io.StringIO()
    printer = ProgressPrinter(out, live=True)
    printer.on_progress(_progress(0.0, 100.0, 200.0))
    assert printer.display.drawing
    printer.on_progress(_progress(100.0, 100.0, 200.0, index=4, kind="prompt"))
    assert not printer.display.drawing and "waiting for the operator" in out.getvalue()
    printer.done()


def test_resume_continues_the_count(tmp_path):
    # before the fix: 'rig resume' restarted at 0.0 %
    plan = plan_for(tmp_path, """
        procedure: two
        requires: [imu]
        steps:
          - record: 10 min
          - record: 10 min
        """)
    out = go(plan, DEFAULT_SIM_RIG, tmp_path, lambda engine: asyncio.sleep(0))
    journal = out.run_dir / "journal.jsonl"
    kept = []
    for line in journal.read_text().splitlines():  # the process 'died' after the first record
        kept.append(line)
        ev = json.loads(line)
        if ev["event"] == "action_end" and ev["index"] == 1:
            break
    journal.write_text("\n".join(kept) + "\n")
    seen: list[Progress] = []
    resumed = run_virtual(resume_run(out.run_dir, operator=ScriptedOperator(), observers=[Callbacks(progress=seen.append)],
                                     unattended=True))
    assert resumed.status == "completed"
    assert 0.45 < seen[0].fraction < 0.55 and seen[0].index == 2


def test_the_live_bar_ends_with_the_run_and_stops_for_a_prompt_event():
    from rig.engine.events import make_event

    out = io.StringIO()
    printer = ProgressPrinter(out, live=True)
    printer.on_progress(_progress(0.0, 100.0, 200.0))
    printer.on_event(make_event("prompt", 1.0, message="turn it", choices=["done"]))
    assert not printer.display.drawing  # the question is asked on this terminal, not under a redrawn bar
    printer.on_progress(_progress(10.0, 90.0, 200.0))
    assert printer.display.drawing
    printer.on_event(make_event("run_end", 2.0, status="completed"))
    assert not printer.display.drawing


def test_an_analysis_shows_its_progress_on_the_same_display():
    # the analysis CLI's fraction-done callback draws on the one display: lines without a terminal
    t = [100.0]
    out = io.StringIO()
    prog = FractionProgress("allan HJX", out, live=False, now=lambda: t[0])
    for step in range(1, 41):  # 0.25 s apart: 10 s in all
        t[0] += 0.25
        prog(step / 40)
    lines = out.getvalue().splitlines()
    assert lines and all(line.startswith("allan HJX: ") for line in lines)
    assert 7 <= len(lines) <= 9  # nothing in the first 2 s, then at most one a second
    assert lines[-1].endswith("ETA 0:00:00") and "100.0 % done" in lines[-1]
    live = io.StringIO()
    bar = FractionProgress("psd HJX", live, live=True, now=lambda: t[0])
    t[0] += 3.0
    bar(0.5)
    assert bar.display.drawing
    bar.done()
    assert not bar.display.drawing and "psd HJX" in live.getvalue()

"""Progress: percentage and ETA over the plan's machine time, a line at least every 10 % or minute, resume continues."""

from __future__ import annotations

import asyncio
import io
import json
from pathlib import Path

from drivers.virtual_time import run_virtual
from rig.config import DEFAULT_SIM_RIG
from rig.engine.engine import Progress
from rig.engine.observer import Callbacks
from rig.engine.operator import ScriptedOperator
from rig.engine.progress import FractionProgress, ProgressPrinter
from rig.procedure.plan import Action
from rig.sessions import resume_run
from tests.engine_runs import go, plan_for, run


def _progress(elapsed: float, eta: float, planned: float, index: int = 3, kind: str = "record") -> Progress:
    action = Action(index=index, kind=kind, description="record 2 h", duration=planned, source="p.yaml:1:1")
    return Progress(index, 6, action, elapsed, eta, "running", "", planned, 0.0)


def test_operator_time_does_not_count_toward_the_percentage(tmp_path):
    # counting operator time would give '[ 2/23] 89.4% ... ETA 0:02:39' right after the first prompt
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


def _elapsed_s(line: str) -> int:
    h, m, sec = line.split("elapsed ")[1].split()[0].split(":")
    return int(h) * 3600 + int(m) * 60 + int(sec)


def test_without_a_terminal_a_line_every_tenth_and_every_wall_minute():
    # a 2 h record reported every 10 simulated seconds, 2 s of wall time apart: 24 wall minutes
    out = io.StringIO()
    wall = [0.0]
    printer = ProgressPrinter(out, live=False, now=lambda: wall[0])
    planned = 7200.0
    for t in range(0, 7200, 10):
        wall[0] = t / 5.0
        printer.on_progress(_progress(float(t), planned - t, planned))
    lines = out.getvalue().splitlines()
    walls = [_elapsed_s(line) / 5.0 for line in lines]
    assert max(b - a for a, b in zip(walls, walls[1:], strict=False)) <= 60.0
    tenths = {int(float(line.split("]")[1].split("%")[0]) // 10) for line in lines}
    assert tenths == set(range(10))
    assert len(lines) <= 10 + 24  # the tenths and at most one line a wall minute


def test_a_simulated_minute_is_no_reason_for_a_line():
    # uncapped virtual time passes 2 h in a few wall seconds: the tenths only, not 120 lines
    out = io.StringIO()
    printer = ProgressPrinter(out, live=False, now=lambda: 5.0)
    for t in range(0, 7200, 10):
        printer.on_progress(_progress(float(t), 7200.0 - t, 7200.0))
    lines = out.getvalue().splitlines()
    assert [_elapsed_s(line) for line in lines] == [720 * k for k in range(10)]


def _step(index: int, source: str, segments: list[str], kind: str = "table.step", label: str | None = None) -> Action:
    args = {"duration": 10.0, "label": label} if kind == "record" else {}
    return Action.model_validate({"index": index, "kind": kind, "duration": 10.0, "source": source,
                                  "segments": segments, "description": kind, "args": args})


def test_a_line_at_each_new_procedure_segment_group_and_status():
    steps = [
        _step(1, "a.yaml:3:5", []),                                   # the first report
        _step(2, "a.yaml:4:5", []),
        _step(3, "b.yaml:2:5", []),                                   # a new procedure
        _step(4, "b.yaml:5:5", ["tilt/HJX/pos1"]),                    # a new group
        _step(5, "b.yaml:6:5", ["tilt/HJX/pos1", "tilt/HJX/pos1/step01"]),
        _step(6, "b.yaml:7:5", []),
        _step(7, "b.yaml:6:5", ["tilt/HJX/pos1", "tilt/HJX/pos1/step02"]),  # the same group again
        _step(8, "b.yaml:5:5", ["tilt/HJX/pos2"]),                    # a new group
        _step(9, "b.yaml:9:5", [], kind="record", label="noise/ambient"),  # a labelled record is one
        _step(10, "b.yaml:9:5", []),
    ]
    out = io.StringIO()
    printer = ProgressPrinter(out, live=False, now=lambda: 0.0)
    planned = 1e6  # no new tenth in these steps
    for s in steps:
        for k in range(3):  # three reports per step: only the step's start can earn a line
            printer.on_progress(Progress(s.index, 10, s, 10.0 * s.index + k, planned - s.index, "running", "",
                                         planned, 0.0))
    printer.on_progress(Progress(10, 10, steps[-1], 101.0, planned - 10, "paused", "", planned, 0.0))
    printer.on_progress(Progress(10, 10, steps[-1], 102.0, planned - 10, "paused", "", planned, 0.0))
    printer.on_progress(Progress(10, 10, steps[-1], 103.0, planned - 10, "running", "", planned, 0.0))
    lines = out.getvalue().splitlines()
    assert [int(line[1:].split("/")[0]) for line in lines] == [1, 3, 4, 8, 9, 10, 10]
    assert lines[-2].endswith("(paused)") and not lines[-1].endswith("(paused)")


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
    # 'rig resume' must not restart at 0.0 %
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


def test_a_group_set_up_by_the_prompt_just_printed_has_the_prompt_line():
    prompt = Action.model_validate({"index": 2, "kind": "prompt", "duration": 0.0, "source": "a.yaml:2:5",
                                    "segments": [], "description": "put the sensor in position 1",
                                    "args": {"message": "put the sensor in position 1", "choices": ["ready"]}})
    steps = [
        _step(1, "a.yaml:1:5", []),
        prompt,
        _step(3, "a.yaml:3:5", []),
        _step(4, "a.yaml:4:5", ["tilt/HJX/pos1"]),   # set up by the prompt two steps before: no line
        _step(5, "a.yaml:5:5", []),
        _step(6, "a.yaml:6:5", ["tilt/HJX/pos2"]),   # no prompt before it: a line
        _step(7, "a.yaml:7:5", []),
    ]
    out = io.StringIO()
    printer = ProgressPrinter(out, live=False, now=lambda: 0.0)
    planned = 1e6
    for s in steps:
        printer.on_progress(Progress(s.index, 7, s, 10.0 * s.index, planned - s.index, "running", "", planned, 0.0))
    assert [int(line[1:].split("/")[0]) for line in out.getvalue().splitlines()] == [1, 2, 6]


def _chapter(action: Action) -> tuple[str, str | None]:
    """The procedure file of a step, and its segment group: the outermost open segment, or the one it opens."""
    own = getattr(action.args, "label", None) if action.kind in ("segment_start", "record") else None
    return action.source.rsplit(":", 2)[0], action.segments[0] if action.segments else own


def test_a_short_run_without_a_terminal_prints_a_line_only_where_the_rules_say(tmp_path, write):
    # prompts, an included procedure entered and left, segment groups, a labelled record, a pause, a
    # long record; its wall clock is injected as the simulated clock (a run at --speed 1)
    write("sub.yaml", """
        procedure: sub
        requires: [imu]
        steps:
          - record: 3 min
          - segment: {label: sub/a, steps: [{record: 1 min}]}
        """)
    plan = plan_for(tmp_path, """
        procedure: main
        requires: [imu, table]
        steps:
          - prompt: {message: "mount the sensor", choices: [ready]}
          - record: {duration: 2 min, label: noise/ambient}
          - include: {file: sub.yaml}
          - segment:
              label: tilt/HJX/pos1
              steps:
                - record: 30 s
                - repeat:
                    count: 3
                    as: n
                    steps:
                      - segment: {label: "tilt/HJX/pos1/step{n:02d}", steps: [{table.step: {direction: alternate}}, {record: 20 s}]}
          - prompt: {message: "turn the sensor", choices: [ready]}
          - record: 6 min
          - record: 1 min
        """)
    out = io.StringIO()
    printer = ProgressPrinter(out, live=False, now=lambda: asyncio.get_running_loop().time())
    reports: list[tuple[Progress, bool]] = []  # each report, and whether it got a line
    written = [0]

    def seen(p: Progress) -> None:  # observers are called in order: the printer has had this report
        reports.append((p, len(out.getvalue()) > written[0]))
        written[0] = len(out.getvalue())

    async def pause_once(engine):
        await asyncio.sleep(300.0)
        engine.request_pause()
        await asyncio.sleep(120.0)
        engine.request_resume()

    def on_engine(engine):
        asyncio.get_running_loop().create_task(pause_once(engine))

    outcome = run(plan, tmp_path, observers=[printer, Callbacks(progress=seen)], on_engine=on_engine)
    assert outcome.status == "completed", outcome.message
    lines = out.getvalue().splitlines()
    assert len(lines) == sum(printed for _, printed in reports)
    assert 10 <= len(lines) <= 40, "\n".join(lines)

    procedure, group, decile, status, last_wall = None, None, -1, "", None
    last_index, prompt_line, folded = -1, None, 0
    for p, printed in reports:
        wall = p.elapsed
        file, group_now = _chapter(p.action)
        change = int(p.fraction * 10) != decile or p.status != status or last_wall is None
        if p.index != last_index:
            new_group = (group_now or group) != group
            # a group the prompt printed just before set up (a few steps on) has the prompt's line
            set_up = new_group and prompt_line is not None and p.index - prompt_line <= 5
            folded += set_up
            change = change or file != procedure or (new_group and not set_up) or p.action.kind == "prompt"
            procedure, group = file, group_now or group
            prompt_line = None if new_group else prompt_line
            last_index = p.index
        decile, status = int(p.fraction * 10), p.status
        if change:
            assert printed, f"no line at a new tenth, status, prompt, procedure or group: step {p.index} {p.action.kind}"
        elif printed:
            assert wall - last_wall >= 60.0, f"a line without a reason at step {p.index}, {wall - last_wall:.0f} s"
        else:
            assert wall - last_wall < 60.0, f"no line after a wall minute without one, at step {p.index}"
        if printed:
            last_wall = wall
            prompt_line = p.index if p.action.kind == "prompt" else None
    assert folded >= 1, "the plan has a group set up right after a prompt"
    assert sum(line.endswith("record: record 6 min") for line in lines) >= 6  # tenths and minutes
    assert any(line.endswith("(paused)") for line in lines), "\n".join(lines)
    assert sum(line.endswith("(waiting for the operator)") for line in lines) == 2
    assert {Path(_chapter(p.action)[0]).name for p, _ in reports} == {"proc.yaml", "sub.yaml"}

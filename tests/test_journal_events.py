"""Journal events as models: written strictly, read back leniently, one list of types, one observer bus."""

from __future__ import annotations

import ast
import io
import json
import shutil
from pathlib import Path

import pytest
from pydantic import TypeAdapter

from drivers.clock import ManualClock
from drivers.virtual_time import run_virtual
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG, RigConfig, load_rig_doc, load_sensors
from rig.engine.engine import Engine, Progress
from rig.engine.events import (
    EVENTS,
    Analysis,
    Event,
    Interlock,
    JournalEvent,
    JournalEventError,
    Reading,
    SegmentEnd,
    Setup,
    UnknownEvent,
    event_record,
)
from rig.engine.journal import Journal, read_journal
from rig.engine.observer import Callbacks
from rig.engine.operator import ScriptedOperator
from rig.engine.progress import ProgressPrinter
from rig.engine.session import last_completed
from rig.kinds.registry import panels
from rig.procedure import load_plan
from rig.run_segments import journal_readings, load_segments
from rig.run_summary import summary_lines
from rig.sessions import start_run
from rig.tui.bridge import RunBridge

REPO = Path(__file__).resolve().parent.parent
# journal.jsonl as the previous (dict-based) version wrote it: a short demo run on the simulated rig
# (readings thinned out), then the event types that run did not produce written with that version's
# Journal and its call sites' fields, then two lines of a "newer" version (an unknown field, an unknown
# event type), then the run's run_end
OLD_JOURNAL = REPO / "tests" / "data" / "journal-v1.jsonl"


def _journal(tmp_path: Path) -> Journal:
    return Journal(tmp_path / "journal.jsonl", ManualClock(1_700_000_000.0), fsync=False)


@pytest.mark.parametrize(("event", "fields", "complaint"), [
    ("segment_start", {"lable": "noise"}, "unknown field(s) lable"),  # misspelt
    ("segment_start", {}, "label: Field required"),
    ("reading", {"instrument": "multimeter", "quantity": "temperature", "value": "warm", "unit": "degC"}, "value"),
    ("analysis", {"method": "tilt", "status": "done"}, "status"),  # not ok / failed / skipped
    ("segmnet_start", {"label": "noise"}, "unknown journal event 'segmnet_start'"),
])
def test_an_event_that_does_not_match_its_model_is_refused_at_write_time(tmp_path, event, fields, complaint):
    j = _journal(tmp_path)
    with pytest.raises(JournalEventError, match=complaint.replace("(", r"\(").replace(")", r"\)")):
        j.write(event, **fields)
    j.close()
    assert (tmp_path / "journal.jsonl").read_text() == ""  # nothing half-written


def test_a_written_event_reads_back_as_its_model(tmp_path):
    j = _journal(tmp_path)
    written = j.write("interlock", name="over_temperature", message="58.2 degC", reaction="abort")
    j.write("segment_end", label="noise", ts=1_700_000_005.5)
    j.close()
    back = list(read_journal(tmp_path))
    assert back[0] == written and isinstance(back[0], Interlock) and back[0].name == "over_temperature"
    assert isinstance(back[1], SegmentEnd) and back[1].ts == 1_700_000_005.5 and back[1].closed_by is None
    # the line holds what was given, no defaults: as short as the previous version's
    assert "closed_by" not in json.loads((tmp_path / "journal.jsonl").read_text().splitlines()[1])


def _written_event_names() -> list[tuple[str, str]]:
    """(file:line, name) of every ``<journal>.write("name", ...)`` call in the code base."""
    found = []
    for root in ("rig", "bench", "tests", "drivers", "analysis"):
        for path in sorted((REPO / root).rglob("*.py")):
            if path.resolve() == Path(__file__).resolve():
                continue  # this file writes wrong names on purpose
            tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
            for node in ast.walk(tree):
                if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                        and node.func.attr == "write" and node.args):
                    continue
                receiver = ast.unparse(node.func.value)
                first = node.args[0]
                if not (receiver.split(".")[-1] in ("journal", "j") or receiver.startswith("Journal(")):
                    continue
                where = f"{path.relative_to(REPO)}:{node.lineno}"
                assert isinstance(first, ast.Constant) and isinstance(first.value, str), \
                    f"{where}: the event name must be a literal, so that this test can check it"
                found.append((where, first.value))
    return found


def test_every_event_written_anywhere_is_in_the_one_list():
    written = _written_event_names()
    unknown = [(where, name) for where, name in written if name not in EVENTS]
    assert not unknown, f"journal events not in rig.engine.events.EVENTS: {unknown}"
    assert len(written) >= 50  # the scan does find the engine's, the session's and the tests' writes
    names = {n for _, n in written}
    assert {"run_start", "segment_start", "interlock", "analysis", "run_end"} <= names
    # and every type in the list is written somewhere (no dead event types)
    assert set(EVENTS) - names == set()


#: event types added after tests/data/journal-v1.jsonl was written: the index's refusals, link outages,
#: interlocks without a reading (tests/test_index_faults.py and tests/test_link_journal.py write them)
NEWER_THAN_V1 = {"index", "link_lost", "link_restored", "interlock_blind", "interlock_sighted", "segment_cut"}


def test_a_journal_of_the_previous_version_still_reads(tmp_path):
    lines = OLD_JOURNAL.read_text().splitlines()
    events = list(read_journal(OLD_JOURNAL))
    assert len(events) == len(lines)
    known = [e for e in events if not isinstance(e, UnknownEvent)]
    # every type of the list has an old line here, but those added since, which no old journal has
    assert {e.event for e in known} == set(EVENTS) - NEWER_THAN_V1
    for e in known:
        assert type(e) is EVENTS[e.event]
    newer = [e for e in events if isinstance(e, UnknownEvent) or e.extra]
    assert [(e.event, e.extra) for e in newer] == [("segment_end", {"operator_note": "a field of a newer version"}),
                                                   ("chamber_door", {"open": True})]
    assert isinstance(events[-3], SegmentEnd) and events[-3].label == "noise/35C"  # its known fields are used
    # unknown fields and types are kept: written back, a line is what it was
    assert [json.loads(line) for line in lines] == [event_record(e) for e in events]
    union = TypeAdapter(Event)  # the discriminated union of the same list reads the same models
    assert [union.validate_python(json.loads(line)) for line, e in zip(lines, events, strict=True)
            if not isinstance(e, UnknownEvent)] == known
    setup = next(e for e in events if isinstance(e, Setup))
    assert setup.simulated and setup.axis == "HJY" and setup.position == 1

    # and the readers work on it: segments, resume point, readings, the summary
    run = tmp_path / "run"
    run.mkdir()
    shutil.copyfile(OLD_JOURNAL, run / "journal.jsonl")
    labels = [s.label for s in load_segments(run)]
    assert "tilt/HJY/pos1/step01" in labels and labels.count("noise/35C") == 2  # closed by the resume, reopened
    done, last_ts, open_ = last_completed(run)
    assert done == 45 and open_ == [] and last_ts == events[-1].ts
    assert journal_readings(run, "multimeter") and all(isinstance(v, float) for _, v in journal_readings(run, "multimeter"))
    lines_out, _ = summary_lines(run)
    assert lines_out[0].startswith("run run: completed") and "interlock trips: 1" in lines_out
    assert any("disagreement" in line for line in lines_out)


def test_a_line_that_is_json_but_not_an_event_names_file_and_line(tmp_path):
    p = tmp_path / "journal.jsonl"
    p.write_text('{"ts": 1.0, "utc": "x", "event": "segment_start", "label": "a"}\n'
                 '{"ts": 2.0, "utc": "x", "event": "segment_end"}\n')
    with pytest.raises(JournalEventError, match=r"journal.jsonl:2:1: 'segment_end' event: label"):
        list(read_journal(p))


PROCEDURE = """
procedure: observed
requires: [imu, table, temperature]
steps:
  - table.home
  - temperature.set: {setpoint: 25 degC}
  - prompt: {message: "mount it", choices: [done, abort]}
  - record: {duration: 2 min, label: noise/a}
  - temperature.off
"""


class _Recording:
    """Adds a record of what an observer received."""

    def __init__(self) -> None:
        self.got_events: list[JournalEvent] = []
        self.got_progress: list[Progress] = []


class _Printer(ProgressPrinter, _Recording):
    def __init__(self, stream: io.StringIO) -> None:
        ProgressPrinter.__init__(self, stream, live=False)
        _Recording.__init__(self)

    def on_event(self, event: JournalEvent) -> None:
        self.got_events.append(event)
        super().on_event(event)

    def on_progress(self, p: Progress) -> None:
        self.got_progress.append(p)
        super().on_progress(p)


class _Bridge(RunBridge, _Recording):
    def __init__(self, posted: list[JournalEvent], rig: RigConfig) -> None:
        RunBridge.__init__(self, post=lambda fn, *a: fn(*a), on_event=posted.append,
                           on_outcome=lambda *a: None, show_prompt=lambda *a: None, instruments=panels(rig))
        _Recording.__init__(self)

    def know_engine(self, engine: Engine) -> None:
        self.engine = engine  # as the TUI's start does, without its live-panel monitor

    def on_event(self, ev: JournalEvent) -> None:
        self.got_events.append(ev)
        super().on_event(ev)

    def on_progress(self, p: Progress) -> None:
        self.got_progress.append(p)
        super().on_progress(p)


def test_the_tui_the_progress_printer_and_the_journal_receive_the_same_events(tmp_path, write):
    cfg, doc = load_rig_doc(DEFAULT_SIM_RIG)
    plan = load_plan(write("proc.yaml", PROCEDURE), cfg, rig_doc=doc, sensor=load_sensors(DEFAULT_SENSORS).get("0083"))
    out = io.StringIO()
    printer, posted = _Printer(out), []
    bridge = _Bridge(posted, cfg)
    seen = Callbacks()
    outcome = run_virtual(start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS, sensor_serial="0083",
                                    runs_dir=tmp_path / "runs", operator=ScriptedOperator(), unattended=True,
                                    observers=[printer, bridge, seen], on_engine=bridge.know_engine))
    assert outcome.status == "completed", outcome.message
    journal = list(read_journal(outcome.run_dir))
    kinds = [e.event for e in journal]
    assert kinds[0] == "run_start" and kinds[-1] == "run_end" and {"prompt", "answer", "segment_start"} <= set(kinds)
    # every line of the journal reached both displays, in the journal's order, as the same models
    assert printer.got_events == journal
    assert bridge.got_events == journal
    # the TUI takes readings into its live panel and posts the rest to the app
    assert posted == [e for e in journal if not isinstance(e, Reading)]
    panel = bridge.live.instruments
    assert "temperature" not in panel["multimeter"].values and panel["temperature"].values["pv_c"] is not None
    # progress: the same reports to both, the printer drew them, the TUI keeps the latest
    assert printer.got_progress and printer.got_progress == bridge.got_progress
    assert bridge.progress is printer.got_progress[-1]
    assert "record: " in out.getvalue() and "(waiting for the operator)" in out.getvalue()


def test_a_broken_observer_does_not_stop_the_journal(tmp_path):
    seen: list[JournalEvent] = []
    j = _journal(tmp_path)
    j.subscribe(Callbacks(event=lambda ev: 1 / 0))
    j.subscribe(Callbacks(event=seen.append))
    rec = j.write("pause", reason="test")
    j.write("continue")
    j.close()
    assert [e.event for e in seen] == ["pause", "continue"] and seen[0] is rec
    assert [e.event for e in read_journal(tmp_path)] == ["pause", "continue"]
    with pytest.raises(TypeError, match="not a RunObserver"):
        j.subscribe(seen.append)  # type: ignore[arg-type]  # a bare function is not an observer


def test_an_analysis_event_keeps_its_free_form_result(tmp_path):
    import numpy as np

    j = _journal(tmp_path)
    j.write("analysis", method="tilt", status="ok", result={"scale_factor": np.float64(412000.5), "n": np.int64(3)})
    j.close()
    (ev,) = read_journal(tmp_path)
    assert isinstance(ev, Analysis) and ev.result == {"scale_factor": 412000.5, "n": 3}

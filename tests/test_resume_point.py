"""Where ``rig resume`` goes on, decided from a real journal cut at a crash and the archive's end.

One clean short tilt run (two positions, a prompt between them, no analysis between them) gives the
journal; each case keeps its lines up to the crash and says where the archive ends, as a killed
process leaves them.
"""

from __future__ import annotations

import pytest

from rig.engine.events import JournalEvent
from rig.engine.journal import read_journal
from rig.engine.resume_point import ResumePoint, resume_point
from rig.engine.segment_windows import SegmentWindows
from tests.engine_runs import plan_for, run

PROCEDURE = """
procedure: tilt_short
requires: [imu, table]
steps:
  - for_each:
      var: position
      values: [1, 2]
      type: int
      steps:
        - prompt: {message: "position {position}", choices: [ready, abort],
                   mount: {setup: tilt_lever, axis: HJY, position: "{position}"}}
        - table.home
        - wait: 30 s
        - segment:
            label: "tilt/HJY/pos{position}"
            steps:
              - record: 20 s
              - repeat:
                  count: 4
                  as: n
                  steps:
                    - segment:
                        label: "tilt/HJY/pos{position}/step{n:02d}"
                        steps:
                          - table.step: {direction: alternate}
                          - record: 20 s
"""
CHANNELS = ("HJX", "HJY", "HJZ", "HNX", "HNY", "HNZ")


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("clean")
    plan = plan_for(tmp, PROCEDURE)
    out = run(plan, tmp)
    assert out.status == "completed", out.message
    return plan, list(read_journal(out.run_dir))


def _window(events: list[JournalEvent], label: str) -> tuple[float, float]:
    w = SegmentWindows()
    for e in events:
        w.feed(e)
    (s,) = [s for s in w.closed if s.label == label]
    return s.start, s.end


def _crash(events: list[JournalEvent], at: float) -> list[JournalEvent]:
    """The journal a process killed at ``at`` leaves: its lines up to then."""
    kept = []
    for e in events:
        if e.ts > at:
            break
        kept.append(e)
    return kept


def _point(clean, crash_at: float, data_end: float | None, records: bool = True) -> ResumePoint:
    plan, events = clean
    ends = {} if data_end is None else dict.fromkeys(CHANNELS, data_end)
    point = resume_point(plan, _crash(events, crash_at), ends, records=records)
    assert point is not None
    return point


def _step_start(plan, label: str) -> int:
    return next(a.index for a in plan.actions if a.kind == "segment_start" and a.args.label == label)


def test_a_step_whose_data_did_not_reach_the_disk_is_run_again_from_its_start(clean):
    plan, events = clean
    s2, e2 = _window(events, "tilt/HJY/pos1/step02")
    s3, _ = _window(events, "tilt/HJY/pos1/step03")
    pos_start, _ = _window(events, "tilt/HJY/pos1")
    p = _point(clean, crash_at=s3 + 15.0, data_end=e2 - 4.0)  # step02's last 4 s never written

    assert p.restart.index == _step_start(plan, "tilt/HJY/pos1/step02") and p.after == p.restart.index - 1
    assert p.void_from == s2 and p.completed > p.restart.index
    cuts = {(c.label, c.start): (c.until, c.open) for c in p.cuts}
    assert cuts == {("tilt/HJY/pos1", pos_start): (s2, True),  # ends where step02 began, opens again
                    ("tilt/HJY/pos1/step02", s2): (s2, False),  # completed, dropped: run again
                    ("tilt/HJY/pos1/step03", s3): (s2, True)}  # open at the crash, dropped
    assert p.redone == ["tilt/HJY/pos1/step02", "tilt/HJY/pos1/step03"] and p.missing == []
    assert p.reopen == ["tilt/HJY/pos1"] and p.reopened == ["tilt/HJY/pos1"]
    assert p.lead_in == 20.0  # step01's dwell: step02's flat before its movement


def test_a_step_cut_short_by_the_crash_is_run_again_whole_though_its_data_are_on_disk(clean):
    plan, events = clean
    s3, _ = _window(events, "tilt/HJY/pos1/step03")
    _, e2 = _window(events, "tilt/HJY/pos1/step02")
    p = _point(clean, crash_at=s3 + 15.0, data_end=s3 + 15.0)
    assert p.restart.index == _step_start(plan, "tilt/HJY/pos1/step03") and p.void_from == s3
    assert not [c for c in p.cuts if c.label == "tilt/HJY/pos1/step02"]  # whole on disk, kept
    assert p.redone == ["tilt/HJY/pos1/step03"] and p.lead_in == 20.0


def test_the_first_step_gets_the_positions_lead_in_as_its_flat(clean):
    plan, events = clean
    s1, e1 = _window(events, "tilt/HJY/pos1/step01")
    p = _point(clean, crash_at=e1 + 10.0, data_end=s1 + 2.0)
    assert p.restart.index == _step_start(plan, "tilt/HJY/pos1/step01") and p.lead_in == 20.0


def test_a_lead_in_cut_short_keeps_what_is_on_disk_and_records_it_again(clean):
    plan, events = clean
    pos_start, _ = _window(events, "tilt/HJY/pos1")
    p = _point(clean, crash_at=pos_start + 15.0, data_end=pos_start + 8.0)
    assert p.restart.kind == "record" and p.restart.segments == ["tilt/HJY/pos1"]
    assert p.void_from == pos_start + 8.0 and p.lead_in == 0.0  # the record is its own quiet time
    assert [(c.label, c.until, c.dropped) for c in p.cuts] == [("tilt/HJY/pos1", pos_start + 8.0, False)]


def test_outside_every_segment_it_goes_on_after_the_last_completed_action(clean):
    plan, events = clean
    home = next(e for e in events if e.event == "action_end" and e.kind == "table.home")
    p = _point(clean, crash_at=home.ts + 10.0, data_end=home.ts + 10.0)  # in the 30 s wait
    assert p.restart.kind == "wait" and p.restart.index == home.index + 1
    assert p.cuts == [] and p.reopen == [] and p.lead_in == 0.0 and p.redone == []


def test_it_never_goes_back_before_an_answered_prompt_and_names_the_steps_lost(clean):
    """The operator turned the sensor when the second prompt was answered: position 1's last step,
    whose data never reached the disk, cannot be run again; it is dropped and named."""
    plan, events = clean
    s4, e4 = _window(events, "tilt/HJY/pos1/step04")
    pos2_start, _ = _window(events, "tilt/HJY/pos2")
    prompts = [a.index for a in plan.actions if a.kind == "prompt"]
    p = _point(clean, crash_at=pos2_start + 5.0, data_end=e4 - 3.0)
    assert p.restart.index == prompts[1] + 1  # the home after the second prompt
    assert p.missing == ["tilt/HJY/pos1/step04"] and "prompt of step" in p.missing_reason
    assert p.redone == ["tilt/HJY/pos2"]  # position 2's window, begun after the prompt, is run again
    assert {c.label: c.until for c in p.cuts}["tilt/HJY/pos1"] == s4


def test_without_the_imu_the_journal_alone_decides(clean):
    plan, events = clean
    s3, _ = _window(events, "tilt/HJY/pos1/step03")
    p = _point(clean, crash_at=s3 + 15.0, data_end=None, records=False)
    assert p.restart.index == _step_start(plan, "tilt/HJY/pos1/step03") and p.void_from == s3


def test_nothing_recorded_at_all_runs_every_recorded_step_again(clean):
    plan, events = clean
    s2, _ = _window(events, "tilt/HJY/pos1/step02")
    p = _point(clean, crash_at=s2 + 5.0, data_end=None, records=True)
    pos_lead_in = next(a for a in plan.actions if a.kind == "record" and a.segments == ["tilt/HJY/pos1"])
    assert p.restart.index == pos_lead_in.index  # the first action that needs data

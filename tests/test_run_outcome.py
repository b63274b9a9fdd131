"""How a run ended, and why: the reason on the terminal, in the index and in the exit status."""

from __future__ import annotations

import asyncio

from rig.cli import main
from rig.cli_run import exit_code
from rig.config import DEFAULT_SIM_RIG
from rig.engine.journal import read_journal
from rig.engine.runstore import RunIndex
from tests.engine_runs import go, plan_for

PROMPT_LAST = """
    procedure: ask
    requires: [imu]
    steps:
      - record: 1 min
      - prompt: {message: "take the sensor off", choices: [done, abort]}
    """


def _stall_after(seconds: float):
    async def stall(engine):
        await engine.clock.sleep(seconds)
        engine.conn.sim.sims["imu"].faults.stall = True

    return stall


def test_an_interlock_abort_gives_its_reason_in_outcome_index_and_exit_status(tmp_path):
    plan = plan_for(tmp_path, """
        procedure: quiet
        requires: [imu]
        steps:
          - record: 1 h
        """)
    out = go(plan, DEFAULT_SIM_RIG, tmp_path, _stall_after(120.0))
    assert out.status == "aborted" and out.aborted_by == "interlock"
    assert out.message.startswith("interlock imu_stall: no IMU frame for ")
    row = RunIndex(tmp_path / "runs" / "index.sqlite").run(out.run_id)
    assert row is not None and row["status"] == "aborted" and row["message"] == out.message  # was empty
    assert exit_code(out) == 3  # was 130, as for Ctrl-C
    abort = next(e for e in read_journal(out.run_dir) if e.event == "abort")
    assert abort.by == "interlock"


def test_an_abort_trip_while_the_operator_is_asked_ends_the_run(tmp_path):
    # before: the trip was journalled, the prompt (the last step) was answered an hour later, 'completed'
    plan = plan_for(tmp_path, PROMPT_LAST)

    class Slow:
        async def ask(self, message, choices):
            await asyncio.sleep(3600.0)
            return choices[0]

    async def hook(engine):
        engine.operator = Slow()
        await _stall_after(120.0)(engine)

    out = go(plan, DEFAULT_SIM_RIG, tmp_path, hook)
    assert out.status == "aborted" and out.aborted_by == "interlock"
    events = list(read_journal(out.run_dir))
    assert not any(e.event == "answer" for e in events)
    assert events[-1].event == "run_end" and events[-1].ts - events[0].ts < 600.0


def test_an_abort_requested_during_the_last_step_is_not_a_completed_run(tmp_path):
    plan = plan_for(tmp_path, PROMPT_LAST)
    engines = []

    class Tripping:
        async def ask(self, message, choices):
            # the abort lands while the step is under way, and the answer comes too
            engines[0].request_abort("interlock imu_stall: test", by="interlock")
            return choices[0]

    async def hook(engine):
        engines.append(engine)
        engine.operator = Tripping()

    out = go(plan, DEFAULT_SIM_RIG, tmp_path, hook)
    assert out.status == "aborted" and out.message == "interlock imu_stall: test"


def test_an_operator_abort_prints_its_reason_and_exits_130(tmp_path, capsys, monkeypatch, repo):
    monkeypatch.chdir(repo)
    answers = tmp_path / "answers.yaml"
    answers.write_text("- abort\n- ready\n")  # the second prompt never comes
    rc = main(["run", "procedures/fog_tilt_table.yaml", "--sim", "--sensor", "0083", "--answers", str(answers),
               "--runs-dir", str(tmp_path / "runs")])
    err = capsys.readouterr().err
    assert rc == 130
    assert "aborted: operator answered 'abort'" in err  # was 'run aborted' alone


def test_a_rig_that_cannot_be_connected_keeps_its_reason_in_the_index(tmp_path, monkeypatch):
    # before: the reason was written, then overwritten with '' when the run closed
    async def refuse(*args, **kwargs):
        raise OSError("connection refused")

    monkeypatch.setattr("rig.engine.session.open_rig", refuse)
    plan = plan_for(tmp_path, "procedure: q\nrequires: [imu]\nsteps:\n  - record: 1 min\n")
    out = go(plan, DEFAULT_SIM_RIG, tmp_path, lambda engine: asyncio.sleep(0))
    assert out.status == "failed" and exit_code(out) == 1
    row = RunIndex(tmp_path / "runs" / "index.sqlite").run(out.run_id)
    assert row is not None and row["message"] == "could not connect the rig: connection refused"

"""Teardown reads the safe state back; a heater it cannot confirm off makes the run 'unsafe' (exit 4) and is retried."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest

from drivers.base import InstrumentLinkLost
from drivers.clock import VirtualClock
from rig.cli_run import EXIT, _report
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG, load_rig
from rig.engine import safe_state, session
from rig.engine.engine import Engine
from rig.engine.engine_state import EngineState
from rig.engine.instruments import RigConnection
from rig.engine.journal import Journal, read_journal
from rig.engine.operator import ScriptedOperator
from rig.engine.runstore import RunIndex
from rig.engine.safe_state import SafeStates
from rig.kinds.base import SafeStateSpec
from rig.kinds.temperature_controller import HEATER_UNKNOWN
from rig.procedure.plan import Plan

T0 = 1_765_000_000.0


class Controller:
    """A controller whose heater-off works, is ignored, or whose link is gone; output lags one read."""

    def __init__(self, mode: str, fail_first: int = 0) -> None:
        self.mode, self.fail_first = mode, fail_first
        self.running, self.output = True, 40.0
        self.heater_off_calls = 0

    def _link(self) -> None:
        if self.mode == "lost" or self.heater_off_calls <= self.fail_first:
            raise InstrumentLinkLost("temperature", "socket://x", "cannot connect after 6 tries")

    async def heater_off(self) -> None:
        self.heater_off_calls += 1
        self._link()
        if self.mode != "ignores":
            self.running = False

    async def is_running(self) -> bool:
        self._link()
        return self.running

    async def read_output(self) -> float:
        self._link()
        value = self.output
        self.output = 0.0 if not self.running else self.output  # the controller's next cycle
        return value

    async def read_process_value(self) -> float:
        self._link()
        return 21.0

    async def close(self) -> None:
        pass


class Table:
    def __init__(self) -> None:
        self.busy_reads = 2  # still decelerating for two reads after the stop

    async def stop(self) -> None:
        pass

    async def is_busy(self) -> bool:
        self.busy_reads -= 1
        return self.busy_reads >= 0

    async def close(self) -> None:
        pass


def make_engine(tmp_path: Path, ctl: Controller, clock: VirtualClock) -> Engine:
    conn = RigConnection(drivers={"temperature": ctl, "table": Table()},
                         kinds={"temperature": "temperature_controller", "table": "step_table"})
    plan = Plan(procedure="t", source="t.yaml", rig="sim", actions=[])
    return Engine(plan=plan, rig=load_rig(DEFAULT_SIM_RIG), conn=conn, clock=clock, run_dir=tmp_path,
                  journal=Journal(tmp_path / "journal.jsonl", clock), operator=ScriptedOperator())


async def test_a_confirmed_safe_state_completes(tmp_path):
    clock, ctl = VirtualClock(start=T0), Controller("works")
    engine = make_engine(tmp_path, ctl, clock)
    assert await engine.run() == "completed"
    safe = [e for e in read_journal(tmp_path) if e.event == "safe_state"]
    assert [(e.instrument, e.confirmed) for e in safe] == [("temperature", True), ("table", True)]


@pytest.mark.parametrize("mode", ["lost", "ignores"])
async def test_an_unconfirmed_heater_makes_the_run_unsafe_and_is_retried_until_the_run_lets_go(tmp_path, mode):
    clock, ctl = VirtualClock(start=T0), Controller(mode)
    engine = make_engine(tmp_path, ctl, clock)

    async def go() -> tuple[str, str, int]:
        status = await engine.run()
        at_end = ctl.heater_off_calls
        final = await engine.finish_retrying(60.0)  # what the session gives it before closing the links
        retried = ctl.heater_off_calls - at_end
        for _ in range(50):
            await asyncio.sleep(0)
        assert ctl.heater_off_calls == at_end + retried  # no retry after the run let go
        return status, final, retried

    status, final, retried = await go()
    assert status == final == "unsafe"
    assert engine.error.startswith(HEATER_UNKNOWN) and "procedure itself ended completed" in engine.error
    assert retried >= 3
    errors = [e.message for e in read_journal(tmp_path) if e.event == "error"]
    assert any("retry 3" in m for m in errors)
    if mode == "ignores":
        assert any("read back running" in m for m in errors)


async def test_a_retry_that_gets_through_gives_the_run_its_status_back(tmp_path):
    clock, ctl = VirtualClock(start=T0), Controller("works", fail_first=2)
    engine = make_engine(tmp_path, ctl, clock)

    async def go() -> tuple[str, str]:
        status = await engine.run()
        return status, await engine.finish_retrying(60.0)

    assert await go() == ("unsafe", "completed")  # unknown when the procedure ended, then confirmed
    late = [e for e in read_journal(tmp_path) if e.event == "safe_state" and getattr(e, "retry", None)]
    assert late and late[0].confirmed is True and late[0].retry == 2
    assert not ctl.running and engine.error == ""


async def test_unsafe_run_exits_4_and_says_so_on_the_terminal_and_in_the_index(tmp_path, monkeypatch, capsys):
    ctl = Controller("lost")

    async def fake_open_rig(*a, **kw) -> RigConnection:
        return RigConnection(drivers={"temperature": ctl}, kinds={"temperature": "temperature_controller"},
                             urls={"temperature": "socket://x"})

    monkeypatch.setattr(session, "open_rig", fake_open_rig)
    monkeypatch.setattr(safe_state, "UNSAFE_GRACE_S", 0.3)  # a few retries' worth, in clock seconds
    plan = Plan(procedure="t", source="t.yaml", rig="sim", requires=["temperature"], actions=[])
    outcome = await (session.start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS,
                                            sensor_serial="0083", runs_dir=tmp_path / "runs",
                                            operator=ScriptedOperator()))
    assert outcome.status == "unsafe" and HEATER_UNKNOWN in outcome.message
    assert _report(outcome) == 4 == EXIT["unsafe"]
    assert f"run {outcome.run_id} unsafe: {HEATER_UNKNOWN}" in capsys.readouterr().err
    row = RunIndex(tmp_path / "runs" / "index.sqlite").run(outcome.run_id)
    assert row["status"] == "unsafe" and HEATER_UNKNOWN in row["message"]
    end = [e for e in read_journal(outcome.run_dir) if e.event == "run_end"]
    assert end[-1].status == "unsafe"


async def test_a_read_back_slower_than_the_settle_window_still_gets_a_second_look(tmp_path):
    """A slow link: one exchange can outlast the window; the first read still shows the old output."""
    clock = VirtualClock(start=T0)

    class SlowLink(Controller):
        async def read_output(self) -> float:
            await asyncio.sleep(10.0)  # one round trip: 10 clock seconds
            return await super().read_output()

    ctl = SlowLink("works")
    engine = make_engine(tmp_path, ctl, clock)
    assert await engine.run() == "completed"


async def test_a_safe_command_that_fails_is_journalled_unconfirmed_with_its_reason(tmp_path):
    clock, ctl = VirtualClock(start=T0), Controller("lost")
    engine = make_engine(tmp_path, ctl, clock)
    assert await engine.run() == "unsafe"
    await engine.finish_retrying(0.0)
    (heater,) = [e for e in read_journal(tmp_path) if e.event == "safe_state" and e.instrument == "temperature"]
    assert heater.confirmed is False and heater.read_back is None
    assert heater.problem.startswith("heater off failed: ") and "cannot connect" in heater.problem


async def test_the_trip_and_the_teardown_keep_one_account_and_the_latest_read_back_decides(tmp_path):
    """A trip whose heater-off does not get through leaves the heater unconfirmed (and retried); the
    teardown's read-back that confirms it takes that back, so the run ends as its procedure did."""
    clock, ctl = VirtualClock(start=T0), Controller("works", fail_first=1)
    journal = Journal(tmp_path / "journal.jsonl", clock)
    state = EngineState.begin(clock.now(), reading_interval=1.0)
    conn = RigConnection(drivers={"temperature": ctl, "table": Table()},
                         kinds={"temperature": "temperature_controller", "table": "step_table"})
    safe = SafeStates(state, conn, clock, journal)

    await safe.bring_all(trip="over_temperature")  # the table does not go safe on this trip
    assert list(state.unsafe) == ["temperature"] and list(state.retries) == ["temperature"]
    assert "NOT confirmed" in safe.summary

    state.status = "aborted"
    await safe.bring_all()  # the teardown: the retry is stopped and the heater tried afresh
    safe.declare()
    assert state.unsafe == {} and state.retries == {} and state.status == "aborted"
    assert safe.summary == "safe state confirmed by read-back (temperature: heater off, table: stop)"
    assert await safe.finish_retrying(60.0) == "aborted"
    lines = [(e.instrument, e.reason, e.confirmed) for e in read_journal(tmp_path) if e.event == "safe_state"]
    assert lines == [("temperature", "over_temperature", False), ("temperature", None, True), ("table", None, True)]


async def test_a_kind_whose_safe_state_reads_nothing_back_is_not_taken_as_safe(tmp_path):
    clock = VirtualClock(start=T0)
    state = EngineState.begin(clock.now(), reading_interval=1.0)
    safe = SafeStates(state, RigConnection(drivers={}, kinds={}), clock, Journal(tmp_path / "journal.jsonl", clock))

    async def says_nothing(drv: object, clock: VirtualClock) -> None:
        return None

    back = await safe.bring("chamber", object(), SafeStateSpec(action="hold", label="chamber held", unknown="chamber unknown",
                                                             confirm=says_nothing))
    assert not back.confirmed and "no read-back" in (back.problem or "")
    assert "chamber" in state.unsafe


def test_the_engine_state_starts_with_every_field_set():
    state = EngineState.begin(T0, reading_interval=2.0, start_after=7)
    assert (state.status, state.error, state.aborted_by, state.completed_index) == ("running", "", None, 7)
    assert state.conditions.now == T0 and state.sight.interval == 2.0 and not state.paused

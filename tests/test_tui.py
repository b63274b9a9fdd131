"""The technician's TUI, headless (``App.run_test`` + Pilot) on the simulated rig.

The engine runs on its own thread (virtual time, capped so a pause lands mid-step); the tests wait
for what the app shows (a prompt, a journal event) rather than for a length of time.
"""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("textual")

from textual.widgets import Button, DataTable, Input, Static, TabbedContent  # noqa: E402

from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG  # noqa: E402
from rig.engine.journal import read_journal  # noqa: E402
from rig.tui.app import SixcalApp, TuiConfig  # noqa: E402
from rig.tui.screens import ConfirmScreen, HelpScreen, PromptScreen  # noqa: E402

pytestmark = pytest.mark.real_time  # Textual needs its own (real) loop; the engine's is virtual

PROCEDURE = """
procedure: tui_check
title: TUI check (prompt, heat, long wait)
parameters:
  temperature: {type: temperature, default: 30 degC, help: chamber setpoint}
requires: [imu, table, temperature, multimeter]
steps:
  - prompt:
      message: "Mount sensor {sensor} on the bridge"
      choices: [ready, abort]
  - table.home
  - temperature.set: {setpoint: "{temperature}"}
  - wait: 10 h
"""


def _app(tmp_path: Path, speed: float | None = 50.0) -> SixcalApp:
    procs = tmp_path / "procedures"
    procs.mkdir(exist_ok=True)
    (procs / "tui_check.yaml").write_text(textwrap.dedent(PROCEDURE).lstrip(), encoding="utf-8")
    return SixcalApp(TuiConfig(rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS, procedures_dir=procs,
                               runs_dir=tmp_path / "runs", simulated=True, speed=speed))


async def wait_for(pilot, condition, what: str, polls: int = 6000) -> None:
    """Let the app run until ``condition()`` holds (the engine thread gets there in its own time; the
    cap, 150 s, is only reached by a failure or a machine starved by other load)."""
    for _ in range(polls):
        if condition():
            return
        await pilot.pause(0.025)
    raise AssertionError(f"gave up waiting for {what}")


async def choose(pilot, app: SixcalApp, selector: str) -> None:
    """Click a prompt's button until the prompt is answered: a click that lands while the modal is still
    being laid out (a loaded machine) hits nothing, and the run would wait for an answer for ever."""
    for _ in range(400):
        if not isinstance(app.screen, PromptScreen):
            return
        await pilot.click(selector)
        await pilot.pause(0.05)
    raise AssertionError(f"the prompt did not take the click on {selector}")


def _events(app: SixcalApp) -> list[str]:
    return [e.event for e in app.events]


async def test_invalid_parameter_shows_the_validate_message_and_disables_start(tmp_path, capsys):
    from rig.cli import main

    app = _app(tmp_path)
    proc = tmp_path / "procedures" / "tui_check.yaml"
    assert main(["validate", str(proc), "--rig", str(DEFAULT_SIM_RIG), "--sensor", "0083",
                 "--set", "temperature=70 degC"]) == 2
    expected = capsys.readouterr().err.splitlines()[0]
    async with app.run_test(size=(80, 24)) as pilot:
        assert app.procedures.selected is not None and app.procedures.selected.name == "tui_check"
        start = app.query_one("#start", Button)
        assert not start.disabled
        field = app.query_one("#param-temperature", Input)
        field.value = "70 degC"
        await pilot.pause()
        errors = str(app.query_one("#proc-errors", Static).render())
        assert f"{proc}:11:33: setpoint 70 degC is above the maximum chamber temperature" in expected
        assert errors.strip() == expected  # the same words, file, line and column as `rig validate`
        assert start.disabled and app.procedures.plan is None
        # typing goes into the field: "s" is a letter there, not Start
        field.focus()
        field.value = ""
        await pilot.press("3", "0", "space", "d", "e", "g", "C", "s", "q")
        assert field.value == "30 degCsq" and not app.bridge.active and app.is_running
        await pilot.press("backspace", "backspace")
        assert field.value == "30 degC"
        await pilot.press("escape")
        assert app.focused is app.query_one("#proc-list")
        assert not start.disabled and app.procedures.plan is not None
        assert str(app.query_one("#proc-errors", Static).render()).strip() == ""


async def test_run_prompt_pause_continue_abort_reaches_safe_state(tmp_path):
    app = _app(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        app.query_one("#param-temperature", Input).value = "32 degC"
        await pilot.pause()
        app.query_one("#proc-list", DataTable).focus()  # keys go to the app, not into a form field
        await pilot.press("s")
        await wait_for(pilot, lambda: isinstance(app.screen, PromptScreen) and bool(app.screen.query("#choice-0")), "the operator prompt")
        assert "Mount sensor 0083" in app.screen.message
        await choose(pilot, app, "#choice-0")  # "ready"
        await wait_for(pilot, lambda: "answer" in _events(app) and "action_start" in _events(app)
                       and app.bridge.engine is not None and app.bridge.engine.completed_index >= 3,
                       "the run to reach the long wait")
        assert next(e for e in app.events if e.event == "answer").answer == "ready"
        assert any(e.event == "command" and getattr(e, "method", None) == "set_setpoint" and e.args == [32.0]
                   for e in app.events)

        await pilot.press("p")
        await wait_for(pilot, lambda: "pause" in _events(app), "the pause")
        await wait_for(pilot, lambda: not app.query_one("#continue", Button).disabled, "Continue enabled")
        assert app.bridge.engine.paused
        await pilot.press("c")
        await wait_for(pilot, lambda: "continue" in _events(app), "the continue")
        assert not app.bridge.engine.paused

        # the rig panel shows live readings from the run
        controller = app.bridge.live.instruments["temperature"]
        await wait_for(pilot, lambda: app.bridge.live.frames > 0 and controller.values.get("pv_c") is not None,
                       "live readings")
        assert controller.values["setpoint_c"] == pytest.approx(32.0)
        assert "setpoint 32.00 degC" in controller.line()
        assert len(app.bridge.live.traces["HJX"]) > 0
        # physical units: the vertical accelerometer reads gravity in m/s^2 (plus its bias, within the data
        # sheet's ±15 mg), a gyro about nothing
        assert 9.80782 - 0.148 < app.bridge.live.traces["HNZ"][-1] < 9.80782 + 0.148
        assert abs(app.bridge.live.traces["HJX"][-1]) < 1e-3
        assert app.bridge.live.frame_rate is not None and app.bridge.live.frame_rate > 50

        await pilot.press("a")
        assert isinstance(app.screen, ConfirmScreen)
        await pilot.click("#yes")
        await wait_for(pilot, lambda: not app.bridge.active and "run_end" in _events(app), "the run's end")
        end = next(e for e in app.events if e.event == "run_end")
        assert end.status == "aborted"
        safe = {(e.instrument, e.action) for e in app.events if e.event == "safe_state"}
        assert safe == {("temperature", "heater_off"), ("table", "stop")}
        await wait_for(pilot, lambda: "Run aborted" in app.status_text, "the run's outcome in the status line")
        # the journal on disk says the same
        journal = [e.event for e in read_journal(app.run_dir)]
        assert journal.count("safe_state") == 2 and journal[-1] == "run_end"
        # and the history lists it
        assert app.query_one("#runs", DataTable).row_count == 1
        # the rig panel stays live after the run: the read-only watch has the instruments again
        await wait_for(pilot, lambda: app.rig_watch.active and app.rig_watch.live.frames > 0
                       and app.rig_watch.live.instruments["temperature"].values.get("pv_c") is not None,
                       "the rig watch after the run")
        await pilot.pause(0.3)
        assert "live: the rig read-only, no run" in str(app.query_one("#rig-readings", Static).render())


async def test_quit_during_a_run_asks_then_aborts_safely(tmp_path):
    app = _app(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        app.query_one("#proc-list", DataTable).focus()
        await pilot.press("s")
        await wait_for(pilot, lambda: isinstance(app.screen, PromptScreen) and bool(app.screen.query("#choice-0")), "the operator prompt")
        await choose(pilot, app, "#choice-0")
        await wait_for(pilot, lambda: app.bridge.engine is not None and app.bridge.engine.completed_index >= 3,
                       "the long wait")
        await pilot.press("q")
        assert isinstance(app.screen, ConfirmScreen)
        await pilot.press("n")  # changed their mind: the run goes on
        assert app.bridge.active and not isinstance(app.screen, ConfirmScreen)
        await pilot.press("ctrl+q")  # Textual's own quit key asks the same question
        assert isinstance(app.screen, ConfirmScreen)
        await pilot.press("y")
        await wait_for(pilot, lambda: not app.bridge.active, "the run to stop")
    assert app.return_value == 0
    assert not app.bridge.active
    journal = list(read_journal(app.run_dir))
    assert [e.status for e in journal if e.event == "run_end"] == ["aborted"]
    assert sum(1 for e in journal if e.event == "safe_state") == 2


async def test_abort_while_the_prompt_is_open(tmp_path):
    app = _app(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        app.query_one("#proc-list", DataTable).focus()
        await pilot.press("s")
        await wait_for(pilot, lambda: isinstance(app.screen, PromptScreen) and bool(app.screen.query("#choice-0")), "the operator prompt")
        await choose(pilot, app, "#choice-1")  # "abort": asks first, as the a key does
        await wait_for(pilot, lambda: isinstance(app.screen, ConfirmScreen), "the confirmation")
        await pilot.click("#yes")
        await wait_for(pilot, lambda: not app.bridge.active and "run_end" in _events(app), "the run's end")
        assert next(e for e in app.events if e.event == "run_end").status == "aborted"
        assert "operator answered 'abort'" in app.status_text


async def test_help_screen_and_quit_when_idle(tmp_path):
    app = _app(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        app.query_one("#proc-list", DataTable).focus()
        await pilot.press("question_mark")
        assert isinstance(app.screen, HelpScreen)
        await pilot.press("escape")
        assert not isinstance(app.screen, HelpScreen)
        await pilot.press("q")
    assert app.return_value == 0


async def test_messages_left_in_the_queue_when_the_widgets_are_gone_are_dropped(tmp_path):
    # on a loaded machine a tab switch, a row highlight or an engine event can reach the app after
    # it took its widgets down on closing; the handlers must not raise (the app would fail to close)
    from types import SimpleNamespace

    from rig.engine.events import make_event

    app = _app(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        await app.query_one("#tabs").remove()
        await pilot.pause()
        app._poll_history()
        for tab in ("run", "history"):
            app._tab_activated(SimpleNamespace(pane=SimpleNamespace(id=tab),
                                               tabbed_content=SimpleNamespace(active=tab)))
        app._on_event(make_event("action_start", 0.0, index=1, kind="wait", description="soak"))
        app.refresh_live()
        await pilot.pause()
        assert not app.query("#runs")
    assert app.return_value in (None, 0)


async def test_a_widget_missing_while_the_app_is_shown_still_raises(tmp_path):
    from types import SimpleNamespace

    from textual.css.query import NoMatches

    app = _app(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        await app.query_one("#steps").remove()
        await pilot.pause()
        with pytest.raises(NoMatches):
            app._tab_activated(SimpleNamespace(pane=SimpleNamespace(id="run"),
                                               tabbed_content=SimpleNamespace(active="run")))


async def test_stale_tab_activations_do_not_chase_each_other(tmp_path, monkeypatch):
    # in a real terminal, at the first prompt of a run, an activation of the procedures tab arrived
    # after the switch to the run tab: each answer focused its tab's table, Textual moved the tab to
    # the focus, and the two went round for ever (the app stopped answering keys)
    from collections import Counter

    from textual.widget import Widget

    app = _app(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        tabs = app.query_one("#tabs", TabbedContent)
        tabs.active = "run"
        await pilot.pause()
        calls: Counter[str] = Counter()
        focus = Widget.focus
        monkeypatch.setattr(Widget, "focus", lambda self, *a, **k: calls.update([self.id]) or focus(self, *a, **k))
        for pane in ("procedures", "run"):  # overtaken: the tab is "run" by the time they are handled
            tabs.post_message(TabbedContent.TabActivated(tabs, tabs.get_tab(pane)))
        for _ in range(20):
            await pilot.pause(0.02)
        assert tabs.active == "run" and app.focused is app.query_one("#steps")
        assert sum(calls.values()) <= 1, calls  # before: procedures and run taking turns, without end


async def test_tab_from_the_procedure_list_reaches_the_sensor_then_the_first_parameter(tmp_path):
    # the scrolling form around the fields was a Tab stop of its own: two Tabs left the focus on the
    # sensor list, and the "2" of a typed "20 min" switched to the Run tab
    app = _app(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        assert app.focused is app.query_one("#proc-list")
        await pilot.press("tab")
        assert app.focused is app.query_one("#sensor")
        await pilot.press("tab")
        field = app.focused
        assert isinstance(field, Input) and field.id == f"param-{app.procedures.selected.params[0].name}"


CRASHING = """
procedure: crash_check
title: resume check
requires: [imu, table]
steps:
  - table.home
  - wait: 1 min
  - prompt:
      message: "Check the bridge"
      choices: [ok, abort]
  - wait: 1 min
"""


class _ProcessDied(BaseException):
    """Stands in for a kill -9 at the prompt (the fixture then removes the run_end it leaves)."""


class _DyingOperator:
    async def ask(self, message: str, choices: list[str]) -> str:
        raise _ProcessDied()


@pytest.fixture
def interrupted_run(tmp_path: Path) -> Path:
    """A run whose process 'died' at its prompt: index still 'running', journal without run_end."""
    from drivers.virtual_time import run_virtual
    from rig.config import load_rig_doc, load_sensors
    from rig.engine.runstore import RunIndex
    from rig.procedure import load_plan
    from rig.sessions import start_run

    path = tmp_path / "crash_check.yaml"
    path.write_text(textwrap.dedent(CRASHING).lstrip(), encoding="utf-8")
    rig, doc = load_rig_doc(DEFAULT_SIM_RIG)
    plan = load_plan(path, rig, rig_doc=doc, sensor=load_sensors(DEFAULT_SENSORS).get("0083"))
    started: list[tuple[str, Path]] = []
    with pytest.raises(_ProcessDied):
        run_virtual(start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS, sensor_serial="0083",
                              runs_dir=tmp_path / "runs", operator=_DyingOperator(), speed=50.0,
                              on_started=lambda i, d: started.append((i, d))))
    run_id, run_dir = started[0]
    # as a dead process leaves them: the index 'running', the journal without the run_end the
    # exception still wrote on its way out
    RunIndex(tmp_path / "runs" / "index.sqlite").set_status(run_id, "running")
    journal = run_dir / "journal.jsonl"
    journal.write_text("".join(line for line in journal.read_text().splitlines(keepends=True)
                               if '"event": "run_end"' not in line))
    assert "run_end" not in [e.event for e in read_journal(run_dir)]
    return run_dir


async def test_history_resumes_an_interrupted_run(tmp_path, interrupted_run):
    run_dir = interrupted_run
    app = _app(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("4")
        assert app.query_one("#runs", DataTable).row_count == 1
        assert app.history.row is not None and app.history.row["shown"] == "interrupted"
        assert not app.query_one("#resume", Button).disabled
        await pilot.press("r")
        await pilot.pause()
        assert app.bridge.active, [n.message for n in app._notifications]
        await wait_for(pilot, lambda: isinstance(app.screen, PromptScreen) or not app.bridge.active,
                       "the prompt of the resumed run")
        assert isinstance(app.screen, PromptScreen), (app.status_text, app.events[-3:], app.bridge.active)
        assert app.screen.message == "Check the bridge"
        await wait_for(pilot, lambda: bool(app.screen.query("#choice-0")), "the prompt's buttons")
        await choose(pilot, app, "#choice-0")
        await wait_for(pilot, lambda: not app.bridge.active and "run_end" in _events(app), "the run's end")
        assert next(e for e in app.events if e.event == "run_end").status == "completed"
        # the outcome reaches the app after the run's last event (the engine thread closes the links
        # first): on a loaded machine that is a few frames later
        await wait_for(pilot, lambda: app.query_one("#tabs").active == "history" and app.history.row is not None
                       and app.history.row["shown"] == "completed", "the history tab with the completed run")
    journal = [e.event for e in read_journal(run_dir)]
    assert "resume" in journal and journal[-1] == "run_end"


async def test_history_on_a_damaged_index_says_so(tmp_path):
    runs = tmp_path / "runs"
    runs.mkdir()
    (runs / "index.sqlite").write_bytes(b"no sqlite file\n" * 40)
    app = _app(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:  # was: a sqlite3.DatabaseError from the History tab
        await pilot.press("4")
        await pilot.pause()
        assert app.query_one("#runs", DataTable).row_count == 0
        shown = str(app.query_one("#run-detail", Static).render())
        assert f"{runs}/index.sqlite is damaged: file is not a database" in shown
        assert "rig runs --repair" in shown


async def test_history_shows_a_malformed_certificate_file_in_one_line(tmp_path):
    from datetime import UTC, datetime

    from rig.engine.events import event_record, make_event
    from rig.engine.runstore import RunIndex

    runs = tmp_path / "runs"
    run = runs / "r1"
    run.mkdir(parents=True)
    t0 = 1_800_000_000.0
    events = [make_event("run_start", t0, run_id="r1", procedure="p", sensor="0083", rig="sim", simulated=True,
                         actions=1), make_event("run_end", t0 + 1, status="completed")]
    (run / "journal.jsonl").write_text("".join(json.dumps(event_record(e)) + "\n" for e in events))
    (run / "certificate-0083-SXC-2026-000001.json").write_text('{"conformity": [1]}')
    (run / "certificate-0083-SXC-2026-000002.json").write_text("[" * 1000 + "]" * 1000)
    index = RunIndex(runs / "index.sqlite")
    index.add_run("r1", procedure="p", sensor="0083", rig="sim", simulated=True, started=datetime.now(UTC),
                  directory=run)
    index.set_status("r1", "completed", ended=datetime.now(UTC))
    app = _app(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:  # was: AttributeError ('int' object has no attribute 'get')
        await pilot.press("4")
        await pilot.pause()
        assert app.query_one("#runs", DataTable).row_count == 1
        shown = str(app.query_one("#run-detail", Static).render())
        assert f"{run}/certificate-0083-SXC-2026-000001.json:1:1: not a certificate: conformity.0: " in shown
        assert f"{run}/certificate-0083-SXC-2026-000002.json:1:65: nested more than 64 levels deep" in shown
        assert not app.query_one("#certificate", Button).disabled  # the app goes on


def test_journal_lines_in_plain_words():
    from datetime import UTC, datetime

    from rig.engine.events import make_event
    from rig.engine.session import RunOutcome
    from rig.tui.journal_text import describe, plain_outcome

    t0 = datetime(2026, 12, 15, 7, 0, 1, tzinfo=UTC).timestamp()
    trip = describe(make_event("interlock", t0, name="over_temperature", message="chamber 61.0 degC > 58 degC",
                               reaction="abort"))
    assert trip.plain == "07:00:01 INTERLOCK over_temperature: chamber 61.0 degC > 58 degC -> abort"
    assert "red" in str(trip.style)
    safe = describe(make_event("safe_state", t0 + 1, instrument="temperature", action="heater_off", confirmed=True))
    assert safe.plain.endswith("safe state: heater off (confirmed)")
    failed = RunOutcome("r", Path("r"), "failed", "procedures/x.yaml:3:5: temperature not stable at 45 ± 0.5 K")
    assert plain_outcome(failed, "") == "Run failed: procedures/x.yaml:3:5: temperature not stable at 45 ± 0.5 K"
    aborted = RunOutcome("r", Path("r"), "aborted", "")
    assert plain_outcome(aborted, "", "interlock imu_stall: no IMU frame for 5 s") == \
        "Run aborted: interlock imu_stall: no IMU frame for 5 s"
    assert plain_outcome(None, "no such port /dev/ttyUSB0").startswith("The run could not start")


async def test_sensor_picker_shows_nc_channels_and_the_plan_follows_it(tmp_path, repo):
    from textual.widgets import Select

    app = SixcalApp(TuiConfig(rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS,
                              procedures_dir=repo / "procedures", runs_dir=tmp_path / "runs", simulated=True,
                              speed=50.0))
    async with app.run_test(size=(80, 24)) as pilot:
        assert ("0025  (HJY nc)", "0025") in app.catalog.sensors()
        fog = next(i for i, e in enumerate(app.procedures.entries) if e.name == "fog_tilt_table")
        app.query_one("#proc-list", DataTable).move_cursor(row=fog)
        await pilot.pause()
        assert app.procedures.selected.name == "fog_tilt_table" and app.procedures.plan is not None  # HJY on 0083
        app.query_one("#sensor", Select).value = "0025"
        await pilot.pause()
        assert app.procedures.plan is None and app.query_one("#start", Button).disabled
        assert "HJY is 'nc'" in str(app.query_one("#proc-errors", Static).render())
        assert app.bridge.scales["HJY"] is None and app.bridge.scales["HJX"] > 0
        await pilot.press("3")
        assert str(app.query_one("#trace-label-HJY", Static).render()) == "HJY nc"

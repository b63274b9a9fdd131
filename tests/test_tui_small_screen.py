"""The TUI at 80x24, the smallest terminal a technician may have: every form field is reachable with
Tab and scrolls into view, the History's run detail scrolls to its last result, the run log wraps its
lines, the focused widget is unmistakable; the Rig tab is live without a run and runs started by
another process appear in the History; a safe state says "confirmed" only when it was."""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path

import pytest

pytest.importorskip("textual")

from textual.widgets import DataTable, Input, RichLog, Static  # noqa: E402

from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG  # noqa: E402
from rig.engine.events import make_event  # noqa: E402
from rig.engine.runstore import ResultRow, RunIndex  # noqa: E402
from rig.tui.app import SixcalApp, TuiConfig  # noqa: E402
from rig.tui.journal_text import describe  # noqa: E402
from tests.test_tui import wait_for  # noqa: E402

pytestmark = pytest.mark.real_time

SIZE = (80, 24)


def _app(runs: Path, procedures: Path, *, watch: bool = False) -> SixcalApp:
    return SixcalApp(TuiConfig(rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS, procedures_dir=procedures,
                               runs_dir=runs, simulated=True, speed=50.0, watch_rig=watch))


def _inside(inner, outer) -> bool:
    return (outer.x <= inner.x and inner.right <= outer.right
            and outer.y <= inner.y and inner.bottom <= outer.bottom)


async def test_tab_reaches_every_field_of_fog_tilt_table_and_each_scrolls_into_view(tmp_path, repo):
    app = _app(tmp_path / "runs", repo / "procedures")
    async with app.run_test(size=SIZE) as pilot:
        fog = next(i for i, e in enumerate(app.procedures.entries) if e.name == "fog_tilt_table")
        app.query_one("#proc-list", DataTable).move_cursor(row=fog)
        await wait_for(pilot, lambda: app.procedures.selected.name == "fog_tilt_table"
                       and bool(app.query("#param-dwell")), "the fog_tilt_table form")
        form = app.query_one("#proc-form")
        seen = []
        for _ in range(8):
            await pilot.press("tab")
            await pilot.pause(0.1)
            field = app.focused
            if isinstance(field, Input):
                seen.append(field.id)
                # on the screen, not clipped by any container: it can be read before it is typed into
                assert _inside(field.region, form.region), (field.id, field.region, form.region)
                assert app.screen.get_widget_at(field.region.x, field.region.y)[0] is field, field.id
            if field is not None and field.id == "param-dwell":
                break
        assert seen == ["param-axis", "param-positions", "param-steps", "param-dwell"]
        assert app.focused.value == "20 s"
        await pilot.press("end", "backspace", "backspace", "backspace", "backspace", "3", "0", " ", "s")
        assert app.focused.value == "30 s" and app.procedures.form_values() == {"dwell": "30 s"}


def _campaign_index(runs: Path, results: int) -> str:
    run = runs / "r1"
    run.mkdir(parents=True)
    index = RunIndex(runs / "index.sqlite")
    index.add_run("r1", procedure="certificate_campaign", sensor="0083", rig="sim", simulated=True,
                  started=datetime.now(UTC), directory=run)
    for i in range(results):
        index.add_result("r1", ResultRow(name=f"result-{i:02d}", sensor="0083", channel="HJY", value=201000.0 + i,
                                         uncertainty=400.0, unit="counts/(rad/s)", created="2026-12-18T00:00:00",
                                         payload={"channel": "HJY", "scale_factor": 201000.0 + i,
                                                  "uncertainty": {"expanded": 400.0, "k": 2}}))
    index.set_status("r1", "completed", ended=datetime.now(UTC))
    return f"result-{results - 1:02d}"


async def test_history_detail_of_a_campaign_scrolls_to_its_last_result(tmp_path):
    (tmp_path / "procedures").mkdir()
    last = _campaign_index(tmp_path / "runs", 26)
    app = _app(tmp_path / "runs", tmp_path / "procedures")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("4")
        await pilot.pause()
        detail = app.query_one("#run-detail", Static)
        assert last in str(detail.render())
        box = app.query_one("#run-detail-box")
        assert box.max_scroll_y > 0  # more lines than the screen holds
        await pilot.press("tab")  # from the list to the detail, which takes the arrow keys
        assert app.focused is box
        await pilot.press("end")
        await pilot.pause(0.2)
        assert box.scroll_y == box.max_scroll_y
        # the last result's line is on the screen now
        line = next(i for i, text in enumerate(str(detail.render()).splitlines()) if last in text)
        assert box.content_region.y <= detail.region.y + line < box.content_region.bottom


async def test_a_run_log_line_wraps_to_the_log_width(tmp_path):
    (tmp_path / "procedures").mkdir()
    app = _app(tmp_path / "runs", tmp_path / "procedures")
    async with app.run_test(size=SIZE) as pilot:
        ev = make_event("safe_state", 1_800_000_000.0, instrument="table", action="stop", confirmed=True)
        long = make_event("error", 1_800_000_000.0, message="the table did not answer its position query "
                          "three times in a row: the link is down or the controller is off")
        app.run_tab.write_event(long)
        app.run_tab.write_event(ev)
        await pilot.pause()
        await pilot.press("2")  # written while the Run tab was hidden, as a run's first events are
        await pilot.pause(0.2)
        log = app.query_one("#journal", RichLog)
        shown = [strip.text for strip in log.lines]
        assert all(len(text.rstrip()) <= log.scrollable_content_region.width for text in shown)
        joined = " ".join(t.strip() for t in shown)
        assert "controller is off" in joined and joined.endswith("safe state: table stopped (confirmed)")


async def test_the_focused_widget_has_a_heavy_border_or_reverse_video(tmp_path, repo):
    app = _app(tmp_path / "runs", repo / "procedures")
    async with app.run_test(size=SIZE) as pilot:
        table = app.query_one("#proc-list", DataTable)
        assert app.focused is table and table.styles.border_top[0] == "heavy"
        await pilot.press("tab", "tab")
        field = app.focused
        assert isinstance(field, Input)
        assert table.styles.border_top[0] != "heavy"
        assert field.styles.text_style.reverse


async def test_the_rig_tab_is_live_without_a_run(tmp_path):
    (tmp_path / "procedures").mkdir()
    app = _app(tmp_path / "runs", tmp_path / "procedures", watch=True)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("3")
        def value(name: str, key: str) -> float | None:
            return app.rig_watch.live.instruments[name].values.get(key)

        await wait_for(pilot, lambda: app.rig_watch.live.frames > 0 and value("temperature", "pv_c") is not None
                       and value("table", "position_um") is not None, "readings of the simulated rig")
        await wait_for(pilot, lambda: "HNZ +9." in str(app.query_one("#trace-label-HNZ", Static).render()),
                       "the vertical accelerometer's trace")
        shown = str(app.query_one("#rig-readings", Static).render())
        assert "live: the rig read-only, no run" in shown
        assert "table        step table  connected" in shown
        assert "not connected" not in shown.split("step table    ")[0].replace("multimeter   thermometer "
                                                                                   "connecting...", "")
        assert 14.0 < value("temperature", "pv_c") < 17.0  # the chamber at the site's ambient, 15 degC
    assert not app.rig_watch.active  # closed with the app


async def test_a_real_rig_that_cannot_be_reached_says_why_per_instrument(tmp_path):
    from rig.config import DEFAULT_RIG

    (tmp_path / "procedures").mkdir()
    app = SixcalApp(TuiConfig(rig_path=DEFAULT_RIG, sensors_path=DEFAULT_SENSORS, procedures_dir=tmp_path / "procedures",
                              runs_dir=tmp_path / "runs", simulated=False, speed=None))
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("3")
        await wait_for(pilot, lambda: all(s.startswith("not connected: ") for s in app.rig_watch.live.connected.values()),
                       "every instrument's reason")
        await pilot.pause(0.5)
        shown = str(app.query_one("#rig-readings", Static).render())
        assert "imu          IMU         not connected: " in shown and "/dev/ttyUSB0" in shown


async def test_a_run_started_elsewhere_appears_in_the_history(tmp_path):
    (tmp_path / "procedures").mkdir()
    runs = tmp_path / "runs"
    app = _app(runs, tmp_path / "procedures")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("4")
        table = app.query_one("#runs", DataTable)
        assert table.row_count == 0
        # as `rig run` in another terminal registers its run when it starts
        run = runs / "elsewhere"
        run.mkdir(parents=True)
        RunIndex(runs / "index.sqlite").add_run("elsewhere", procedure="demo", sensor="0083", rig="sim",
                                                simulated=True, started=datetime.now(UTC), directory=run)
        await wait_for(pilot, lambda: table.row_count == 1, "the run in the History")
        assert app.history.row is not None and app.history.row["id"] == "elsewhere"


@pytest.mark.parametrize(("confirmed", "words", "style"), [
    (True, "safe state: heater off (confirmed)", "green"),
    (False, "safe state: heater off NOT confirmed by the read-back - check the rig", "bold red"),
    (None, "safe state: heater off (not read back)", "yellow"),
])
def test_a_safe_state_is_confirmed_only_when_the_read_back_confirmed_it(confirmed, words, style):
    ev = make_event("safe_state", 1_800_000_000.0, instrument="temperature", action="heater_off",
                    confirmed=confirmed, reason="over_temperature")
    line = describe(ev)
    assert line.plain.endswith(words) and str(line.style) == style

"""Snapshots of the TUI's main screens at 80x24 (pytest-textual-snapshot; refresh with --snapshot-update).

Only idle screens: a running rig's screen carries the wall-clock time of the simulated run.
"""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("pytest_textual_snapshot")

from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG  # noqa: E402
from rig.tui.app import SixcalApp, TuiConfig  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
SIZE = (80, 24)


@pytest.fixture
def app(tmp_path, monkeypatch) -> SixcalApp:
    # relative paths, as `rig tui` started in the repository shows them
    monkeypatch.chdir(tmp_path)
    (tmp_path / "procedures").symlink_to(REPO / "procedures")
    return SixcalApp(TuiConfig(rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS,
                               procedures_dir=Path("procedures"), runs_dir=Path("runs"), simulated=True, speed=20,
                               watch_rig=False))  # the live panel's readings change from frame to frame


async def _until(pilot, condition, polls: int = 400) -> None:
    # the form is rebuilt asynchronously; on a loaded machine one pause is not always enough
    for _ in range(polls):
        if condition():
            await pilot.pause()
            return
        await pilot.pause(0.025)
    raise AssertionError("the screen never got there")


def _steady(app: SixcalApp) -> None:
    """No blinking cursor: its phase at the moment of the screenshot depends on the machine's load."""
    from textual.widgets import Input

    for field in app.query(Input):
        field.cursor_blink = False


def _row(name: str) -> int:
    """The list row of a procedure (the list is the library in name order)."""
    return sorted(p.stem for p in (REPO / "procedures").glob("*.yaml")).index(name)


async def _focus_list(pilot) -> None:
    pilot.app.query_one("#proc-list").focus()
    _steady(pilot.app)
    await pilot.pause()


def test_procedures_screen(snap_compare, app):
    async def two_down(pilot) -> None:
        # through certificate_campaign to demo: fields of the same name are rebuilt twice
        await _focus_list(pilot)
        pilot.app.query_one("#proc-list").move_cursor(row=_row("certificate_campaign"))
        await pilot.press("down")
        await _until(pilot, lambda: pilot.app.procedures.selected.name == "demo" and pilot.app.query("#param-soak"))
        _steady(pilot.app)

    assert snap_compare(app, terminal_size=SIZE, run_before=two_down)


def test_procedures_screen_with_an_invalid_value(snap_compare, app):
    async def invalid(pilot) -> None:
        await _focus_list(pilot)
        app = pilot.app
        app.query_one("#proc-list").move_cursor(row=_row("heat_soak"))
        await _until(pilot, lambda: app.procedures.selected.name == "heat_soak" and app.query("#param-temperature"))
        app.query_one("#param-temperature").value = "70 degC"
        await _until(pilot, lambda: app.procedures.plan is None and app.procedures.diagnostics)
        _steady(app)

    assert snap_compare(app, terminal_size=SIZE, run_before=invalid)


def test_run_screen_idle(snap_compare, app):
    assert snap_compare(app, terminal_size=SIZE, run_before=_focus_list, press=["2"])


def test_rig_panel_idle(snap_compare, app):
    assert snap_compare(app, terminal_size=SIZE, run_before=_focus_list, press=["3"])


def test_history_screen_empty(snap_compare, app):
    assert snap_compare(app, terminal_size=SIZE, run_before=_focus_list, press=["4"])


def test_help_screen(snap_compare, app):
    assert snap_compare(app, terminal_size=SIZE, run_before=_focus_list, press=["question_mark"])


def test_procedures_form_scrolled_to_the_last_field(snap_compare, app):
    async def to_dwell(pilot) -> None:
        await _focus_list(pilot)
        pilot.app.query_one("#proc-list").move_cursor(row=_row("fog_tilt_table"))
        await _until(pilot, lambda: pilot.app.procedures.selected.name == "fog_tilt_table"
                     and pilot.app.query("#param-dwell"))
        pilot.app.query_one("#param-dwell").focus()
        _steady(pilot.app)
        await pilot.pause(0.2)

    assert snap_compare(app, terminal_size=SIZE, run_before=to_dwell)


def test_history_with_a_campaign_of_26_results(snap_compare, app, tmp_path):
    from tests.test_tui_small_screen import _campaign_index

    _campaign_index(tmp_path / "runs", 26)

    async def history(pilot) -> None:
        await pilot.press("4")
        # the started column is the wall-clock time of the index row: the snapshot keeps the rest
        table = pilot.app.query_one("#runs")
        table.update_cell_at((0, 2), "2026-12-18T07:00:00")
        await pilot.pause(0.2)

    assert snap_compare(app, terminal_size=SIZE, run_before=history)

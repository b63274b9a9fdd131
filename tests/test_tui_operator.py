"""Nothing irreversible on one key: an operator prompt's first focus is the safe choice, abort from a
prompt asks as the ``a`` key does, and a certificate is issued only when asked for and confirmed (a
re-issue from the same runs says so and adds no drift to the history)."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import pytest

pytest.importorskip("textual")

from textual.app import App  # noqa: E402
from textual.widgets import Button, DataTable  # noqa: E402

from rig.cli import main  # noqa: E402
from rig.config import REPO_ROOT  # noqa: E402
from rig.history import History, drift_table  # noqa: E402
from rig.tui.screens import ConfirmScreen, PromptScreen  # noqa: E402
from tests.test_tui import _app, _events, wait_for  # noqa: E402

pytestmark = pytest.mark.real_time


class _Host(App[None]):
    """An app showing one prompt, to see which choice has the first focus."""

    def __init__(self, choices: list[str]) -> None:
        super().__init__()
        self.choices, self.answer = choices, None

    def on_mount(self) -> None:
        self.push_screen(PromptScreen("Mount it", self.choices), lambda a: setattr(self, "answer", a))


async def test_the_first_focus_of_a_prompt_is_never_abort():
    app = _Host(["abort", "continue"])
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        assert isinstance(app.screen.focused, Button) and str(app.screen.focused.label) == "continue"
        await pilot.press("enter")
        await pilot.pause()
    assert app.answer == "continue"


async def test_tab_enter_at_a_prompt_asks_before_it_aborts(tmp_path):
    app = _app(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        app.query_one("#proc-list", DataTable).focus()
        await pilot.press("s")
        await wait_for(pilot, lambda: isinstance(app.screen, PromptScreen) and bool(app.screen.query("#choice-1")),
                       "the operator prompt")
        await wait_for(pilot, lambda: app.screen.focused is app.screen.query_one("#choice-0"), "the first focus")
        await pilot.press("tab", "enter")  # onto "abort", and Enter: aborted the run at once before
        await wait_for(pilot, lambda: isinstance(app.screen, ConfirmScreen), "the confirmation")
        assert app.screen.focused is app.screen.query_one("#no") and "Keep running" in str(app.screen.query_one("#no").label)
        await pilot.press("enter")  # Keep running: back at the prompt, nothing answered
        await wait_for(pilot, lambda: isinstance(app.screen, PromptScreen), "the prompt again")
        assert app.bridge.active and "answer" not in _events(app) and "abort" not in _events(app)
        assert app.screen.focused is app.screen.query_one("#choice-0")
        await pilot.press("enter")
        await wait_for(pilot, lambda: "answer" in _events(app), "the answer")
        assert next(e for e in app.events if e.event == "answer").answer == "ready"
        await pilot.press("a")
        assert isinstance(app.screen, ConfirmScreen)
        await pilot.press("y")
        await wait_for(pilot, lambda: not app.bridge.active and "run_end" in _events(app), "the run's end")
        assert next(e for e in app.events if e.event == "run_end").status == "aborted"


@pytest.fixture
def earth_run(tmp_path: Path) -> Path:
    """A completed short earth-reference run of 0083 in the TUI's runs directory."""
    runs = tmp_path / "runs"
    out, err = io.StringIO(), io.StringIO()
    mp = pytest.MonkeyPatch()
    mp.chdir(REPO_ROOT)
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["run", "procedures/earth_reference.yaml", "--sim", "--sensor", "0083", "--yes",
                   "--set", "duration=10 min", "--set", "streams=[stream1]", "--runs-dir", str(runs)])
    mp.undo()
    assert rc == 0, err.getvalue()
    return Path(out.getvalue().splitlines()[0])


async def test_the_certificate_key_asks_first_and_a_reissue_adds_no_drift(tmp_path, earth_run, capsys):
    run_dir = earth_run
    certificates = lambda: sorted(run_dir.glob("certificate-*.json"))  # noqa: E731
    app = _app(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("4")
        await wait_for(pilot, lambda: not app.query_one("#certificate", Button).disabled, "the certificate button")
        await pilot.press("m")
        assert isinstance(app.screen, ConfirmScreen) and app.screen.focused is app.screen.query_one("#no")
        assert "new certificate number" in app.screen.question and "re-issue" not in app.screen.question
        await pilot.press("enter")  # Cancel: no number drawn, no file
        await pilot.pause(0.5)
        assert not isinstance(app.screen, ConfirmScreen) and certificates() == []
        await pilot.press("m", "y")
        history = History(tmp_path / "runs" / "index.sqlite")
        # the files are written, then the calibration recorded in the history
        await wait_for(pilot, lambda: len(certificates()) == 1 and history.entries("0083"), "the certificate", polls=2400)
        first = certificates()[0].stem.split("-", 2)[2]
        await pilot.press("m")
        assert isinstance(app.screen, ConfirmScreen)
        assert f"certified before: the new certificate would be a re-issue of {first}" in app.screen.question
        assert "adds no drift" in app.screen.question
        await pilot.press("y")
        await wait_for(pilot, lambda: len({e.certificate for e in history.entries("0083")}) == 2,
                       "the re-issued certificate", polls=2400)
    rows = drift_table(history.entries("0083"))
    again = [r for r in rows if r["certificate"] != first]
    assert again and all(r.get("reissue_of") == first and r.get("drift") is None for r in again)
    capsys.readouterr()
    assert main(["history", "0083", "--runs-dir", str(tmp_path / "runs")]) == 0
    out = capsys.readouterr().out
    assert f"re-issue of {first}" in out and "+0.0" not in out

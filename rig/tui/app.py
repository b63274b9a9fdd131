"""The technician's TUI: procedures, the run, the rig panel and the run history in one Textual app.

Each tab is a widget of its own (:mod:`rig.tui.procedures_tab`, :mod:`rig.tui.run_tab`,
:mod:`rig.tui.rig_tab`, :mod:`rig.tui.history_tab`); this module puts them together and does what
crosses tabs: starting, pausing, aborting and resuming runs (the same engine as ``rig run``, on a
worker thread, see :mod:`rig.tui.bridge`), the rig watch that keeps the Rig tab live when no run
owns the instruments (:mod:`rig.tui.rig_watch`), certificates, and the keys.
"""

from __future__ import annotations

import concurrent.futures
from pathlib import Path
from typing import Any

from rich.text import Text
from textual import on, work
from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.widgets import Button, Footer, Header, Input, TabbedContent, TabPane

from rig.config import load_rig
from rig.engine.events import Abort, ActionStart, Continue, Interlock, JournalEvent, Pause
from rig.engine.session import RunOutcome
from rig.kinds.registry import panels
from rig.procedure import Plan
from rig.tui.bridge import CHANNELS, LiveState, RunBridge
from rig.tui.catalog import Catalog
from rig.tui.closing import while_shown
from rig.tui.history_tab import HistoryTab
from rig.tui.history_view import certificate_question, reissue_text
from rig.tui.journal_text import describe, plain_outcome
from rig.tui.procedures_tab import ProceduresTab
from rig.tui.rig_tab import RigTab, summary_line
from rig.tui.rig_watch import RigWatch
from rig.tui.run_files_view import resumable, shown_status
from rig.tui.run_tab import RunTab
from rig.tui.screens import ABORT_QUESTION, ConfirmScreen, HelpScreen, PromptScreen
from rig.tui.tui_config import HISTORY_POLL_S, TuiConfig
from rig.units import format_duration
from rig.yaml_source import DiagnosticError

# what the app shows, importable from it as from the modules that make it
__all__ = ["SixcalApp", "TuiConfig", "describe", "plain_outcome", "shown_status"]


class SixcalApp(App[int]):
    """The rig at a glance; see :data:`rig.tui.screens.KEYS` for the keys."""

    TITLE = "Sixcal rig"
    # the focused widget must be unmistakable at a glance, on any terminal's colours: a heavy border
    # or reverse video, not a change of shade
    CSS = """
    Screen { layout: vertical; }
    TabbedContent { height: 1fr; }
    DataTable { border: round $panel; }
    DataTable:focus { border: heavy $accent; }
    Input.-textual-compact:focus { text-style: reverse bold; }
    Select.-textual-compact:focus > SelectCurrent { text-style: reverse bold; }
    VerticalScroll#run-detail-box { border: round $panel; }
    VerticalScroll#run-detail-box:focus { border: heavy $accent; }
    Tabs:focus .-active { text-style: reverse bold; }
    """
    BINDINGS = [
        Binding("1", "tab('procedures')", "Procedures", show=False),
        Binding("2", "tab('run')", "Run", show=False),
        Binding("3", "tab('rig')", "Rig", show=False),
        Binding("4", "tab('history')", "History", show=False),
        Binding("s", "start", "Start"),
        Binding("p", "pause", "Pause"),
        Binding("c", "continue_run", "Continue"),
        Binding("a", "abort", "Abort"),
        Binding("r", "resume_selected", "Resume", show=False),
        Binding("m", "certificate", "Certificate", show=False),
        Binding("question_mark,f1", "help", "Help"),
        Binding("q", "quit_app", "Quit"),
        # Textual's own quit keys must not leave a run (and a heater) behind either
        Binding("ctrl+q,ctrl+c", "safe_quit", "Quit", show=False, priority=True),
        Binding("escape", "leave_field", "Leave field", show=False),
    ]

    def __init__(self, config: TuiConfig) -> None:
        super().__init__()
        self.cfg = config
        self.catalog = Catalog(config.procedures_dir, config.rig_path, config.sensors_path)
        rig = load_rig(config.rig_path)
        self.instruments = {name: inst.kind for name, inst in rig.instruments.items()}
        self.procedures = ProceduresTab(self.catalog, id="procedures-tab")
        self.run_tab = RunTab(id="run-tab")
        self.rig_tab = RigTab(id="rig-tab")
        self.history = HistoryTab(config.runs_dir, id="history-tab")
        self.run_id: str | None = None
        self.run_dir: Path | None = None
        self.run_plan: Plan | None = None
        self.status_text = "no run"
        self.events: list[JournalEvent] = []  # every journal event shown to the app, for tests too
        self.prompt_open = False
        self.quitting = False
        self.bridge = RunBridge(post=self._post, on_event=self._on_event, on_outcome=self._on_outcome,
                                show_prompt=self._show_prompt, on_started=self._on_started, instruments=panels(rig))
        self.rig_watch = RigWatch(config.rig_path, config.sensors_path, lambda: self.procedures.sensor,
                              lambda: self.bridge.scales, seed=config.seed)
        self.end_reason = ""

    # ------------------------------------------------------------------ layout
    def compose(self) -> ComposeResult:
        yield Header()
        with TabbedContent(initial="procedures", id="tabs"):
            with TabPane("1 Procedures", id="procedures"):
                yield self.procedures
            with TabPane("2 Run", id="run"):
                yield self.run_tab
            with TabPane("3 Rig", id="rig"):
                yield self.rig_tab
            with TabPane("4 History", id="history"):
                yield self.history
        yield Footer()

    async def on_mount(self) -> None:
        """Fill the procedure list; connect to the rig read-only; sample live state a few times a
        second and the runs directory every few seconds."""
        self.sub_title = f"{'simulated rig' if self.cfg.simulated else 'rig'} {self.cfg.rig_path.name}" + (
            f", {self.cfg.speed:g}x" if self.cfg.simulated and self.cfg.speed else "")
        self.bridge.scales = self._scales()
        await self.procedures.load()
        self.procedures.focus_list()
        if self.cfg.watch_rig:
            self.rig_watch.start()
        self.refresh_live()
        self.set_interval(0.25, self.refresh_live)
        self.set_interval(HISTORY_POLL_S, self._poll_history)

    def on_unmount(self) -> None:
        """Close the read-only connection."""
        self.rig_watch.stop()

    # ------------------------------------------------------------------ procedures
    @on(ProceduresTab.PlanChanged)
    def _plan_changed(self, event: ProceduresTab.PlanChanged) -> None:
        self.procedures.set_busy(self.bridge.active)

    @on(ProceduresTab.SensorChanged)
    def _sensor_changed(self, event: ProceduresTab.SensorChanged) -> None:
        if not self.bridge.active:  # the traces' units, 'nc' channels and simulated unit follow the chosen unit
            self.bridge.scales = self._scales()
            if self.cfg.watch_rig and self.cfg.simulated:
                self.rig_watch.stop()
                self.rig_watch.start()

    def _scales(self) -> dict[str, float | None]:
        inv, sensor = self.catalog.inventory, self.procedures.sensor
        if inv is None or sensor is None:
            return {}
        try:
            spec = inv.get(sensor)
        except KeyError:
            return {}
        return {c: (inv.scale_factor(spec, c) if spec.is_connected(c) else None) for c in CHANNELS}

    # ------------------------------------------------------------------ running
    def _post(self, fn: Any, *args: Any) -> None:
        # from the engine thread; after the app has gone there is nobody to tell
        try:
            self.call_from_thread(fn, *args)
        except RuntimeError:
            pass

    @while_shown
    def _update_buttons(self) -> None:
        active = self.bridge.active
        engine = self.bridge.engine
        self.procedures.set_busy(active)
        self.run_tab.set_buttons(active, bool(engine is not None and engine.paused))
        self.history.active_id = self.run_id if active else None
        self.history.set_busy(active)

    def action_start(self) -> None:
        """Start the selected procedure (only with a valid plan and no run active)."""
        plan, sensor = self.procedures.plan, self.procedures.sensor
        if plan is None or self.bridge.active or sensor is None:
            if plan is None:
                self.notify("the plan is not valid: see the errors", severity="error")
            return
        self._begin(plan)
        self.bridge.start(plan, rig_path=self.cfg.rig_path, sensors_path=self.cfg.sensors_path, sensor=sensor,
                          runs_dir=self.cfg.runs_dir, simulated=self.cfg.simulated, speed=self.cfg.speed,
                          seed=self.cfg.seed)
        self._update_buttons()

    def _begin(self, plan: Plan) -> None:
        # the run needs the instruments to itself: the read-only watch lets go of them first
        if not self.rig_watch.stop():
            self.notify("the rig watch did not let go of the instruments in time", severity="warning")
        self.run_plan, self.events, self.end_reason = plan, [], ""
        self.bridge.scales = self._scales()
        self.run_id = self.run_dir = None
        self.status_text = f"starting {plan.procedure} on sensor {plan.sensor or self.procedures.sensor}..."
        self.run_tab.begin(plan)
        self.query_one("#tabs", TabbedContent).active = "run"

    @while_shown
    def _on_started(self, run_id: str, run_dir: Path) -> None:
        self.run_id, self.run_dir = run_id, run_dir
        self.status_text = f"running {run_id}"
        self.history.active_id = run_id
        self.history.reload()

    @while_shown
    def _on_event(self, ev: JournalEvent) -> None:
        self.query_one("#tabs")  # the widgets are still shown (see rig.tui.closing)
        self.events.append(ev)
        if isinstance(ev, ActionStart):
            self.run_tab.at_step(ev.index)
        if isinstance(ev, Abort):
            self.end_reason = ev.reason
            self.status_text = f"aborted ({self.end_reason}): bringing the rig to its safe state..."
        elif isinstance(ev, Pause):
            self.status_text = f"paused ({ev.reason}); press c to continue"
        elif isinstance(ev, Continue):
            self.status_text = f"running {self.run_id or ''}"
        if isinstance(ev, Interlock):
            self.status_text = f"INTERLOCK {ev.name}: {ev.message}"
            self.notify(f"interlock {ev.name}: {ev.message}", severity="error", timeout=10)
        self.run_tab.write_event(ev)
        if isinstance(ev, Pause | Continue | Abort):
            self.call_after_refresh(self._update_buttons)

    @while_shown
    def _show_prompt(self, message: str, choices: list[str], fut: concurrent.futures.Future[str]) -> None:
        self.prompt_open = True

        def answered(choice: str | None) -> None:
            self.prompt_open = False
            if not fut.done():
                fut.set_result(choice if choice is not None else choices[0])

        self.query_one("#tabs", TabbedContent).active = "run"
        self.push_screen(PromptScreen(message, choices), answered)

    @while_shown
    def _on_outcome(self, outcome: RunOutcome | None, error: str) -> None:
        self.status_text = plain_outcome(outcome, error, self.end_reason)
        if self.prompt_open and isinstance(self.screen, PromptScreen):
            self.pop_screen()
            self.prompt_open = False
        if outcome is not None:
            self.run_id, self.run_dir = outcome.run_id, outcome.run_dir
            if outcome.status == "completed":
                self.run_tab.show(Text(self.status_text), 100, summary_line(self.bridge.live))
                if not self.quitting:  # the results are what the technician wants to see next
                    self.query_one("#tabs", TabbedContent).active = "history"
        self._update_buttons()
        self.history.reload(select=self.run_id)
        if not self.quitting:
            if self.cfg.watch_rig:  # the rig is free again: back to watching it
                self.rig_watch.start()
            self.notify(self.status_text, severity="information" if outcome and outcome.status == "completed"
                        else "error", timeout=10)

    def action_pause(self) -> None:
        """Pause the run."""
        if self.bridge.pause():
            self.status_text = "pausing at the end of the current wait..."

    def action_continue_run(self) -> None:
        """Continue a paused run."""
        self.bridge.resume_run()

    def action_abort(self) -> None:
        """Abort the run after a confirmation."""
        if not self.bridge.active:
            return

        def confirmed(yes: bool | None) -> None:
            if yes and self.bridge.abort("the operator pressed Abort"):
                self.status_text = "aborting: bringing the rig to its safe state..."

        self.push_screen(ConfirmScreen(ABORT_QUESTION, yes="Abort run", no="Keep running"), confirmed)

    @on(Button.Pressed)
    @while_shown
    def _button(self, event: Button.Pressed) -> None:
        actions = {"start": self.action_start, "pause": self.action_pause, "continue": self.action_continue_run,
                   "abort": self.action_abort, "resume": self.action_resume_selected,
                   "certificate": self.action_certificate}
        fn = actions.get(event.button.id or "")
        if fn is not None:
            fn()

    # ------------------------------------------------------------------ live panel and history
    @while_shown
    def refresh_live(self) -> None:
        """Sample the run's or the watch's state for the Run and Rig tabs (only what changed is redrawn)."""
        self.query_one("#tabs")  # the widgets are still shown (see rig.tui.closing)
        b = self.bridge
        p = b.progress
        status, progress = self.status_text, None
        if b.active and p is not None:
            progress = round(p.fraction * 100, 1)
            state = "PAUSED" if p.status == "paused" else "running"
            status = (f"{state}  step {p.index}/{p.total}  elapsed {format_duration(p.elapsed)}"
                      f"  ETA {format_duration(p.eta)} (machine time)\n{self.status_text}")
        alarm = any(w in self.status_text for w in ("INTERLOCK", "aborted", "failed", "UNSAFE", "could not start"))
        live, source = self._live_source()
        self.run_tab.show(Text(status, style="bold red" if alarm else ""), progress, summary_line(live))
        self.rig_tab.show(live, self.instruments, source, b.scales)
        if b.active:
            self._update_buttons()

    def _live_source(self) -> tuple[LiveState, tuple[str, str]]:
        """What the panel shows: the run's readings while one is active, else the watch's; and the
        state of an instrument that is not in them."""
        if self.bridge.active:
            return self.bridge.live, (f"live from run {self.run_id or '(starting)'}", "not used by this run")
        if self.rig_watch.active:
            return self.rig_watch.live, ("live: the rig read-only, no run", "not connected")
        reason = "not connected: the rig is not watched" if not self.cfg.watch_rig else "not connected"
        return self.rig_watch.live, ("no run", reason)

    @while_shown
    def _poll_history(self) -> None:
        self.query_one("#tabs")  # the widgets are still shown (see rig.tui.closing)
        self.history.poll()

    def action_resume_selected(self) -> None:
        """Resume the highlighted interrupted run."""
        row = self.history.row
        if row is None or self.bridge.active or row.get("shown") != "interrupted":
            if row is not None and not self.bridge.active:
                self.notify(f"only an interrupted run can be resumed; this one is {row.get('shown')}")
            return
        run_dir = Path(row["directory"])
        try:
            plan, simulated = resumable(run_dir)
        except (DiagnosticError, OSError, ValueError) as exc:
            self.notify(f"cannot resume: {exc}", severity="error")
            return
        self._begin(plan)
        self.run_id, self.run_dir = row["id"], run_dir
        self.status_text = f"resuming {row['id']}"
        self.bridge.resume(run_dir, simulated=simulated, speed=self.cfg.speed if simulated else None)
        self._update_buttons()

    def action_certificate(self) -> None:
        """Make the certificate of the highlighted completed run, once the technician confirms it
        (a number is drawn that is never used again)."""
        row = self.history.row
        if row is None or self.bridge.active or row["status"] != "completed":
            return
        run_dir = Path(row["directory"])

        def confirmed(yes: bool | None) -> None:
            if yes:
                self.notify("making the certificate...")
                self._make_certificate(run_dir)

        question = certificate_question(self.history.view.index_path, row)
        self.push_screen(ConfirmScreen(question, yes="Issue certificate", no="Cancel"), confirmed)

    @work(thread=True, exclusive=True, group="certificate")
    def _make_certificate(self, run_dir: Path) -> None:
        from rig.certificate.issue import issue_certificate

        try:
            cert, paths = issue_certificate([run_dir])
        except Exception as exc:  # noqa: BLE001 - said in plain words, never a traceback
            self.call_from_thread(self.notify, f"no certificate: {str(exc).splitlines()[0]}", severity="error",
                                  timeout=10)
            return
        self.call_from_thread(self._certificate_made, cert.number, paths.get("pdf"), cert.reissue_of)

    @while_shown
    def _certificate_made(self, number: str, pdf: Path | None, reissue_of: str | None = None) -> None:
        again = f", {reissue_text(reissue_of)}" if reissue_of else ""
        self.notify(f"certificate {number}{again}: {pdf}", timeout=15)
        self.history.show_detail()

    # ------------------------------------------------------------------ app
    @on(TabbedContent.TabActivated)
    @while_shown
    def _tab_activated(self, event: TabbedContent.TabActivated) -> None:
        # focus follows the tab, so no key lands in a field of a hidden tab. Textual also moves the tab
        # to a widget that takes the focus: answering an activation that a later one has overtaken
        # would start the two chasing each other (procedures -> run -> procedures ..., seen in a real
        # terminal at the first prompt of a run: the app stopped answering keys)
        pane = event.pane
        if event.tabbed_content.active != (pane.id or ""):
            return
        target = {"procedures": "#proc-list", "run": "#steps", "history": "#runs"}.get(pane.id or "")
        if not target:
            self.set_focus(None)
            return
        widget = self.query_one(target)
        focused = widget.screen.focused
        if focused is not None and pane in focused.ancestors_with_self:
            return  # the focus is in this tab already
        widget.focus()

    def action_tab(self, tab: str) -> None:
        """Switch tab."""
        self.query_one("#tabs", TabbedContent).active = tab

    def action_leave_field(self) -> None:
        """Out of a form field, back to the procedure list (so the keys act on the app again)."""
        if isinstance(self.focused, Input):
            self.procedures.focus_list()

    def action_help(self) -> None:
        """Show the key bindings."""
        self.push_screen(HelpScreen())

    def action_quit_app(self) -> None:
        """Quit; while a run is active, ask, abort it and wait for the rig's safe state first."""
        if not self.bridge.active:
            self.exit(0)
            return

        def confirmed(yes: bool | None) -> None:
            if yes:
                self.quitting = True
                self.status_text = "aborting the run and waiting for the rig's safe state before quitting..."
                self.bridge.abort("the operator quit the TUI")
                self._wait_and_exit()

        self.push_screen(ConfirmScreen("A run is active. Abort it (heater off, table stopped) and quit?",
                                       yes="Abort and quit", no="Keep running"), confirmed)

    async def action_quit(self) -> None:
        """The command palette's Quit: the same safe quit as ``q``."""
        self.action_quit_app()

    def action_safe_quit(self) -> None:
        """Ctrl+Q / Ctrl+C: the safe quit, from a form field too (where ``q`` is a letter)."""
        self.action_quit_app()

    @work(thread=True, exclusive=True, group="quit")
    def _wait_and_exit(self) -> None:
        self.bridge.join()
        self.call_from_thread(self.exit, 0)

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        """Keys that type into a form field stay in the field."""
        typing = isinstance(self.focused, Input) and self.query_one("#tabs", TabbedContent).active == "procedures"
        if typing and action in {"start", "pause", "continue_run", "abort", "tab",
                                 "resume_selected", "certificate", "quit_app", "help"}:
            return False
        return True

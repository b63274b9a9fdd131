"""The technician's TUI: procedures, the run, the rig panel and the run history in one Textual app.

It runs the same engine as ``rig run`` (on a worker thread, see :mod:`rig.tui.bridge`) and the same
validation as ``rig validate`` (see :mod:`rig.tui.catalog`).
"""

from __future__ import annotations

import concurrent.futures
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from rich.text import Text
from textual import on, work
from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.css.query import NoMatches
from textual.widgets import (
    Button,
    DataTable,
    Footer,
    Header,
    Input,
    Label,
    ProgressBar,
    RichLog,
    Select,
    Sparkline,
    Static,
    TabbedContent,
    TabPane,
)

from rig.config import load_rig
from rig.engine.events import (
    Abort,
    ActionStart,
    Analysis,
    Answer,
    Continue,
    Error,
    Interlock,
    InterlockBlind,
    InterlockClear,
    InterlockSighted,
    JournalEvent,
    LinkLost,
    LinkRestored,
    Pause,
    Prompt,
    Recording,
    Repair,
    Resume,
    RunEnd,
    SafeState,
    SegmentStart,
    Stable,
)
from rig.engine.runstore import IndexUnavailable, RunIndex
from rig.engine.session import RunOutcome
from rig.kinds.registry import panels, safe_state_label
from rig.procedure import Plan
from rig.result_text import shown_results
from rig.run_files import check_resumable
from rig.tui.bridge import CHANNELS, RunBridge
from rig.tui.catalog import Catalog, ProcedureEntry
from rig.tui.closing import while_shown
from rig.tui.history_view import certificate_question, detail_lines, reissue_text, shown_status
from rig.tui.screens import ABORT_QUESTION, ConfirmScreen, HelpScreen, PromptScreen
from rig.units import format_duration
from rig.yaml_source import Diagnostic, DiagnosticError

T = TypeVar("T")

# journal events the run log shows, and how (the rest are counted, not shown: commands are many)
SHOWN: tuple[type[JournalEvent], ...] = (
    ActionStart, Prompt, Answer, Pause, Continue, Interlock, InterlockClear, Error, Abort, SafeState, RunEnd,
    Analysis, Stable, SegmentStart, Resume, Repair, Recording)


@dataclass
class TuiConfig:
    """Where things are and how a simulated run runs."""

    rig_path: Path
    sensors_path: Path
    procedures_dir: Path
    runs_dir: Path
    simulated: bool
    speed: float | None
    seed: int = 0


def describe(ev: JournalEvent) -> Text:
    """One journal event as a log line, in plain words; trips and failures in red."""
    t = ev.utc[11:19]
    style = ""
    match ev:
        case ActionStart():
            msg = f"step {ev.index}: {ev.description or ev.kind}"
        case Prompt():
            msg, style = f"asks: {ev.message}", "yellow"
        case Answer():
            msg = f"answered: {ev.answer}"
        case Pause():
            msg, style = f"PAUSED ({ev.reason})", "yellow"
        case Continue():
            msg = "continued"
        case Interlock():
            msg, style = f"INTERLOCK {ev.name}: {ev.message} -> {ev.reaction}", "bold red"
        case InterlockClear():
            msg, style = f"interlock {ev.name} cleared", "green"
        case LinkLost():
            msg, style = f"LINK LOST {ev.instrument}: {ev.reason}", "red"
        case LinkRestored():
            msg, style = f"link {ev.instrument} back after {ev.outage_s:.1f} s", "green"
        case InterlockBlind():
            msg, style = f"INTERLOCKS BLIND: no reading of {ev.instrument} for {', '.join(ev.interlocks)}", "bold red"
        case InterlockSighted():
            msg, style = f"reading of {ev.instrument} again, after {ev.blind_s:.1f} s without", "green"
        case Error():
            msg, style = f"ERROR: {ev.message}", "bold red"
        case Abort():
            msg, style = f"ABORTED: {ev.reason}", "bold red"
        case SafeState():
            msg, style = f"safe state: {safe_state_label(ev.action)} (confirmed)", "green"
        case RunEnd():
            msg = f"run {ev.status}" + (f": {ev.message}" if ev.message else "")
            style = "bold green" if ev.status == "completed" else "bold red"
        case Analysis():
            res = ev.result or {}
            shown = shown_results(res, str(res.get("channel") or res.get("channels") or ""))
            msg = f"analysis {ev.method}: {ev.status}" + "".join(f" - {s.text()}" for s in shown)
            if ev.status == "failed":
                msg, style = msg + f" ({ev.message})", "red"
        case Stable():
            msg = f"temperature stable at {ev.setpoint} degC"
        case SegmentStart():
            msg = f"recording {ev.label}"
        case Recording():
            msg = f"recorded {ev.frames} frames, {ev.dropped} dropped"
        case _:
            msg = ev.event
    return Text(f"{t} {msg}", style=style)


def plain_outcome(outcome: RunOutcome | None, error: str, reason: str = "") -> str:
    """How the run ended, for the status line (``reason``: the journal's abort reason)."""
    if outcome is None:
        return f"The run could not start: {error}"
    words = {"completed": "Run completed.", "aborted": "Run aborted", "failed": "Run failed",
             "unsafe": "Run ended UNSAFE - check the rig"}
    text = words.get(outcome.status, f"Run {outcome.status}")
    if outcome.message:
        text += f": {outcome.message}"
    elif reason and outcome.status != "completed":
        text += f": {reason}"
    elif outcome.status != "completed":
        text += "."
    return text


class SixcalApp(App[int]):
    """The rig at a glance; see :data:`rig.tui.screens.KEYS` for the keys."""

    TITLE = "Sixcal rig"
    CSS = """
    Screen { layout: vertical; }
    TabbedContent { height: 1fr; }
    #proc-list { width: 40; height: 1fr; }
    #proc-form { width: 1fr; height: 1fr; padding: 0 1; }
    #proc-form Input { margin-bottom: 1; }
    .param-label { color: $text-muted; margin-top: 0; }
    #proc-errors { color: $error; height: auto; }
    #proc-ok { color: $success; height: auto; }
    #start { margin-top: 1; }
    #run-status { height: auto; }
    #run-main { height: 1fr; }
    #steps { width: 34; height: 1fr; overflow-x: hidden; }
    #journal { width: 1fr; height: 1fr; overflow-x: hidden; margin-left: 1; }
    #run-buttons { height: 3; }
    #run-buttons Button { margin: 0 1 0 0; min-width: 12; }
    #rig-summary { height: 1; color: $text-muted; }
    #rig-readings { height: auto; }
    .trace-row { height: 1; }
    .trace-label { width: 26; }
    .trace-row Sparkline { width: 1fr; }
    #runs { height: 1fr; }
    #run-detail { height: auto; max-height: 9; }
    #history-buttons { height: 3; }
    #history-buttons Button { margin: 0 1 0 0; }
    .interlock { color: $error; text-style: bold; }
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
        self.instruments = list(rig.instruments)
        self.entries: list[ProcedureEntry] = []
        self.selected: ProcedureEntry | None = None
        self.plan: Plan | None = None
        self.diagnostics: list[Diagnostic] = []
        self.sensor: str | None = None
        self.run_id: str | None = None
        self.run_dir: Path | None = None
        self.run_plan: Plan | None = None
        self.status_text = "no run"
        self.events: list[JournalEvent] = []  # every journal event shown to the app, for tests too
        self.prompt_open = False
        self.quitting = False
        self.bridge = RunBridge(post=self._post, on_event=self._on_event, on_outcome=self._on_outcome,
                                show_prompt=self._show_prompt, on_started=self._on_started, instruments=panels(rig))
        self._last_step = 0
        self.end_reason = ""
        self._shown: dict[str, Any] = {}  # what each live widget shows now
        self._run_row: dict[str, Any] | None = None  # the History row under the cursor
        self._index_problem: str | None = None  # why the run index could not be read (damaged, locked)

    # ------------------------------------------------------------------ layout
    def compose(self) -> ComposeResult:
        yield Header()
        with TabbedContent(initial="procedures", id="tabs"):
            with TabPane("1 Procedures", id="procedures"), Horizontal():
                yield DataTable(id="proc-list", cursor_type="row", zebra_stripes=True)
                # the form scrolls to the field that has the focus; as a stop of its own in the Tab order it
                # only took keys a technician meant for the first field
                with VerticalScroll(id="proc-form", can_focus=False):
                    yield Static("", id="proc-title")
                    yield Label("sensor", classes="param-label")
                    yield Select(self.catalog.sensors(), id="sensor", allow_blank=False,
                                 prompt="sensor", compact=True) if self.catalog.sensors() else Static(
                        f"[red]{self.catalog.inventory_error or 'no sensors'}[/red]")
                    yield Vertical(id="params")
                    yield Static("", id="proc-errors", markup=False)
                    yield Static("", id="proc-ok")
                    yield Button("Start (s)", id="start", variant="success", disabled=True)
            with TabPane("2 Run", id="run"):
                yield Static("no run", id="run-status", markup=False)
                yield ProgressBar(total=100, show_eta=False, id="progress")
                yield Static("", id="rig-summary", markup=False)
                with Horizontal(id="run-main"):
                    yield DataTable(id="steps", cursor_type="row")
                    yield RichLog(id="journal", wrap=True, max_lines=2000, markup=False)
                with Horizontal(id="run-buttons"):
                    yield Button("Pause (p)", id="pause", variant="warning", disabled=True)
                    yield Button("Continue (c)", id="continue", variant="primary", disabled=True)
                    yield Button("Abort (a)", id="abort", variant="error", disabled=True)
            with TabPane("3 Rig", id="rig"):
                with VerticalScroll():
                    yield Static("", id="rig-readings")
                    for ch in CHANNELS:
                        with Horizontal(classes="trace-row"):
                            yield Static(ch, id=f"trace-label-{ch}", classes="trace-label", markup=False)
                            yield Sparkline([], id=f"trace-{ch}")
            with TabPane("4 History", id="history"):
                yield DataTable(id="runs", cursor_type="row", zebra_stripes=True)
                yield Static("", id="run-detail", markup=False)
                with Horizontal(id="history-buttons"):
                    yield Button("Resume (r)", id="resume", disabled=True)
                    yield Button("Certificate (m)", id="certificate", disabled=True)
        yield Footer()

    async def on_mount(self) -> None:
        """Fill the procedure list, the history and the panels; sample live state a few times a second."""
        self.sub_title = f"{'simulated rig' if self.cfg.simulated else 'rig'} {self.cfg.rig_path.name}" + (
            f", {self.cfg.speed:g}x" if self.cfg.simulated and self.cfg.speed else "")
        table = self.query_one("#proc-list", DataTable)
        table.add_column("procedure", width=26)
        table.add_column("ETA", width=8)
        steps = self.query_one("#steps", DataTable)
        steps.add_columns("#", "step")
        runs = self.query_one("#runs", DataTable)
        runs.add_columns("run", "status", "started")
        sensors = self.catalog.sensors()
        self.sensor = "0083" if any(s == "0083" for _, s in sensors) else (sensors[0][1] if sensors else None)
        if self.sensor and sensors:
            self.query_one("#sensor", Select).value = self.sensor
        self.bridge.scales = self._scales()
        self.reload_procedures()
        if self.entries:
            await self.select_procedure(self.entries[0])
        self.reload_history()
        self.query_one("#proc-list", DataTable).focus()
        self.refresh_live()
        self.set_interval(0.25, self.refresh_live)

    # ------------------------------------------------------------------ procedures
    def reload_procedures(self) -> None:
        """List the procedures with their ETA for the chosen sensor."""
        self.entries = self.catalog.entries(self.sensor)
        table = self.query_one("#proc-list", DataTable)
        table.clear()
        for e in self.entries:
            table.add_row(Text(f"{e.name[:26]}\n{e.title[:26]}"), e.eta_text, key=str(e.path),
                          height=2)

    @on(DataTable.RowHighlighted, "#proc-list")
    @while_shown
    async def _proc_highlighted(self, event: DataTable.RowHighlighted) -> None:
        key = event.row_key.value
        entry = next((e for e in self.entries if str(e.path) == key), None)
        if entry is not None and entry is not self.selected:
            await self.select_procedure(entry)

    async def select_procedure(self, entry: ProcedureEntry) -> None:
        """Show ``entry``'s parameters as a form with their defaults."""
        self.selected = entry
        self.query_one("#proc-title", Static).update(f"[b]{entry.title}[/b]  [dim]{entry.path.name}[/dim]")
        box = self.query_one("#params", Vertical)
        # the old fields must be gone before the new ones (same ids) arrive
        await box.remove_children()
        widgets = []
        for p in entry.params:
            unit = f" [{p.unit_hint}]" if p.unit_hint else ""
            choices = f" one of {', '.join(p.choices)}" if p.choices else ""
            widgets.append(Label(f"{p.name}{unit}: {p.help}{choices}", classes="param-label", markup=False))
            widgets.append(Input(value=p.default, placeholder=p.default, id=f"param-{p.name}", compact=True))
        if not widgets:
            widgets.append(Label("(no parameters)", classes="param-label"))
        await box.mount_all(widgets)
        self.revalidate(values={p.name: p.default for p in entry.params})

    def form_values(self) -> dict[str, str]:
        """Form fields that differ from their defaults (as ``--set`` would give them)."""
        out: dict[str, str] = {}
        if self.selected is None:
            return out
        for p in self.selected.params:
            try:
                v = self.query_one(f"#param-{p.name}", Input).value.strip()
            except Exception:  # noqa: BLE001 - the form is being rebuilt
                continue
            if v != p.default:
                out[p.name] = v
        return out

    def revalidate(self, values: dict[str, str] | None = None) -> None:
        """Resolve the plan for the form as it is now; Start only while it is valid."""
        if self.selected is None:
            return
        values = self.form_values() if values is None else {
            k: v for k, v in values.items() if v != next(p.default for p in self.selected.params if p.name == k)}
        self.plan, self.diagnostics = self.catalog.validate(self.selected.path, self.sensor, values)
        names = list(values)
        lines = []
        for d in self.diagnostics:
            line = str(d)
            if d.mark.file == "--set" and 0 < d.mark.line <= len(names):
                line += f"   (field '{names[d.mark.line - 1]}')"
            lines.append(line)
        self.query_one("#proc-errors", Static).update("\n".join(lines))
        ok = self.query_one("#proc-ok", Static)
        if self.plan is not None:
            prompts = sum(1 for a in self.plan.actions if a.is_operator)
            ok.update(f"valid: {self.plan.last_index} steps, ETA {format_duration(self.plan.total_duration)}"
                      f" machine time" + (f", {prompts} operator prompt(s)" if prompts else ""))
        else:
            ok.update("")
        self._update_buttons()

    @on(Input.Changed)
    @while_shown
    def _param_changed(self, event: Input.Changed) -> None:
        if (event.input.id or "").startswith("param-"):
            self.revalidate()

    @on(Select.Changed, "#sensor")
    @while_shown
    def _sensor_changed(self, event: Select.Changed) -> None:
        if isinstance(event.value, str) and event.value != self.sensor:
            self.sensor = event.value
            if not self.bridge.active:  # the traces' units and 'nc' channels follow the chosen unit
                self.bridge.scales = self._scales()
            self.revalidate()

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
        paused = bool(engine is not None and engine.paused)
        self.query_one("#start", Button).disabled = self.plan is None or active
        self.query_one("#pause", Button).disabled = not active or paused
        self.query_one("#continue", Button).disabled = not active or not paused
        self.query_one("#abort", Button).disabled = not active
        self._update_history_buttons()

    def action_start(self) -> None:
        """Start the selected procedure (only with a valid plan and no run active)."""
        if self.plan is None or self.bridge.active or self.sensor is None:
            if self.plan is None:
                self.notify("the plan is not valid: see the errors", severity="error")
            return
        self._begin(self.plan)
        self.bridge.start(self.plan, rig_path=self.cfg.rig_path, sensors_path=self.cfg.sensors_path,
                          sensor=self.sensor, runs_dir=self.cfg.runs_dir, simulated=self.cfg.simulated,
                          speed=self.cfg.speed, seed=self.cfg.seed)
        self._update_buttons()

    def _begin(self, plan: Plan, start_after: int = 0) -> None:
        self.run_plan, self.events, self._last_step = plan, [], start_after
        self.end_reason = ""
        self.bridge.scales = self._scales()
        self.run_id = self.run_dir = None
        self.status_text = f"starting {plan.procedure} on sensor {plan.sensor or self.sensor}..."
        steps = self.query_one("#steps", DataTable)
        steps.clear()
        for a in plan.actions:
            steps.add_row(str(a.index), (a.description or a.kind)[:60], key=str(a.index))
        self.query_one("#journal", RichLog).clear()
        self._set("progress", 0)
        self.query_one("#tabs", TabbedContent).active = "run"

    def _scales(self) -> dict[str, float | None]:
        inv = self.catalog.inventory
        if inv is None or self.sensor is None:
            return {}
        try:
            spec = inv.get(self.sensor)
        except KeyError:
            return {}
        return {c: (inv.scale_factor(spec, c) if spec.is_connected(c) else None) for c in CHANNELS}

    @while_shown
    def _on_started(self, run_id: str, run_dir: Path) -> None:
        self.run_id, self.run_dir = run_id, run_dir
        self.status_text = f"running {run_id}"
        self.reload_history()

    @while_shown
    def _on_event(self, ev: JournalEvent) -> None:
        self.events.append(ev)
        if isinstance(ev, ActionStart):
            self._last_step = ev.index
            steps = self.query_one("#steps", DataTable)
            if 0 < self._last_step <= steps.row_count:
                steps.move_cursor(row=self._last_step - 1)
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
        if isinstance(ev, SHOWN):
            self.query_one("#journal", RichLog).write(describe(ev))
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
                self._set("progress", 100)
                if not self.quitting:  # the results are what the technician wants to see next
                    self.query_one("#tabs", TabbedContent).active = "history"
        self._update_buttons()
        self.reload_history(select=self.run_id)
        if not self.quitting:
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

    # ------------------------------------------------------------------ live panel
    @while_shown
    def refresh_live(self) -> None:
        """Sample the bridge's state: progress, rig readings, traces. Only what changed is redrawn
        (an idle TUI must not keep a core busy)."""
        b, live = self.bridge, self.bridge.live
        p = b.progress
        status = self.status_text
        if b.active and p is not None:
            self._set("progress", round(p.fraction * 100, 1))
            state = "PAUSED" if p.status == "paused" else "running"
            status = (f"{state}  step {p.index}/{p.total}  elapsed {format_duration(p.elapsed)}"
                      f"  ETA {format_duration(p.eta)} (machine time)\n{self.status_text}")
        alarm = any(w in self.status_text for w in ("INTERLOCK", "aborted", "failed", "UNSAFE", "could not start"))
        self._set("run-status", Text(status, style="bold red" if alarm else ""))
        self._set("rig-summary", self._summary())
        self._set("rig-readings", self._readings())
        for ch in CHANNELS:
            trace = list(live.traces[ch])
            scale = b.scales.get(ch, 0)
            unit = "rad/s" if ch.startswith("HJ") else "m/s2"
            if scale is None:
                text = f"{ch} nc"
            elif trace:
                text = f"{ch} {trace[-1]:+.3e} {unit}"
            else:
                text = f"{ch} -"
            self._set(f"trace-label-{ch}", text)
            self._set(f"trace-{ch}", trace)
        if b.active:
            self._update_buttons()

    def _set(self, widget_id: str, value: Any) -> None:
        if self._shown.get(widget_id) == value:
            return
        self._shown[widget_id] = value
        try:
            w = self.query_one(f"#{widget_id}")
        except NoMatches:  # the app is closing
            return
        if isinstance(w, Sparkline):
            w.data = value
        elif isinstance(w, ProgressBar):
            w.update(total=100, progress=value)
        elif isinstance(w, Static):
            w.update(value)

    @staticmethod
    def _fmt(v: float | None, fmt: str, unit: str) -> str:
        return "-" if v is None else f"{v:{fmt}} {unit}"

    def _summary(self) -> str:
        live = self.bridge.live
        briefs = [brief for panel in live.instruments.values() if (brief := panel.brief())]
        return " | ".join([*briefs, f"IMU {self._fmt(live.frame_rate, '.0f', 'Hz')} drop {live.dropped}"])

    def _readings(self) -> str:
        live, b = self.bridge.live, self.bridge
        state = "run active" if b.active else "no run (last known values)"
        states = {name: "not connected" for name in self.instruments} | live.connected
        conn = ", ".join(f"{k}: {v}" for k, v in states.items()) or "none configured"
        return "\n".join([
            f"[b]{state}[/b]",
            f"instruments   {conn}",
            *(f"{panel.label:<13} {panel.line()}" for panel in live.instruments.values()),
            f"recording     {self._fmt(live.frame_rate, '.1f', 'frames/s')}  frames {live.frames}  dropped {live.dropped}",
            "channel traces (physical units, mean of each batch):",
        ])

    # ------------------------------------------------------------------ history and results
    def _index(self) -> RunIndex | None:
        path = self.cfg.runs_dir / "index.sqlite"
        return RunIndex(path) if path.is_file() else None

    def _read_index(self, read: Callable[[RunIndex], T], default: T) -> T:
        """``read(index)``, or ``default`` when there is no index or it cannot be read (then said in
        the run detail, e.g. "runs/index.sqlite is damaged: ... (rig runs --repair rebuilds it ...)")."""
        idx = self._index()
        if idx is None:
            return default
        try:
            return read(idx)
        except IndexUnavailable as exc:
            self._index_problem = str(exc)
            return default

    def reload_history(self, select: str | None = None) -> None:
        """The past runs of the index, newest first."""
        table = self.query_one("#runs", DataTable)
        table.clear()
        self._index_problem = None
        rows = list(reversed(self._read_index(lambda idx: idx.runs(), [])))
        active = self.run_id if self.bridge.active else None
        for r in rows:
            status = r["shown"] = shown_status(r, active)
            style = {"completed": "green", "aborted": "yellow", "failed": "red", "unsafe": "bold red",
                     "interrupted": "bold yellow"}.get(status, "")
            table.add_row(r["id"], Text(status, style=style), (r["started"] or "")[:19], key=r["id"])
        if select is not None and any(r["id"] == select for r in rows):
            table.move_cursor(row=next(i for i, r in enumerate(rows) if r["id"] == select))
        self._show_run_detail()

    def _selected_run(self) -> dict[str, Any] | None:
        return self._run_row

    def _read_selected_run(self) -> dict[str, Any] | None:
        table = self.query_one("#runs", DataTable)
        if table.row_count == 0:
            return None
        try:
            key = table.coordinate_to_cell_key(table.cursor_coordinate).row_key.value
        except Exception:  # noqa: BLE001 - no row under the cursor
            return None
        return self._read_index(lambda idx: idx.run(str(key)), None) if key else None

    @on(DataTable.RowHighlighted, "#runs")
    @while_shown
    def _run_highlighted(self, event: DataTable.RowHighlighted | None) -> None:
        self._show_run_detail()

    @while_shown
    def _show_run_detail(self) -> None:
        row = self._run_row = self._read_selected_run()
        detail = self.query_one("#run-detail", Static)
        if row is None:
            empty = f"no runs in {self.cfg.runs_dir}/index.sqlite yet" if self._index() is None else ""
            detail.update(self._index_problem or empty)
            self._update_history_buttons()
            return
        row["shown"] = shown_status(row, self.run_id if self.bridge.active else None)
        lines = detail_lines(row, self._read_index(lambda idx: idx.results(row["id"]), []))
        detail.update("\n".join(lines))
        self._update_history_buttons()

    @while_shown
    def _update_history_buttons(self) -> None:
        row = self._selected_run()
        active = self.bridge.active
        self.query_one("#resume", Button).disabled = active or row is None or row.get("shown") != "interrupted"
        self.query_one("#certificate", Button).disabled = active or row is None or row["status"] != "completed"

    def action_resume_selected(self) -> None:
        """Resume the highlighted interrupted run."""
        row = self._selected_run()
        if row is None or self.bridge.active or row.get("shown") != "interrupted":
            if row is not None and not self.bridge.active:
                self.notify(f"only an interrupted run can be resumed; this one is {row.get('shown')}")
            return
        run_dir = Path(row["directory"])
        try:
            plan = check_resumable(run_dir).plan
            simulated = load_rig(run_dir / "rig.yaml").simulated
        except (DiagnosticError, OSError, ValueError) as exc:
            self.notify(f"cannot resume: {exc}", severity="error")
            return
        self.sensor = row["sensor"]
        self._begin(plan)
        self.run_id, self.run_dir = row["id"], run_dir
        self.status_text = f"resuming {row['id']}"
        self.bridge.resume(run_dir, simulated=simulated, speed=self.cfg.speed if simulated else None)
        self._update_buttons()

    def action_certificate(self) -> None:
        """Make the certificate of the highlighted completed run, once the technician confirms it
        (a number is drawn that is never used again)."""
        row = self._selected_run()
        if row is None or self.bridge.active or row["status"] != "completed":
            return
        run_dir = Path(row["directory"])

        def confirmed(yes: bool | None) -> None:
            if yes:
                self.notify("making the certificate...")
                self._make_certificate(run_dir)

        question = certificate_question(self.cfg.runs_dir / "index.sqlite", row)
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
        self._show_run_detail()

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
            self.query_one("#proc-list", DataTable).focus()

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

"""The Procedures tab: the procedure library with ETAs, and the selected one's parameters as a form
checked as it is typed (the words of ``rig validate``)."""

from __future__ import annotations

from rich.text import Text
from textual import on
from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.message import Message
from textual.widgets import Button, DataTable, Input, Label, Select, Static

from rig.procedure import Plan
from rig.tui.catalog import Catalog, ProcedureEntry
from rig.units import format_duration
from rig.yaml_source import Diagnostic

PREFERRED_SENSOR = "0083"  # the unit of the paper, picked first when the inventory has it


class ProceduresTab(Horizontal):
    """The list on the left, the form on the right; Start is pressed here (the app starts the run)."""

    DEFAULT_CSS = """
    ProceduresTab { height: 1fr; }
    ProceduresTab #proc-list { width: 40; height: 1fr; }
    ProceduresTab #proc-form { width: 1fr; height: 1fr; padding: 0 1; }
    ProceduresTab #params { height: auto; }
    ProceduresTab #proc-form Input { margin-bottom: 1; }
    ProceduresTab .param-label { width: 1fr; height: auto; color: $text-muted; }
    ProceduresTab #proc-errors { color: $error; height: auto; }
    ProceduresTab #proc-ok { color: $success; height: auto; }
    ProceduresTab #start { margin-top: 1; }
    """

    class PlanChanged(Message):
        """The form's plan was resolved again (``plan`` None: not valid)."""

        def __init__(self, plan: Plan | None) -> None:
            super().__init__()
            self.plan = plan

    class SensorChanged(Message):
        """Another sensor was chosen."""

        def __init__(self, sensor: str) -> None:
            super().__init__()
            self.sensor = sensor

    def __init__(self, catalog: Catalog, *, id: str | None = None) -> None:  # noqa: A002 - Textual's name
        super().__init__(id=id)
        self.catalog = catalog
        self.entries: list[ProcedureEntry] = []
        self.selected: ProcedureEntry | None = None
        self.plan: Plan | None = None
        self.diagnostics: list[Diagnostic] = []
        sensors = catalog.sensors()
        self.sensor: str | None = PREFERRED_SENSOR if any(s == PREFERRED_SENSOR for _, s in sensors) else (
            sensors[0][1] if sensors else None)
        self.busy = False  # a run is active: Start is off

    def compose(self) -> ComposeResult:
        yield DataTable(id="proc-list", cursor_type="row", zebra_stripes=True)
        # the form scrolls to the field that has the focus; as a stop of its own in the Tab order it
        # only took keys a technician meant for the first field
        with VerticalScroll(id="proc-form", can_focus=False):
            yield Static("", id="proc-title")
            yield Label("sensor", classes="param-label")
            sensors = self.catalog.sensors()
            if sensors:
                yield Select(sensors, id="sensor", allow_blank=False, prompt="sensor", compact=True,
                             value=self.sensor)
            else:
                yield Static(f"[red]{self.catalog.inventory_error or 'no sensors'}[/red]")
            yield Vertical(id="params")
            yield Static("", id="proc-errors", markup=False)
            yield Static("", id="proc-ok")
            yield Button("Start (s)", id="start", variant="success", disabled=True)

    def on_mount(self) -> None:
        """The list's columns."""
        table = self.query_one("#proc-list", DataTable)
        table.add_column("procedure", width=25)
        table.add_column("ETA", width=8)

    async def load(self) -> None:
        """The library with its ETAs, the first procedure's form (the app awaits it before it takes keys)."""
        self.reload()
        if self.entries:
            await self.select_procedure(self.entries[0])

    def reload(self) -> None:
        """List the procedures with their ETA for the chosen sensor."""
        self.entries = self.catalog.entries(self.sensor)
        table = self.query_one("#proc-list", DataTable)
        table.clear()
        for e in self.entries:
            table.add_row(Text(f"{e.name[:25]}\n{e.title[:25]}"), e.eta_text, key=str(e.path), height=2)

    @on(DataTable.RowHighlighted, "#proc-list")
    async def _highlighted(self, event: DataTable.RowHighlighted) -> None:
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
        widgets: list[Label | Input] = []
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
            fields = self.query(f"#param-{p.name}").results(Input)
            field = next(fields, None)
            if field is None:  # the form is being rebuilt
                continue
            v = field.value.strip()
            if v != p.default:
                out[p.name] = v
        return out

    def revalidate(self, values: dict[str, str] | None = None) -> None:
        """Resolve the plan for the form as it is now; Start only while it is valid."""
        if self.selected is None:
            return
        defaults = {p.name: p.default for p in self.selected.params}
        values = self.form_values() if values is None else {k: v for k, v in values.items() if v != defaults.get(k)}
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
        self.set_busy(self.busy)
        self.post_message(self.PlanChanged(self.plan))

    def set_busy(self, busy: bool) -> None:
        """Start is on only with a valid plan and no run active."""
        self.busy = busy
        self.query_one("#start", Button).disabled = self.plan is None or busy

    def focus_list(self) -> None:
        """The procedure list takes the keys."""
        self.query_one("#proc-list", DataTable).focus()

    @on(Input.Changed)
    def _param_changed(self, event: Input.Changed) -> None:
        if (event.input.id or "").startswith("param-"):
            self.revalidate()

    @on(Input.Submitted)
    def _param_submitted(self, event: Input.Submitted) -> None:
        # Enter in a field moves on, as Tab does (and so brings the next field into view)
        self.screen.focus_next()

    @on(Select.Changed, "#sensor")
    def _sensor_changed(self, event: Select.Changed) -> None:
        if isinstance(event.value, str) and event.value != self.sensor:
            self.sensor = event.value
            self.revalidate()
            self.post_message(self.SensorChanged(event.value))

"""What the TUI's procedure screen shows: the procedures, their parameters, and the plan or its errors.

Validation goes through :func:`rig.procedure.from_files.resolve_files`, the resolver ``rig validate`` uses, so
the messages (``file:line:column: ...``, ``--set:N:1: ...`` for a form value) are the same words.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from rig.config import SensorInventory, load_sensors
from rig.procedure import Plan
from rig.procedure.from_files import resolve_files
from rig.units import format_duration
from rig.yaml_source import Diagnostic, DiagnosticError, load_yaml

CHANNELS = ("HJX", "HJY", "HJZ", "HNX", "HNY", "HNZ")

# the unit a parameter of each type is given in (shown beside the field)
TYPE_UNITS = {
    "duration": "s, min, h",
    "temperature": "degC",
    "temperature_difference": "K",
    "length": "mm, um, m",
    "angle": "deg, rad",
    "int": "",
    "float": "",
    "channel": "HJX..HNZ",
}


@dataclass
class ParamField:
    """One parameter of a procedure as a form field."""

    name: str
    type: str
    default: str
    help: str = ""
    choices: list[str] = field(default_factory=list)

    @property
    def unit_hint(self) -> str:
        """What the value is given in."""
        return TYPE_UNITS.get(self.type, "")


@dataclass
class ProcedureEntry:
    """A procedure file with what its listing shows."""

    path: Path
    name: str
    title: str
    params: list[ParamField]
    eta: float | None = None  # machine time with the defaults, None if it does not resolve
    problem: str = ""  # the first error with the defaults

    @property
    def eta_text(self) -> str:
        """The ETA as the list shows it."""
        return format_duration(self.eta) if self.eta is not None else "invalid"


def _text(v: object) -> str:
    if v is None:
        return ""
    if isinstance(v, list):
        return ",".join(str(x) for x in v)
    return str(v)


def read_params(path: Path) -> tuple[str, str, list[ParamField]]:
    """Name, title and parameters of a procedure file (empty when it cannot be read: validation
    then says why)."""
    try:
        doc = load_yaml(path)
    except DiagnosticError:
        return path.stem, "", []
    data = doc.data if isinstance(doc.data, dict) else {}
    params: list[ParamField] = []
    raw = data.get("parameters") or {}
    if isinstance(raw, dict):
        for name, spec in raw.items():
            spec = spec if isinstance(spec, dict) else {}
            params.append(ParamField(name=str(name), type=str(spec.get("type", "str")),
                                     default=_text(spec.get("default")), help=str(spec.get("help", "")),
                                     choices=[_text(c) for c in spec.get("choices") or []]))
    return str(data.get("procedure", path.stem)), str(data.get("title", "")), params


_ENTRY_CACHE: dict[tuple[object, ...], ProcedureEntry] = {}


def _mtime(path: Path) -> int:
    try:
        return path.stat().st_mtime_ns
    except OSError:
        return -1


class Catalog:
    """Procedures of one directory, resolved against one rig and sensor inventory."""

    def __init__(self, procedures_dir: Path, rig_path: Path, sensors_path: Path) -> None:
        self.procedures_dir = procedures_dir
        self.rig_path = rig_path
        self.sensors_path = sensors_path
        self.inventory: SensorInventory | None = None
        self.inventory_error = ""
        try:
            self.inventory = load_sensors(sensors_path)
        except DiagnosticError as exc:
            self.inventory_error = str(exc.diagnostics[0]) if exc.diagnostics else str(exc)

    def sensors(self) -> list[tuple[str, str]]:
        """(label, serial) for the picker; the label names the unit's 'nc' channels."""
        if self.inventory is None:
            return []
        out = []
        for s in self.inventory.sensors:
            nc = [c for c in CHANNELS if not s.is_connected(c)]
            out.append((f"{s.serial}" + (f"  ({', '.join(nc)} nc)" if nc else ""), s.serial))
        return out

    def entries(self, sensor: str | None) -> list[ProcedureEntry]:
        """Every procedure file with its title and ETA at its defaults."""
        return [self._entry(path, sensor) for path in sorted(self.procedures_dir.glob("*.yaml"))]

    def _entry(self, path: Path, sensor: str | None) -> ProcedureEntry:
        # resolving every procedure takes a while: the listing is kept until a file involved changes
        # (includes are not tracked; Start always resolves the plan afresh)
        # the path as given is in the key too: the entry keeps it, and messages name files by it
        key = (str(path), str(path.resolve()), _mtime(path), str(self.rig_path), _mtime(self.rig_path),
               str(self.sensors_path), _mtime(self.sensors_path), sensor)
        if key in _ENTRY_CACHE:
            return _ENTRY_CACHE[key]
        name, title, params = read_params(path)
        entry = ProcedureEntry(path=path, name=name, title=title or name, params=params)
        plan, diags = self.validate(path, sensor, {})
        if plan is not None:
            entry.eta = plan.total_duration
        elif diags:
            entry.problem = str(diags[0])
        _ENTRY_CACHE[key] = entry
        return entry

    def validate(self, path: Path, sensor: str | None, values: dict[str, str]) -> tuple[Plan | None, list[Diagnostic]]:
        """The plan for ``values`` (parameter name -> text, as ``--set`` takes it), or every error."""
        try:
            plan, _ = resolve_files(path, self.rig_path, sensors=self.sensors_path, sensor=sensor,
                                    overrides=[f"{k}={v}" for k, v in values.items()])
        except DiagnosticError as exc:
            return None, list(exc.diagnostics)
        return plan, []

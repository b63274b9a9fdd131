"""The ``rig batch`` file: a list of runs (procedure, sensor, overrides), validated with file:line:column."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from drivers.virtual_time import MIN_SPEED
from rig.yaml_source import Diagnostic, DiagnosticError, load_yaml, pydantic_diagnostics


class BatchRun(BaseModel):
    """One entry of a batch file."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    procedure: str
    sensor: str
    set: dict[str, str | int | float | bool] = {}
    rig: str | None = None
    speed: float | None = Field(None, ge=MIN_SPEED)  # as rig run's --speed
    answers: str | None = None  # an answers file for this run's prompts (else the batch's --answers/--yes)

    @field_validator("sensor", mode="before")
    @classmethod
    def _serial(cls, v: Any) -> Any:
        # an unquoted serial such as 110 is read by YAML as a number; the serial is its text
        return str(v) if isinstance(v, int) and not isinstance(v, bool) else v


def load_batch(path: Path) -> list[dict[str, Any]]:
    """The runs of a batch file, with procedure paths relative to the file when not found as given."""
    doc = load_yaml(path)
    items = doc.data.get("runs") if isinstance(doc.data, dict) else doc.data
    if not isinstance(items, list) or not items:
        raise DiagnosticError([Diagnostic(doc.mark(()), "a batch file is a list of runs (procedure, sensor, set)")])
    errors: list[Diagnostic] = []
    out: list[dict[str, Any]] = []
    base = ("runs",) if isinstance(doc.data, dict) else ()
    for i, item in enumerate(items):
        loc = (*base, i)
        if not isinstance(item, dict) or "procedure" not in item or "sensor" not in item:
            errors.append(Diagnostic(doc.mark(loc), "each run needs 'procedure' and 'sensor'"))
            continue
        try:
            run = BatchRun.model_validate(item)
        except ValidationError as exc:
            errors.extend(pydantic_diagnostics(doc, exc, loc))
            continue
        out.append({
            "procedure": _beside(Path(run.procedure), path),
            "sensor": run.sensor,
            "set": [f"{k}={v}" for k, v in run.set.items()],
            "rig": Path(run.rig) if run.rig is not None else None,
            "speed": run.speed,
            "answers": _beside(Path(run.answers), path) if run.answers is not None else None,
            "mark": doc.mark(loc),  # where the entry is, for its errors
        })
    if errors:
        raise DiagnosticError(errors)
    return out


def _beside(p: Path, batch_file: Path) -> Path:
    # a path is taken as given when it exists, else relative to the batch file
    return p if p.is_absolute() or p.exists() else batch_file.parent / p


__all__ = ["BatchRun", "load_batch"]

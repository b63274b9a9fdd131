"""The state of one procedure resolution and what every part of it shares: the diagnostics it collects
(each at its ``file:line:column``), the limits that stop it, and the actions it emits."""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import date
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from rig.config import RigConfig, SensorSpec
from rig.kinds.base import InstrumentState
from rig.limits import InputLimits
from rig.procedure.plan import Action
from rig.yaml_source import Diagnostic, Loc, Mark, SourceDoc, pydantic_diagnostics

MAX_DIAGNOSTICS = 200


class Skip(Exception):
    """This step cannot be resolved (the error is already recorded, or was, where a parameter failed)."""


class Stop(Exception):
    """A limit was hit: resolution ends here (the error is already recorded)."""


@dataclass
class Resolution:
    """One procedure being resolved against one rig and one sensor."""

    rig: RigConfig
    rig_doc: SourceDoc | None
    sensor: SensorSpec | None
    today: date
    diagnostics: list[Diagnostic] = field(default_factory=list)
    actions: list[Action] = field(default_factory=list)
    states: dict[str, InstrumentState] = field(default_factory=dict)  # each instrument's expected state
    stack: list[Path] = field(default_factory=list)
    references_used: dict[str, Mark] = field(default_factory=dict)
    segments: list[str] = field(default_factory=list)
    roots: list[Path] = field(default_factory=list)  # the folders an include may reach
    includes: int = 0
    visited: int = 0

    @property
    def limits(self) -> InputLimits:
        return self.rig.limits

    def error(self, mark: Mark, message: str) -> None:
        d = Diagnostic(mark, message)
        if d in self.diagnostics[-20:]:  # a loop repeating one mistake reports it once
            return
        self.diagnostics.append(d)
        if len(self.diagnostics) >= MAX_DIAGNOSTICS:
            self.diagnostics.append(Diagnostic(mark, f"stopping after {MAX_DIAGNOSTICS} errors"))
            raise Stop

    def spend(self, mark: Mark) -> None:
        """Count one unit of unrolling work; a plan that grows without bound stops here."""
        self.visited += 1
        if self.visited > self.limits.max_plan_steps:
            self.error(mark, f"plan too large: more than {self.limits.max_plan_steps} steps after unrolling "
                       "repeat, for_each and include (limits.max_plan_steps in the rig file)")
            raise Stop

    def emit(self, doc: SourceDoc, loc: Loc, kind: str, **kw: Any) -> None:
        last = self.actions[-1] if self.actions else None
        self.actions.append(
            Action(
                index=last.index + last.rows if last is not None else 1,
                kind=kind,
                source=str(doc.mark(loc)),
                segments=list(self.segments),
                **kw,
            )
        )

    def validate_args(self, model: type[BaseModel], doc: SourceDoc, loc: Loc, body: Any) -> BaseModel | None:
        try:
            return model.model_validate(body if body is not None else {})
        except ValidationError as exc:
            self.diagnostics.extend(pydantic_diagnostics(doc, exc, loc))
            return None

    def check_channel(self, doc: SourceDoc, loc: Loc, channel: str | None) -> None:
        if channel is None or self.sensor is None:
            return
        if not self.sensor.is_connected(channel):
            self.error(
                doc.mark(loc),
                f"channel {channel} is 'nc' (not connected) on sensor {self.sensor.serial}",
            )


def short(text: str, n: int = 80) -> str:
    """A value as shown in a message: long ones are cut (a message must not carry a whole file)."""
    return text if len(text) <= n else text[: n - 3] + "..."

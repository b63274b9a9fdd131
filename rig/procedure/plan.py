"""The Plan: a flat, fully resolved list of concrete actions, each with its expected duration.

Each action carries its arguments as a typed model (the instrument kind's planned arguments, or one
of the plain actions' below) and, for an instrument action, the state its instrument is expected to
be in afterwards: the planner works it out once, and resume brings the rig back to it. A labelled
``record`` is one action; ``rig validate`` shows it as the three steps it makes (the segment opens,
the record, the segment closes), and the action's ``index`` is the first of them.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import (
    BaseModel,
    SerializeAsAny,
    SerializerFunctionWrapHandler,
    ValidationInfo,
    WrapValidator,
    model_serializer,
    model_validator,
)

from rig.kinds.base import InstrumentState, NoPlannedArgs, PlannedArgs
from rig.kinds.registry import KINDS
from rig.names import slug
from rig.units import format_duration


# ----------------------------------------------------------------------------- the plain actions' arguments
class WaitArgs(PlannedArgs):
    """``wait``: clock seconds."""

    duration: float


class RecordArgs(PlannedArgs):
    """``record``: clock seconds; with a label, the window is a segment."""

    duration: float
    label: str | None = None


class SegmentArgs(PlannedArgs):
    """``segment_start`` / ``segment_end`` of a ``segment`` block."""

    label: str


class MountArgs(PlannedArgs):
    """The set-up a prompt declares (the simulated rig mounts its sensor so)."""

    setup: str
    axis: str
    position: int
    heading_deg: float = 0.0
    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    face: str | None = None


class PromptArgs(PlannedArgs):
    """``prompt``: the instruction, its answers, and the set-up it declares."""

    message: str
    choices: list[str]
    mount: MountArgs | None = None


class AnalyzeArgs(PlannedArgs):
    """``analyze``: the method and what it runs on (canonical units)."""

    method: str
    channel: str | None = None
    channels: list[str] | None = None
    segments: str | None = None
    pool: bool = False
    setup: str | None = None
    angle_rad: float | None = None
    height: float | None = None
    name: str | None = None
    # a method's further parameters (its parameter model's fields that are not fields here), canonical
    params: dict[str, Any] = {}

    @model_serializer(mode="wrap")
    def _without_empty_params(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        # a plan whose methods take no further parameter is written as it always was
        out: dict[str, Any] = handler(self)
        if not out.get("params"):
            out.pop("params", None)
        return out

    @classmethod
    def of_step(cls, common: dict[str, Any], own: dict[str, Any]) -> AnalyzeArgs:
        """From a step's common fields and its method's own parameters (validated, canonical): the
        parameters that are fields here stay fields, a method's further ones go in ``params``."""
        return cls(**common, **{k: v for k, v in own.items() if k in cls.model_fields},
                   params={k: v for k, v in own.items() if k not in cls.model_fields})

    @property
    def result_name(self) -> str:
        """The name of its ``results/<name>.json``: ``name``, else method, channel and segments."""
        return self.name or "-".join(
            x for x in (self.method, self.channel, slug(self.segments) if self.segments else None) if x)


PLAIN_ARGS: dict[str, type[PlannedArgs]] = {
    "wait": WaitArgs,
    "record": RecordArgs,
    "prompt": PromptArgs,
    "segment_start": SegmentArgs,
    "segment_end": SegmentArgs,
    "analyze": AnalyzeArgs,
}


def args_model(kind: str | None, instrument_kind: str | None) -> type[PlannedArgs] | None:
    """The model of an action's arguments: its instrument kind's, or the plain action's."""
    if instrument_kind is not None:
        k = KINDS.get(instrument_kind)
        spec = k.actions.get(str(kind).partition(".")[2]) if k is not None else None
        return spec.planned if spec is not None else None
    return PLAIN_ARGS.get(str(kind))


def _args_by_kind(value: Any, handler: Any, info: ValidationInfo) -> Any:
    if isinstance(value, dict):
        model = args_model(info.data.get("kind"), info.data.get("instrument_kind"))
        if model is not None:
            return model.model_validate(value)
    return handler(value)


def _state_by_kind(value: Any, handler: Any) -> Any:
    if isinstance(value, dict):
        k = KINDS.get(str(value.get("kind")))
        if k is not None and k.state_model is not None:
            return k.state_model.model_validate(value)
    return handler(value)


class Action(BaseModel):
    """One concrete thing the engine does."""

    index: int  # 1-based, as printed (a labelled record takes three numbers: see ``rows``)
    kind: str  # 'table.step', 'wait', 'record', 'prompt', 'segment_start', 'segment_end', 'analyze', ...
    instrument: str | None = None
    instrument_kind: str | None = None  # the instrument's kind ('step_table'): whose arguments these are
    args: Annotated[SerializeAsAny[PlannedArgs], WrapValidator(_args_by_kind)] = NoPlannedArgs()
    duration: float = 0.0  # expected, clock seconds
    source: str  # file:line:column of the step in its procedure file
    segments: list[str] = []  # labels of the segments open during this action
    description: str = ""
    resume: str = "continue"
    # the instrument's expected state after this action (instrument actions of kinds with a state)
    state: Annotated[SerializeAsAny[InstrumentState] | None, WrapValidator(_state_by_kind)] = None

    @model_validator(mode="before")
    @classmethod
    def _instrument_kind(cls, data: Any) -> Any:
        # a plan written before actions named their instrument's kind: the action name tells it
        # (no two kinds share one)
        if isinstance(data, dict) and data.get("instrument") and not data.get("instrument_kind"):
            name = str(data.get("kind", "")).partition(".")[2]
            owners = [k.name for k in KINDS.values() if name in k.actions]
            if len(owners) == 1:
                data = {**data, "instrument_kind": owners[0]}
        return data

    @property
    def is_operator(self) -> bool:
        """True for actions that wait for a person."""
        return self.kind == "prompt"

    @property
    def label(self) -> str | None:
        """The segment a labelled record is."""
        return self.args.label if isinstance(self.args, RecordArgs) else None

    @property
    def rows(self) -> int:
        """How many numbered steps ``rig validate`` shows for it: 3 for a labelled record, else 1."""
        return 3 if self.label else 1


def _merge_labelled_records(actions: list[Any]) -> list[Any]:
    """A plan written when a labelled record was three actions (segment_start, record, segment_end): one."""
    out: list[Any] = []
    i = 0
    while i < len(actions):
        a = actions[i]
        if (i + 2 < len(actions) and all(isinstance(x, dict) for x in actions[i:i + 3])
                and a.get("kind") == "segment_start" and actions[i + 1].get("kind") == "record"
                and actions[i + 2].get("kind") == "segment_end"):
            label = (a.get("args") or {}).get("label")
            rec = actions[i + 1]
            if label is not None and (rec.get("args") or {}).get("label") == label == (
                    actions[i + 2].get("args") or {}).get("label"):
                out.append({**rec, "index": a.get("index", rec.get("index"))})
                i += 3
                continue
        out.append(a)
        i += 1
    return out


class Plan(BaseModel):
    """A procedure resolved against one rig and one sensor."""

    procedure: str
    title: str = ""
    revision: str = "1"
    source: str
    rig: str
    sensor: str | None = None
    parameters: dict[str, str] = {}
    requires: list[str] = []
    references: list[str] = []
    actions: list[Action]

    @model_validator(mode="before")
    @classmethod
    def _old_records(cls, data: Any) -> Any:
        if isinstance(data, dict) and isinstance(data.get("actions"), list):
            data = {**data, "actions": _merge_labelled_records(data["actions"])}
        return data

    @model_validator(mode="after")
    def _legacy_states(self) -> Plan:
        # a plan written before actions kept their instrument's expected state: derived once here
        # from the planned arguments, so that resuming such a run still restores the rig
        if any(a.state is not None for a in self.actions):
            return self
        states: dict[str, InstrumentState] = {}
        for a in self.actions:
            k = KINDS.get(a.instrument_kind or "")
            if a.instrument is None or k is None or k.legacy_state is None:
                continue
            state = k.legacy_state(states.get(a.instrument), a.kind.partition(".")[2], a.args)
            if state is not None:
                states[a.instrument] = a.state = state
        return self

    @property
    def total_duration(self) -> float:
        """Expected duration of the whole plan (operator time not counted)."""
        return sum(a.duration for a in self.actions)

    @property
    def last_index(self) -> int:
        """The number of the plan's last step (its step count, as ``rig validate`` numbers them)."""
        return self.actions[-1].index + self.actions[-1].rows - 1 if self.actions else 0

    def next_after(self, index: int) -> Action | None:
        """The first action after step ``index`` (None when the plan is done)."""
        return next((a for a in self.actions if a.index > index), None)

    def remaining_after(self, index: int) -> float:
        """Expected duration of the actions after the 1-based ``index``."""
        return sum(a.duration for a in self.actions if a.index > index)

    def render(self) -> str:
        """The numbered plan with a duration per step and the total ETA, as ``rig validate`` prints it."""
        head = f"Procedure {self.procedure} rev {self.revision}"
        if self.title:
            head += f" - {self.title}"
        lines = [head, f"  file:   {self.source}", f"  rig:    {self.rig}", f"  sensor: {self.sensor or '(none given)'}"]
        if self.parameters:
            lines.append("  parameters: " + ", ".join(f"{k}={v}" for k, v in self.parameters.items()))
        lines.append("")
        lines.append(f"{'#':>5}  {'action':<24} {'duration':>9} {'at':>9}  details")
        elapsed = 0.0

        def row(index: int, kind: str, duration: float, description: str) -> None:
            lines.append(
                f"{index:>5}  {kind:<24} {format_duration(duration):>9} {format_duration(elapsed):>9}  {description}"
            )

        for a in self.actions:
            label = a.label
            if label:
                row(a.index, "segment_start", 0.0, label)
                row(a.index + 1, a.kind, a.duration, a.description)
                elapsed += a.duration
                row(a.index + 2, "segment_end", 0.0, label)
                continue
            row(a.index, a.kind, a.duration, a.description)
            elapsed += a.duration
        prompts = sum(1 for a in self.actions if a.is_operator)
        steps = self.last_index
        tail = f"Total: {steps} steps, ETA {format_duration(self.total_duration)}"
        if prompts:
            tail += f" (plus operator time at {prompts} prompt{'s' if prompts != 1 else ''})"
        lines += ["", tail]
        return "\n".join(lines)

"""What a procedure file may say: its header, parameter types, and the plain actions' arguments.

Every action has a pydantic model for its arguments; quantities are parsed with units (a bare
number where a unit is needed is an error). Instrument actions (``table.step``, ...) and the
reference equipment they rely on belong to their instrument kind (rig/kinds/).
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator

from analysis.faces import FACES
from rig.config import CHANNELS, PositiveDuration, StepDuration
from rig.methods.parameters import NoParameters
from rig.methods.registry import CERTIFICATE_STEP, METHODS
from rig.names import label_problem, name_problem
from rig.units import Quantity, UnitError, parse_quantity

PARAM_TYPES = (
    "int", "float", "str", "bool", "channel",
    "duration", "length", "temperature", "temperature_difference", "angle", "frequency",
)
QUANTITY_TYPES = {"duration", "length", "temperature", "temperature_difference", "angle", "frequency"}


class Strict(BaseModel):
    """Unknown keys are errors in procedure files too."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class ParameterSpec(Strict):
    """A declared procedure parameter: type, default, allowed values, help text, and where the file's
    default departs from the reference method (the paper), that method's value: a certificate lists a
    run whose value differs from it as a deviation from the reference method."""

    type: str = "str"
    default: Any = None
    reference: Any = None
    choices: list[Any] | None = Field(None, min_length=1)
    min: float | None = None
    max: float | None = None
    help: str = ""

    @field_validator("type")
    @classmethod
    def _type(cls, v: str) -> str:
        base = v[5:-1] if v.startswith("list[") and v.endswith("]") else v
        if base not in PARAM_TYPES:
            raise ValueError(f"unknown parameter type '{v}' (types: {', '.join(PARAM_TYPES)}, list[...])")
        return v


class ProcedureFile(Strict):
    """The top level of a procedure file."""

    procedure: str
    title: str = ""
    revision: int | str = 1
    description: str = ""
    parameters: dict[str, ParameterSpec] = {}
    requires: list[str] = []
    steps: list[Any] = Field(min_length=1)

    @field_validator("procedure")
    @classmethod
    def _name(cls, v: str) -> str:
        if (problem := name_problem(v)) is not None:
            raise ValueError(f"{problem} (the procedure's name is part of its runs' directory names)")
        return v


def check_label(label: str) -> str:
    """A segment label as a validator: its patterns name result files (see rig/names.py)."""
    if (problem := label_problem(label)) is not None:
        raise ValueError(problem)
    return label


def convert_parameter(spec: ParameterSpec, raw: Any, *, from_text: bool) -> Any:
    """Convert a parameter value to its declared type; ``from_text`` for ``--set k=v`` strings."""
    kind = spec.type
    if kind.startswith("list["):
        inner = ParameterSpec(type=kind[5:-1])
        items = raw
        if from_text and isinstance(raw, str):
            text = raw.strip()
            if text.startswith("[") and text.endswith("]"):  # the YAML flow form, as in the procedure file
                text = text[1:-1]
            items = [x.strip() for x in text.split(",") if x.strip()]
        if not isinstance(items, list):
            raise ValueError(f"expected a list of {inner.type}, got {raw!r}")
        return [convert_parameter(inner, x, from_text=from_text) for x in items]
    value: Any
    if kind in QUANTITY_TYPES:
        try:
            value = parse_quantity(raw, kind)
        except UnitError as exc:
            raise ValueError(str(exc)) from None
    elif kind == "int":
        if isinstance(raw, bool) or not (isinstance(raw, int) or (from_text and str(raw).strip().lstrip("-").isdigit())):
            raise ValueError(f"expected a whole number, got {raw!r}")
        value = int(raw)
    elif kind == "float":
        try:
            if isinstance(raw, bool) or (isinstance(raw, str) and not from_text):
                raise ValueError
            value = float(raw)
        except (TypeError, ValueError):
            raise ValueError(f"expected a number, got {raw!r}") from None
    elif kind == "bool":
        if isinstance(raw, bool):
            value = raw
        elif from_text and str(raw).lower() in {"true", "yes", "1", "false", "no", "0"}:
            value = str(raw).lower() in {"true", "yes", "1"}
        else:
            raise ValueError(f"expected true or false, got {raw!r}")
    elif kind == "channel":
        if raw not in CHANNELS:
            raise ValueError(f"unknown channel {raw!r} (channels: {', '.join(CHANNELS)})")
        value = raw
    else:
        value = str(raw)
    if spec.choices is not None:
        allowed = [convert_parameter(ParameterSpec(type=kind), c, from_text=False) for c in spec.choices]
        if value not in allowed:
            raise ValueError(f"{raw!r} is not one of {', '.join(map(str, spec.choices))}")
    number = value.value if isinstance(value, Quantity) else value
    if isinstance(number, int | float) and not isinstance(number, bool):
        if spec.min is not None and number < spec.min:
            raise ValueError(f"{raw!r} is below the minimum {spec.min:g}")
        if spec.max is not None and number > spec.max:
            raise ValueError(f"{raw!r} is above the maximum {spec.max:g}")
    return value


# ----------------------------------------------------------------------------- plain action arguments
class Wait(Strict):
    """Wait (the IMU keeps recording)."""

    duration: StepDuration


class Record(Strict):
    """Record for ``duration``; with ``label``, the window is a segment."""

    duration: PositiveDuration
    label: str | None = None

    @field_validator("label")
    @classmethod
    def _label(cls, v: str | None) -> str | None:
        return None if v is None else check_label(v)


class Mount(Strict):
    """How the operator mounts the sensor (the simulator follows it)."""

    # tilt_lever / tilt_direct: on the tilt bridge; vertical: standing on the step table; pier: level on the
    # pier by a heading (the earth references)
    setup: Literal["tilt_lever", "tilt_direct", "vertical", "pier"] = "tilt_lever"
    axis: str = "HJY"
    position: Literal[1, 2] = 1
    heading_deg: float = 0.0
    roll_deg: float = 0.0  # turned about its X axis (90: on its side), for multi-position recordings
    pitch_deg: float = 0.0  # then about its Y axis (-90: X up)
    # the axis that points up, on the pier: sets roll and pitch (see analysis/orientations.py)
    face: Literal["Zup", "Zdown", "Yup", "Ydown", "Xup", "Xdown"] | None = None

    @model_validator(mode="after")
    def _face(self) -> Mount:
        if self.face is not None:
            if self.roll_deg or self.pitch_deg:
                raise ValueError("give either face or roll_deg/pitch_deg, not both")
            self.roll_deg, self.pitch_deg = FACES[self.face]
        return self

    @field_validator("axis")
    @classmethod
    def _axis(cls, v: str) -> str:
        if v not in CHANNELS:
            raise ValueError(f"unknown channel {v!r} (channels: {', '.join(CHANNELS)})")
        return v


class Prompt(Strict):
    """An operator instruction, answered with one of ``choices``."""

    message: str
    choices: list[str] = Field(["continue", "abort"], min_length=1)
    mount: Mount | None = None


#: the step fields every method shares; the rest of an ``analyze`` step is the method's own parameters
ANALYZE_COMMON = ("method", "channel", "channels", "segments", "name")


class Analyze(Strict):
    """Run an analysis on the run's data (selected by segment label pattern): a method of the registry
    (rig/methods/registry.py) or ``certificate``. The keys beyond the common ones are the method's own
    parameters, validated by its parameter model (:meth:`parameters`)."""

    model_config = ConfigDict(extra="allow", allow_inf_nan=False)

    method: str
    channel: str | None = None
    channels: list[str] | None = None
    segments: str | None = None
    name: str | None = None

    @field_validator("method")
    @classmethod
    def _method(cls, v: str) -> str:
        if v != CERTIFICATE_STEP and v not in METHODS:
            raise ValueError(f"unknown analysis method {v!r} (methods: {', '.join([*METHODS, CERTIFICATE_STEP])})")
        return v

    @field_validator("channel")
    @classmethod
    def _channel(cls, v: str | None, info: ValidationInfo) -> str | None:
        if v is None:
            return v
        if v not in CHANNELS:
            raise ValueError(f"unknown channel {v!r} (channels: {', '.join(CHANNELS)})")
        spec = METHODS.get(info.data.get("method", ""))
        if spec is not None and not spec.channels:
            raise ValueError(f"analysis {spec.name!r} takes no channel: it reads the channels it needs")
        if spec is not None and not spec.takes_channel(v):
            raise ValueError(f"analysis {spec.name!r} needs {spec.channels_what} ({', '.join(spec.channels)}), got {v}")
        return v

    @field_validator("channels")
    @classmethod
    def _channels(cls, v: list[str] | None) -> list[str] | None:
        for c in v or []:
            if c not in CHANNELS:
                raise ValueError(f"unknown channel {c!r} (channels: {', '.join(CHANNELS)})")
        return v

    @field_validator("name")
    @classmethod
    def _name(cls, v: str | None) -> str | None:
        if v is not None and (problem := name_problem(v)) is not None:
            raise ValueError(f"{problem} (it names the file results/<name>.json)")
        return v

    def parameter_model(self) -> type[BaseModel]:
        """The model of the step's own parameters (the keys beyond the common ones): its method's."""
        return NoParameters if self.method == CERTIFICATE_STEP else METHODS[self.method].parameter_model()


PLAIN_ACTIONS = ("wait", "record", "prompt", "segment", "repeat", "for_each", "analyze", "include")
STEP_OPTIONS = ("resume", "name")
RESUME_RULES = ("continue", "redo", "resoak")

"""The parameter models of the analysis methods: what an ``analyze`` step may say beyond its method,
channel(s), segments and name. Unknown keys are errors, as everywhere in a procedure file."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict

from rig.config import PositiveLength


class Parameters(BaseModel):
    """Base of a method's parameters."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class NoParameters(Parameters):
    """A method that takes no parameter of its own."""


class TiltParameters(Parameters):
    """The tilt set-up: ``lever`` (the rolling lever, section 2.1; the default) or ``direct`` (the bridge
    on the table, the temperature set-up of section 2.4), whose angle comes from the rig file's
    geometry; or an explicit angle per step, taken as exact."""

    setup: Literal["lever", "direct"] | None = None
    angle_rad: float | None = None


class StepParameters(Parameters):
    """The table displacement (default: the rig file's accelerometer step)."""

    height: PositiveLength | None = None


class RecordingParameters(Parameters):
    """``pool``: one analysis of every recording the segments match (different labels: temperatures or
    conditions); without it each recording is analysed apart."""

    pool: bool = False

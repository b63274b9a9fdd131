"""The field types of the configuration models: quantities written with units, stored in canonical units.

A rig file or the sensor inventory writes ``2 s``, ``0.5 mm`` or ``15 degC``; these annotated types
parse them (see :mod:`rig.units`) and refuse the values outside their bounds where they are written.
:class:`Strict` is the base of every configuration model.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict

from rig.units import CANONICAL, parse_quantity


def _q(dimension: str, *, gt: float | None = None, ge: float | None = None, le: float | None = None) -> Any:
    """Parse a quantity of ``dimension`` and check it against bounds given in the canonical unit."""

    def parse(v: Any) -> float:
        q = parse_quantity(v, dimension)
        unit = CANONICAL[dimension]
        if gt is not None and not q.value > gt:
            raise ValueError(f"must be more than {gt:g} {unit}, got '{q}'")
        if ge is not None and not q.value >= ge:
            raise ValueError(f"must be at least {ge:g} {unit}, got '{q}'")
        if le is not None and not q.value <= le:
            raise ValueError(f"must be at most {le:g} {unit}, got '{q}'")
        return q.value

    return BeforeValidator(parse)


# One step of a procedure lasts at most a year: longer is a typo, and sums of such stay finite.
MAX_STEP_SECONDS = 366 * 86400.0

Duration = Annotated[float, _q("duration")]
Length = Annotated[float, _q("length")]
Temperature = Annotated[float, _q("temperature")]
TemperatureDifference = Annotated[float, _q("temperature_difference")]
Frequency = Annotated[float, _q("frequency")]
Speed = Annotated[float, _q("speed")]
Acceleration = Annotated[float, _q("acceleration")]
# the non-physical values (a zero bridge, a negative wait) refused where they are written
PositiveDuration = Annotated[float, _q("duration", gt=0, le=MAX_STEP_SECONDS)]
StepDuration = Annotated[float, _q("duration", ge=0, le=MAX_STEP_SECONDS)]
PositiveLength = Annotated[float, _q("length", gt=0)]
NonNegativeLength = Annotated[float, _q("length", ge=0)]
PositiveTemperatureDifference = Annotated[float, _q("temperature_difference", gt=0)]
PositiveFrequency = Annotated[float, _q("frequency", gt=0)]
PositiveSpeed = Annotated[float, _q("speed", gt=0)]
NonNegativeAcceleration = Annotated[float, _q("acceleration", ge=0)]
NonNegativeDataSize = Annotated[float, _q("data_size", ge=0)]
NonNegativeAngle = Annotated[float, _q("angle", ge=0, le=math.pi / 2)]
NonNegativeAngularRate = Annotated[float, _q("angular_rate", ge=0)]
NonNegativeAngularRateDrift = Annotated[float, _q("angular_rate_drift", ge=0)]
NonNegativeAccelerationDrift = Annotated[float, _q("acceleration_drift", ge=0)]
NonNegativeTempco = Annotated[float, _q("temperature_coefficient", ge=0)]
# the physical range of the units the rig sees: -273.15 degC is absolute zero
PlausibleTemperature = Annotated[float, _q("temperature", ge=-273.15, le=1000.0)]
# surface gravity on Earth lies between 9.76 and 9.84 m/s²; the band leaves room for odd sites
EarthGravity = Annotated[float, _q("acceleration", ge=9.7, le=9.9)]


class Strict(BaseModel):
    """Base for config models: unknown keys are errors (a typo must not pass silently)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

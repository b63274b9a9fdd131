"""Where the rig stands and what its geometry and references are: the site, the tilt and step table
geometry with its tolerances, and the reference standards traced on the certificate."""

from __future__ import annotations

import math
from datetime import date

from pydantic import Field, model_validator

from rig.config_types import (
    EarthGravity,
    NonNegativeAcceleration,
    NonNegativeAngle,
    NonNegativeLength,
    PlausibleTemperature,
    PositiveLength,
    Strict,
)


class Site(Strict):
    """Where the rig stands: the earth-rotation and gravity references depend on it."""

    name: str
    latitude_deg: float = Field(ge=-90, le=90)
    longitude_deg: float = Field(ge=-180, le=180)
    height_m: float = Field(ge=-500.0, le=9000.0)  # the Dead Sea shore to above Everest
    gravity: EarthGravity
    gravity_source: str = ""
    gravity_uncertainty: NonNegativeAcceleration = 1e-5  # half-width of a rectangular distribution
    ambient: PlausibleTemperature = 15.0
    # tolerances (rectangular half-widths) of what the earth references rely on: the surveyed
    # latitude, the pier's heading mark, and how level the sensor is set on the pier (spirit level)
    latitude_tolerance: NonNegativeAngle = math.radians(0.01)
    heading_tolerance: NonNegativeAngle = math.radians(0.5)
    levelling_tolerance: NonNegativeAngle = math.radians(0.1)
    placement_tolerance: NonNegativeAngle = math.radians(0.5)  # a placement's turn from the mark's heading


class TemperatureSetup(Strict):
    """The alternative tilt set-up for temperature tests: bridge directly on the table.

    Its input angle is θ = arcsin(a·h/L) with this set-up's lever factor (1: the bridge rests on the
    table itself) and the geometry's step and bridge: 2.46914e-3 rad for the paper's rig, whose
    "2.47e-3 ± 3.29e-6 rad" is that angle rounded, with the gauge's and the bridge's half-widths
    combined. ``angle_rad`` and ``angle_uncertainty_rad`` of older rig files are read but not used
    (the rounded 2.47e-3 biased every sweep scale factor by −3.5e-4).
    """

    description: str = ""
    lever_factor: float = Field(1.0, gt=0, le=1)
    lever_factor_tolerance: float = Field(0.0, ge=0)
    angle_rad: float | None = Field(None, gt=0, lt=1.5708)
    angle_uncertainty_rad: float | None = Field(None, ge=0)


class Geometry(Strict):
    """Tilt and step table geometry (section 2.1 and 2.2 of the paper)."""

    lever_factor: float = Field(1.0 / 3.0, gt=0, le=1)
    lever_factor_tolerance: float = Field(0.0, ge=0)  # rectangular half-width
    bridge_length: PositiveLength = 0.405
    bridge_length_tolerance: NonNegativeLength = 0.5e-3  # rectangular half-width
    tilt_step: PositiveLength = 1e-3
    gauge_tolerance: NonNegativeLength = 0.0005e-3  # rectangular half-width of every stroke (the gauge)
    # the stroke's own variation from move to move (σ): random per step, so in the steps' Type A
    step_repeatability: NonNegativeLength = 0.0
    accelerometer_step: PositiveLength = 0.662e-3
    # how far a placement of the sensor on the bridge may be turned from the tilt axis (rectangular):
    # the sensing axis then sees θ·cos α, a one-sided error, and the other axes sin α of the tilt
    alignment_tolerance: NonNegativeAngle = 1e-4
    temperature_setup: TemperatureSetup = TemperatureSetup()
    #: where each tolerance comes from (field name -> text), for the budgets; a tolerance of zero
    #: needs a reason here (DESIGN: "a line with zero uncertainty needs a reason in the rig file")
    sources: dict[str, str] = {}

    @model_validator(mode="after")
    def _tilt_possible(self) -> Geometry:
        if self.lever_factor * self.tilt_step >= self.bridge_length:
            raise ValueError("lever_factor × tilt_step must be shorter than bridge_length (θ = arcsin(a·h/L))")
        return self

    @property
    def tilt_angle_rad(self) -> float:
        """θ = arcsin(a·h/L) for one tilt step (8.23e-4 rad for the paper's rig)."""
        return math.asin(self.lever_factor * self.tilt_step / self.bridge_length)

    @property
    def temperature_angle_rad(self) -> float:
        """θ = arcsin(a·h/L) of the temperature set-up (2.46914e-3 rad for the paper's rig)."""
        return math.asin(self.temperature_setup.lever_factor * self.tilt_step / self.bridge_length)


class ReferenceEquipment(Strict):
    """A reference standard with its own calibration (traceability on the certificate)."""

    description: str
    serial: str = ""
    certificate: str = ""
    calibrated: date | None = None
    calibration_due: date
    uncertainty: str = ""

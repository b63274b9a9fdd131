"""Result models of the calibration analyses (tilt table, step table, earth rotation, gravity).

Every result carries its value, standard deviation, number of observations, the per-observation values,
its GUM budget under ``uncertainty`` and, optionally, the arrays a figure needs under ``figure`` (left
out of the CLI's JSON unless asked for, because they are large).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import BaseModel, Field

from analysis.uncertainty import UncertaintyBudget


class Window(BaseModel):
    """A quiet (flat) window used for a step, UNIX seconds, and the level measured in it."""

    start: float
    end: float
    n: int
    level: float  # mean integrated signal: count·s (tilt) or count·s² (step table)


class StepValue(BaseModel):
    """One table movement and, when it could be measured, its step height and scale factor."""

    index: int  # order of the movement in the analysed data
    piece: int  # contiguous piece it lies in
    time: float  # UNIX seconds of the detection peak (rate peak / velocity peak)
    time_iso: str
    sign: int  # direction of the movement: +1 or -1
    height: float | None  # signed step height (after − before), count·s or count·s²
    scale_factor: float | None  # |height| / input, always positive
    accepted: bool
    reason: str | None = None  # why it was not used
    motion_start: float
    motion_end: float
    peak: float  # signed peak of the detection signal (counts, or count·s for the velocity)
    before: Window | None = None
    after: Window | None = None


class Trace(BaseModel):
    """A decimated time series for a figure: value i is at ``start + i·dt``."""

    label: str
    unit: str
    start: float
    dt: float
    values: list[float]

    @classmethod
    def from_array(
        cls, label: str, unit: str, start: float, fs: float, data: np.ndarray, max_points: int = 4000
    ) -> Trace:
        """Block-average ``data`` (sampled at ``fs``) down to at most ``max_points`` values."""
        q = max(1, -(-len(data) // max_points))
        m = len(data) // q
        blocks = data[: m * q].reshape(m, q).mean(axis=1) if q > 1 else data
        # a block mean belongs to the middle of its block
        return cls(label=label, unit=unit, start=start + (q - 1) / (2.0 * fs), dt=q / fs,
                   values=[float(v) for v in blocks])


class StepFigure(BaseModel):
    """What a step-calibration figure needs: the integrated signal per piece (decimated).

    Flats, peaks and step heights are in ``steps``.
    """

    traces: list[Trace]


class StepCalibrationResult(BaseModel):
    """Scale factor from table steps (FOG tilt table or accelerometer step table)."""

    method: Literal["tilt", "step"]
    channel: str
    scale_factor: float  # mean of the accepted per-step scale factors
    std: float | None  # sample standard deviation (ddof = 1) of the per-step values
    n_steps: int  # accepted steps
    n_rejected: int  # movements found but not measured or rejected (see ``steps[].reason``)
    unit: str
    input_value: float  # θ in rad, or the displacement in m
    input_unit: str
    height_unit: str
    mean_abs_height: float
    scale_factor_positive: float | None = None  # mean over the +1 steps only (asymmetry check)
    scale_factor_negative: float | None = None
    n_positive: int = 0
    n_negative: int = 0
    sampling_rates: list[float]
    steps: list[StepValue]
    uncertainty: UncertaintyBudget
    parameters: dict[str, float | int | str | None] = Field(default_factory=dict)
    notes: list[str] = Field(default_factory=list)
    figure: StepFigure | None = None


class SectionScaleFactor(BaseModel):
    """A scale factor averaged over equal sections of a quiet recording."""

    scale_factor: float
    std: float | None
    n_sections: int
    reference: float  # the input the sections are compared with (rad/s or m/s²)
    reference_unit: str
    values: list[float]  # per-section scale factors
    uncertainty: UncertaintyBudget | None  # None: indicative (the bias is neither separated nor bounded)
    indicative: str | None = None  # why no uncertainty is stated


class SectionFigure(BaseModel):
    """Per-section means (counts) and section start times, for a figure."""

    section_start: list[float]
    means: dict[str, list[float]]


class EarthRotationResult(BaseModel):
    """FOG scale factors against the earth's rotation, per section (paper section 2.1)."""

    vertical: SectionScaleFactor
    horizontal: SectionScaleFactor
    total: SectionScaleFactor
    n_sections: int
    section_points: int
    section_s: float
    latitude_deg: float
    earth_rate: float
    channels: dict[str, str]  # role -> channel code: x, y (horizontal), z (vertical)
    unit: str = "counts/(rad/s)"
    parameters: dict[str, float | int | str | None] = Field(default_factory=dict)
    notes: list[str] = Field(default_factory=list)
    figure: SectionFigure | None = None


class GravityResult(BaseModel):
    """Accelerometer scale factor against local gravity, per section (paper section 2.2)."""

    channel: str
    scale_factor: float
    std: float | None
    n_sections: int
    section_points: int
    section_s: float
    g: float
    unit: str = "counts/(m/s²)"
    values: list[float]
    uncertainty: UncertaintyBudget | None  # None: indicative (the bias is neither separated nor bounded)
    indicative: str | None = None
    parameters: dict[str, float | int | str | None] = Field(default_factory=dict)
    notes: list[str] = Field(default_factory=list)
    figure: SectionFigure | None = None

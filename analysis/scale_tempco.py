"""The temperature coefficient of a scale factor: the slope of the scale factors a temperature sweep
measured at each of its temperatures (the paper's section 3.3, Table 7), with its uncertainty.

Weighted least squares S(T) = S₀ + c·(T − T̄) over the sweep's results, weights 1/u_A², u_A the Type A of
each result (the repeatability of its steps: independent from one temperature to the next). The
Type B lines of the results (the tilt geometry, the gauge) are common to every temperature: they move
all scale factors by the same share and so the slope by that share of itself, which enters as a
relative line. Where the residuals scatter more than the Type A explains (χ²/ν > 1: the scale factor
does not follow a straight line, or the Type A is short), the slope's Type A is the residuals' (widened
by √(χ²/ν)) and U = k·u with the Student factor for 95.45 % at ν = n − 2 (k = 2 from ν ≥ 30); else the
points' own Type A holds and k = 2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pydantic import BaseModel

from analysis.uncertainty import MIN_DOF_FOR_K2


class TempcoPoint(BaseModel):
    """One result of the sweep: the measured temperature and the scale factor there."""

    temperature: float  # °C, the reference thermometer's mean over the result's segment
    scale_factor: float
    u_type_a: float  # standard uncertainty of its repeatability
    source: str


class ScaleTempco(BaseModel):
    """The scale factor's temperature coefficient of one channel."""

    channel: str
    unit: str  # of the scale factor
    slope: float  # scale-factor unit per K
    expanded_uncertainty: float
    k: float
    dof: int
    relative_ppm_per_k: float  # slope / S at the mean temperature, 1e-6 per K
    relative_expanded_ppm_per_k: float
    mean_temperature: float
    scale_factor_at_mean: float
    chi2_per_dof: float | None
    points: list[TempcoPoint]


def scale_tempco(channel: str, unit: str, points: Sequence[TempcoPoint], common_rel_u: float = 0.0) -> ScaleTempco:
    """The slope of ``points`` (three or more temperatures) with U; ``common_rel_u``: the relative
    standard uncertainty common to every point (their Type B)."""
    if len(points) < 3:
        raise ValueError(f"{channel}: a temperature coefficient needs three temperatures or more, got {len(points)}")
    t = np.array([p.temperature for p in points])
    s = np.array([p.scale_factor for p in points])
    u = np.array([max(p.u_type_a, 1e-12 * abs(p.scale_factor)) for p in points])
    if np.ptp(t) <= 0.0:
        raise ValueError(f"{channel}: the sweep's results are all at one temperature")
    w = 1.0 / u**2
    t_bar = float(np.sum(w * t) / np.sum(w))
    x = t - t_bar
    sxx = float(np.sum(w * x**2))
    slope = float(np.sum(w * x * s) / sxx)
    s0 = float(np.sum(w * s) / np.sum(w))
    dof = len(points) - 2
    chi2 = float(np.sum(w * (s - s0 - slope * x) ** 2)) / dof
    u_a = math.sqrt(1.0 / sxx) * math.sqrt(max(1.0, chi2))
    u_c = math.hypot(u_a, common_rel_u * slope)
    k = 2.0
    if chi2 > 1.0 and dof < MIN_DOF_FOR_K2:
        from scipy import stats

        k = float(stats.t.ppf(0.5 + 0.9545 / 2.0, dof))
    return ScaleTempco(channel=channel, unit=unit, slope=slope, expanded_uncertainty=k * u_c, k=k, dof=dof,
                       relative_ppm_per_k=slope / s0 * 1e6, relative_expanded_ppm_per_k=k * u_c / abs(s0) * 1e6,
                       mean_temperature=t_bar, scale_factor_at_mean=s0, chi2_per_dof=chi2, points=list(points))

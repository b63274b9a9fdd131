"""Tilt-table geometry (paper eq. 1): θ = arcsin(a·h/L) and its uncertainty.

The step table lifts the rolling lever by h; the bridge sits at the fraction a of the lever's length,
so its free end rises by a·h over the bridge length L. h and L may be in any length unit as long as it
is the same one (only the ratio enters); the defaults are the paper's set-up in millimetres.
"""

from __future__ import annotations

import math

from pydantic import BaseModel, Field

from analysis.uncertainty import rectangular


class TiltGeometry(BaseModel):
    """Lever factor, table step and bridge length, with the tolerances of each (rectangular half-widths).

    ``height_tol_mm`` is the gauge tolerance of every stroke (1 ± 0.0005 mm, paper section 2.1).
    ``length_tol_mm`` is the bridge length's tolerance (±0.5 mm: a steel rule, unless the bridge has a
    calibration). ``lever_tol``: the lever factor's. ``alignment_tol_rad``: how far the sensing axis may
    be turned from the tilt axis when the sensor is set on the bridge (it then sees θ·cos α: the
    scale factor reads low by up to 1 − cos α, whichever position). ``sources``: where each tolerance
    comes from (rig file ``geometry.sources``), for the budget's notes.
    """

    lever: float = Field(1.0 / 3.0, gt=0.0)
    height_mm: float = Field(1.0, gt=0.0)
    length_mm: float = Field(405.0, gt=0.0)
    lever_tol: float = Field(0.0, ge=0.0)
    height_tol_mm: float = Field(0.0005, ge=0.0)
    length_tol_mm: float = Field(0.5, ge=0.0)
    alignment_tol_rad: float = Field(0.0, ge=0.0)
    sources: dict[str, str] = Field(default_factory=dict)

    def angle(self) -> float:
        """Input angle θ in rad."""
        return tilt_angle(self.lever, self.height_mm, self.length_mm)

    def partials(self) -> tuple[float, float, float]:
        """(∂θ/∂a, ∂θ/∂h, ∂θ/∂L), h and L in mm."""
        return tilt_angle_partials(self.lever, self.height_mm, self.length_mm)

    def angle_uncertainty(self) -> float:
        """Standard uncertainty of θ (rad) from the three rectangular tolerances."""
        return tilt_angle_uncertainty(
            self.lever, self.height_mm, self.length_mm,
            rectangular(self.lever_tol), rectangular(self.height_tol_mm), rectangular(self.length_tol_mm),
        )


def tilt_angle(lever: float, height: float, length: float) -> float:
    """θ = arcsin(a·h/L) in rad (h and L in the same unit)."""
    x = lever * height / length
    if not -1.0 <= x <= 1.0:
        raise ValueError(f"a·h/L = {x:g} is outside [-1, 1]: check lever, height and length")
    return math.asin(x)


def tilt_angle_partials(lever: float, height: float, length: float) -> tuple[float, float, float]:
    """Sensitivity coefficients (∂θ/∂a, ∂θ/∂h, ∂θ/∂L) of θ = arcsin(a·h/L)."""
    x = lever * height / length
    d = 1.0 / math.sqrt(1.0 - x * x)  # d arcsin(x)/dx
    return d * height / length, d * lever / length, -d * lever * height / length**2


def tilt_angle_uncertainty(
    lever: float, height: float, length: float, u_lever: float, u_height: float, u_length: float
) -> float:
    """u(θ) = x/√(1−x²)·√(u_rel(a)² + u_rel(h)² + u_rel(L)²), x = a·h/L (uncorrelated inputs)."""
    x = lever * height / length
    rel = math.sqrt((u_lever / lever) ** 2 + (u_height / height) ** 2 + (u_length / length) ** 2)
    return x / math.sqrt(1.0 - x * x) * rel

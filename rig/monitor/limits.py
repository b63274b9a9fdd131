"""What ``rig monitor`` flags beyond the certificate's U: ``config/monitor/<MODEL>.yaml``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

from rig.certificate.limits import Fraction
from rig.config import REPO_ROOT
from rig.units import parse_quantity
from rig.yaml_source import load_model

MONITOR_LIMITS_DIR = REPO_ROOT / "config" / "monitor"
DEG_H = 3.141592653589793 / 180.0 / 3600.0  # rad/s per deg/h
MG = 9.80665e-3  # m/s² per mg


def _quantity(dimension: str) -> Any:
    """A written quantity (``0.05 deg/h``) of ``dimension``, in SI."""
    return BeforeValidator(lambda v: parse_quantity(v, dimension).value if isinstance(v, str) else v)


class MonitorLimits(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    model: str
    availability_min: Fraction = 0.99
    max_gaps: int = Field(0, ge=0)
    max_overlaps: int = Field(0, ge=0)
    timing_quality_min: float = Field(80.0, ge=0, le=100)
    hourly_step_max_gyro: Annotated[float, _quantity("angular_rate"), Field(gt=0)] = 0.05 * DEG_H  # rad/s
    hourly_step_max_accelerometer: Annotated[float, _quantity("acceleration"), Field(gt=0)] = 0.3 * MG  # m/s²
    psd_band: tuple[Annotated[float, _quantity("frequency")], Annotated[float, _quantity("frequency")]] = (0.1, 0.5)
    psd_window: Annotated[float, _quantity("duration"), Field(gt=0)] = 3600.0
    psd_excess_max_db: float = Field(6.0, gt=0)
    quiet_hours: int = Field(6, ge=2, le=24)


def default_monitor_limits_path(model: str) -> Path:
    return MONITOR_LIMITS_DIR / f"{model}.yaml"


def load_monitor_limits(path: str | Path) -> MonitorLimits:
    """Load and validate a monitor limits file; errors carry file:line:column."""
    return load_model(path, MonitorLimits, "a monitor limits file")[0]

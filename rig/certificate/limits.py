"""Acceptance limits per sensor model (``config/limits/<MODEL>.yaml``) and the conformity verdicts.

Validated like procedures: every problem is reported as ``file:line:column: message``. Verdicts follow
guarded acceptance: inside the tolerance shrunk by the guard band → pass, outside the tolerance widened
by it → fail, in between → marginal.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, field_validator

from rig.config import CHANNELS, REPO_ROOT
from rig.yaml_source import load_model

LIMITS_DIR = REPO_ROOT / "config" / "limits"


def _fraction(v: Any) -> Any:
    """``2 %`` → 0.02; a plain number is a fraction."""
    if isinstance(v, str) and v.strip().endswith("%"):
        try:
            return float(v.strip()[:-1]) / 100.0
        except ValueError:
            raise ValueError(f"not a percentage: {v!r}") from None
    return v


Fraction = Annotated[float, BeforeValidator(_fraction), Field(gt=0, lt=1)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _channels(v: list[str]) -> list[str]:
    for c in v:
        if c not in CHANNELS:
            raise ValueError(f"unknown channel {c!r} (channels: {', '.join(CHANNELS)})")
    return v


class ScaleFactorLimit(_Strict):
    channels: list[str] = Field(min_length=1)
    nominal: float = Field(gt=0)
    tolerance: Fraction  # relative half-width

    _check = field_validator("channels")(classmethod(lambda cls, v: _channels(v)))


class NoiseLimit(_Strict):
    channels: list[str] = Field(min_length=1)
    quantity: Literal["arw", "bias_instability", "rrw"]
    max: float = Field(gt=0)  # deg/√h, deg/h, deg/h/√h (gyros); m/s/√h, m/s², m/s²/√h (accelerometers)

    _check = field_validator("channels")(classmethod(lambda cls, v: _channels(v)))


class Limits(_Strict):
    model: str
    guard_band_k: float = Field(1.0, ge=0)
    # guard band of a noise value read off without U (results analysed before the IEEE 952 fit); fitted
    # noise terms carry U and are judged with guard_band_k × U as the scale factors
    noise_guard_band: Fraction = 0.1
    decision_rule: str = Field(min_length=10)
    scale_factors: list[ScaleFactorLimit] = []
    noise: list[NoiseLimit] = []

    def scale_factor(self, channel: str) -> ScaleFactorLimit | None:
        return next((s for s in self.scale_factors if channel in s.channels), None)

    def noise_limits(self, channel: str) -> list[NoiseLimit]:
        return [n for n in self.noise if channel in n.channels]


def default_limits_path(model: str) -> Path:
    return LIMITS_DIR / f"{model}.yaml"


def load_limits(path: str | Path) -> Limits:
    """Load and validate a limits file; errors carry file:line:column."""
    return load_model(path, Limits, "a limits file")[0]


def verdict(value: float, lower: float | None, upper: float | None, w: float) -> Literal["pass", "marginal", "fail"]:
    """Guarded acceptance of ``value`` against [lower, upper] with guard band ``w`` (≥ 0)."""
    lo = -float("inf") if lower is None else lower
    hi = float("inf") if upper is None else upper
    if lo + w <= value <= hi - w:
        return "pass"
    if value < lo - w or value > hi + w:
        return "fail"
    return "marginal"

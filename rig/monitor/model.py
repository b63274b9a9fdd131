"""The monitor's output: one JSON per station and day (a stable schema), and the trends of a span."""

from __future__ import annotations

from pydantic import BaseModel

from analysis.station_day import Coverage, QuietMean
from analysis.station_day_psd import PsdPercentiles

#: 1: coverage, timing, DC/RMS, hourly step, PSD percentiles, earth rate and gravity, flags
SCHEMA_VERSION = 1


class Flag(BaseModel):
    channel: str
    metric: str  # availability, gaps, overlaps, timing_quality, hourly_step, psd, earth_rate, gravity
    value: float
    limit: float
    reason: str  # one sentence: "HJZ apparent earth rate 0.50 % above the certificate, beyond U (0.30 %)"


class Reference(BaseModel):
    """A constant earth signal on a vertical channel: the apparent scale factor against the certificate."""

    quantity: str  # "earth rate" or "gravity"
    input: float  # Ω sin φ (rad/s) or g (m/s²), signed along the channel
    bias_counts: float  # the certificate's bias, subtracted
    apparent_scale_factor: float
    relative_deviation: float  # apparent / certificate − 1
    tolerance: float  # relative: √(U² + U_bias² + (2 u_day)²)
    quiet: QuietMean


class ChannelDay(BaseModel):
    channel: str
    units: str  # of the physical values: rad/s or m/s**2
    sensitivity: float  # counts per unit, the StationXML's
    coverage: Coverage
    timing_quality_mean: float | None
    timing_quality_min: float | None
    dc_offset: float  # physical unit
    rms: float  # physical unit, about the day's mean
    hourly_step: float  # physical unit
    psd: PsdPercentiles | None
    self_noise_db: float | None  # the certificate's white noise as a PSD, dB re 1 unit²/Hz
    psd_excess_db: float | None  # p50 − self-noise
    reference: Reference | None = None


class StationDay(BaseModel):
    schema_version: int = SCHEMA_VERSION
    network: str
    station: str
    location: str
    day: str  # ISO date (UTC)
    certificate: str  # its number
    inventory: str  # the StationXML file
    channels: list[ChannelDay]
    flags: list[Flag]
    seconds: float  # compute time of the job


class Trend(BaseModel):
    """A least-squares line through a metric over the span's days."""

    channel: str
    metric: str
    unit: str
    days: int
    slope_per_day: float
    change_over_span: float


class StationSummary(BaseModel):
    schema_version: int = SCHEMA_VERSION
    network: str
    station: str
    location: str
    first_day: str
    last_day: str
    days: int
    flagged_days: list[str]
    trends: list[Trend]

"""A station-day's figures against the certificate and the limits: the flags, each with its reason."""

from __future__ import annotations

import math

from rig.monitor.limits import MonitorLimits
from rig.monitor.model import ChannelDay, Flag, StationDay
from rig.monitor.references import StationReference

DEG_H = math.pi / 180.0 / 3600.0
MG = 9.80665e-3


def _duration(seconds: float) -> str:
    return f"{seconds / 3600.0:.2f} h" if seconds >= 3600.0 else f"{seconds:.1f} s"


def _physical(value: float, units: str) -> str:
    return f"{value / DEG_H:.3f} deg/h" if units == "rad/s" else f"{value / MG:.3f} mg"


def flags_of(day: StationDay, ref: StationReference, lim: MonitorLimits) -> list[Flag]:
    out: list[Flag] = []
    for c in day.channels:
        out += _channel_flags(c, ref, lim)
    return out


def _channel_flags(c: ChannelDay, ref: StationReference, lim: MonitorLimits) -> list[Flag]:
    ch, cov = c.channel, c.coverage
    out: list[Flag] = []

    def flag(metric: str, value: float, limit: float, reason: str) -> None:
        out.append(Flag(channel=ch, metric=metric, value=value, limit=limit, reason=f"{ch} {reason}"))

    if cov.availability < lim.availability_min:
        flag("availability", cov.availability, lim.availability_min,
             f"availability {100 * cov.availability:.2f} % below {100 * lim.availability_min:g} %")
    if cov.gaps > lim.max_gaps:
        flag("gaps", cov.gaps, lim.max_gaps, f"{cov.gaps} gap(s), {_duration(cov.gap_seconds)} in all")
    if cov.overlaps > lim.max_overlaps:
        flag("overlaps", cov.overlaps, lim.max_overlaps,
             f"{cov.overlaps} overlap(s) of {_duration(cov.overlap_seconds)}: the time jumped back")
    if c.timing_quality_min is not None and c.timing_quality_min < lim.timing_quality_min:
        flag("timing_quality", c.timing_quality_min, lim.timing_quality_min,
             f"timing quality {c.timing_quality_min:.0f} % (blockette 1001) below {lim.timing_quality_min:g} %")
    step_max = lim.hourly_step_max_gyro if c.units == "rad/s" else lim.hourly_step_max_accelerometer
    if c.hourly_step > step_max:
        flag("hourly_step", c.hourly_step, step_max,
             f"bias step of {_physical(c.hourly_step, c.units)} between two hours (limit {_physical(step_max, c.units)})")
    r = ref.channels[ch]
    if c.psd_excess_db is not None and c.psd_excess_db > lim.psd_excess_max_db:
        reason = (f"PSD median {c.psd_excess_db:.1f} dB above the certificate's self-noise "
                  f"over {lim.psd_band[0]:g}-{lim.psd_band[1]:g} Hz (limit {lim.psd_excess_max_db:g} dB)")
        if r.noise_max_psd is not None and c.psd is not None and c.psd.p50_db > 10 * math.log10(r.noise_max_psd):
            reason += ", and above the limits file's noise maximum"
        flag("psd", c.psd_excess_db, lim.psd_excess_max_db, reason)
    e = c.reference
    if e is not None and abs(e.relative_deviation) > e.tolerance:
        where = "above" if e.relative_deviation > 0 else "below"
        reason = (f"apparent {e.quantity} {100 * abs(e.relative_deviation):.2f} % {where} the certificate, "
                  f"beyond U ({100 * e.tolerance:.2f} %)")
        if r.nominal and r.tolerance and abs(e.apparent_scale_factor / r.nominal - 1.0) > r.tolerance:
            reason += f", and outside the limits file's {r.nominal:g} ± {100 * r.tolerance:g} %"
        flag("earth_rate" if e.quantity == "earth rate" else "gravity", e.relative_deviation, e.tolerance, reason)
    return out

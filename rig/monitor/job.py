"""One station-day: read its SDS files, measure every channel, compare with the certificate.

A job holds everything it needs (the archive's path, the station's reference, the limits, the local
gravity) and shares nothing, so it runs the same in this process or on any Dask worker.
"""

from __future__ import annotations

import math
import time
from datetime import UTC, date, datetime, timedelta
from pathlib import Path

import numpy as np
from obspy import Inventory, Stream, UTCDateTime, read, read_inventory
from pydantic import BaseModel

from analysis.calibration_earth import EARTH_RATE
from analysis.mseed_records import scan_file
from analysis.station_day import (
    Hourly,
    Span,
    coverage,
    dc_and_rms,
    hourly,
    max_hourly_step,
    quiet_mean,
    timing_quality,
)
from analysis.station_day_psd import psd_percentiles
from rig.certificate.stationxml import ppsd_arguments
from rig.monitor.compare import flags_of
from rig.monitor.limits import MonitorLimits
from rig.monitor.model import ChannelDay, Reference, StationDay
from rig.monitor.references import ChannelReference, StationReference

DAY = 86400.0


class StationDayJob(BaseModel):
    archive: str
    reference: StationReference
    limits: MonitorLimits
    day: date
    gravity: float  # m/s², local
    gravity_u: float  # m/s², its expanded uncertainty


def sds_day_file(archive: Path, ref: StationReference, channel: str, day: date) -> Path:
    doy = day.timetuple().tm_yday
    return (archive / f"{day.year}" / ref.network / ref.station / f"{channel}.D" /
            f"{ref.network}.{ref.station}.{ref.location}.{channel}.D.{day.year}.{doy:03d}")


def days_in_archive(archive: Path, ref: StationReference) -> list[date]:
    """Every day with at least one file of the station's channels."""
    days = set()
    for ch in ref.channels:
        for year in archive.glob("[0-9][0-9][0-9][0-9]"):
            for f in (year / ref.network / ref.station / f"{ch}.D").glob(
                    f"{ref.network}.{ref.station}.{ref.location}.{ch}.D.*"):
                y, doy = f.name.split(".")[-2:]
                if y.isdigit() and doy.isdigit():
                    days.add(date(int(y), 1, 1) + timedelta(days=int(doy) - 1))
    return sorted(days)


def run_job(job: StationDayJob) -> StationDay:
    """Measure and compare one station-day."""
    t_job = time.perf_counter()
    ref = job.reference
    archive = Path(job.archive)
    day_start = datetime(job.day.year, job.day.month, job.day.day, tzinfo=UTC).timestamp()
    inventory = read_inventory(ref.inventory)
    streams: dict[str, Stream] = {}
    for ch in ref.channels:
        path = sds_day_file(archive, ref, ch, job.day)
        if path.is_file():
            st = read(str(path))
            st.trim(UTCDateTime(day_start), UTCDateTime(day_start + DAY), nearest_sample=False)
            streams[ch] = st
        else:
            streams[ch] = Stream()
    hours = {ch: hourly([(tr.stats.starttime.timestamp, tr.data) for tr in st],
                        st[0].stats.sampling_rate if len(st) else 1.0, day_start) for ch, st in streams.items()}
    vertical_acc = next((c for c, r in ref.channels.items() if r.units == "m/s**2" and _is_vertical(r)), None)
    channels = []
    for ch, st in streams.items():
        r = ref.channels[ch]
        channels.append(_channel_day(job, ch, r, st, day_start, hours, vertical_acc, inventory,
                                     sds_day_file(archive, ref, ch, job.day)))
    out = StationDay(network=ref.network, station=ref.station, location=ref.location, day=job.day.isoformat(),
                     certificate=ref.certificate, inventory=ref.inventory, channels=channels, flags=[], seconds=0.0)
    out.flags = flags_of(out, ref, job.limits)
    out.seconds = time.perf_counter() - t_job
    return out


def _is_vertical(r: ChannelReference) -> bool:
    return r.dip is not None and abs(abs(r.dip) - 90.0) < 1.0


def _channel_day(job: StationDayJob, ch: str, r: ChannelReference, st: Stream, day_start: float,
                 hours: dict[str, Hourly], vertical_acc: str | None, inventory: Inventory, path: Path) -> ChannelDay:
    lim = job.limits
    s = r.sensitivity
    spans = [Span(start=tr.stats.starttime.timestamp, npts=tr.stats.npts, sampling_rate=tr.stats.sampling_rate)
             for tr in st]
    cov = coverage(spans, day_start, day_start + DAY)
    tq_mean, tq_min = timing_quality(scan_file(path).timing_quality) if path.is_file() else (None, None)
    dc, rms = dc_and_rms([tr.data for tr in st])
    h = hours[ch]
    psd = None
    if len(st):
        seed_id = f"{job.reference.network}.{job.reference.station}.{job.reference.location}.{ch}"
        psd = psd_percentiles(st, ppsd_arguments(inventory, seed_id), lim.psd_band, window_s=lim.psd_window)
    self_db = 10.0 * math.log10(r.self_noise_psd) if r.self_noise_psd else None
    excess = psd.p50_db - self_db if psd is not None and self_db is not None else None
    reference = None
    if _is_vertical(r) and len(st):
        reference = _earth_reference(job, r, h, hours.get(vertical_acc) if vertical_acc else None)
    return ChannelDay(channel=ch, units=r.units, sensitivity=s, coverage=cov, timing_quality_mean=tq_mean,
                      timing_quality_min=tq_min, dc_offset=dc / s, rms=rms / s, hourly_step=max_hourly_step(h) / s,
                      psd=psd, self_noise_db=self_db, psd_excess_db=excess, reference=reference)


def _earth_reference(job: StationDayJob, r: ChannelReference, h: Hourly, by: Hourly | None) -> Reference | None:
    """The vertical gyro's quiet mean against S·Ω·sin φ, the vertical accelerometer's against S·g."""
    quiet = quiet_mean(h, job.limits.quiet_hours, by)
    if quiet is None:
        return None
    up = 1.0 if (r.dip or 0.0) < 0 else -1.0  # SEED dip -90: the axis points up
    gyro = r.units == "rad/s"
    if gyro:
        signal = up * EARTH_RATE * math.sin(math.radians(job.reference.latitude_deg))
        u_input = 0.0
    else:
        signal = up * job.gravity
        u_input = job.gravity_u / job.gravity
    bias_counts = r.bias * r.sensitivity
    apparent = (quiet.mean - bias_counts) / signal
    rel = apparent / r.sensitivity - 1.0
    u_day = quiet.std_error / abs(signal * r.sensitivity)
    tol = float(np.sqrt((r.u_rel or 0.0) ** 2 + (r.u_bias / abs(signal)) ** 2 + u_input ** 2 + (2.0 * u_day) ** 2))
    return Reference(quantity="earth rate" if gyro else "gravity", input=signal, bias_counts=bias_counts,
                     apparent_scale_factor=apparent, relative_deviation=rel, tolerance=tol, quiet=quiet)

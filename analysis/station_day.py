"""Quality metrics of one channel over one day of a deployed sensor's archive (MUSTANG-style, in counts).

Availability, gaps and overlaps from the traces' time spans; the timing quality of the records'
blockette 1001; the day's DC offset and RMS; hourly means, their largest step from one hour to the
next (a bias step shows as one); and the quietest hours (least short-term noise, from the sample
differences, so a slow temperature drift does not count as noise), whose mean is the sensor's output
at rest: the earth's rotation plus the bias on a vertical gyro, gravity plus the bias on a vertical
accelerometer. The PSD percentiles are in :mod:`analysis.station_day_psd`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pydantic import BaseModel

HOUR = 3600.0


class Span(BaseModel):
    """One contiguous trace: its first sample's time (UNIX s), sample count and rate."""

    start: float
    npts: int
    sampling_rate: float

    @property
    def end(self) -> float:
        """The time just after its last sample."""
        return self.start + self.npts / self.sampling_rate


class Coverage(BaseModel):
    availability: float  # fraction of the day's interval covered by data
    samples: int
    gaps: int
    gap_seconds: float
    overlaps: int
    overlap_seconds: float


class Hourly(BaseModel):
    """Per hour of the day (index 0..23) that holds data: mean, short-term noise σ and sample count."""

    hours: list[int]
    mean: list[float]
    noise: list[float]
    n: list[int]


class QuietMean(BaseModel):
    hours: list[int]  # the quietest hours used
    mean: float  # counts
    std_error: float  # of the mean, from the scatter of the hourly means


def coverage(spans: Sequence[Span], day_start: float, day_end: float) -> Coverage:
    """Availability, gaps and overlaps of the traces over [day_start, day_end) (a gap is any missing
    stretch longer than half a sample, the day's edges included; an overlap is a trace starting before
    the previous one ended)."""
    ordered = sorted(spans, key=lambda s: s.start)
    gaps = overlaps = 0
    gap_s = overlap_s = covered = 0.0
    cursor = day_start
    for s in ordered:
        half = 0.5 / s.sampling_rate
        lo, hi = max(s.start, day_start), min(s.end, day_end)
        if s.start > cursor + half:
            gaps += 1
            gap_s += s.start - cursor
        elif s.start < cursor - half and cursor > day_start:
            overlaps += 1
            overlap_s += cursor - s.start
        if hi > lo:
            covered += max(0.0, hi - max(lo, cursor))
        cursor = max(cursor, s.end)
    if ordered and cursor < day_end - 0.5 / ordered[-1].sampling_rate:
        gaps += 1
        gap_s += day_end - cursor
    if not ordered:
        gaps, gap_s = 1, day_end - day_start
    total = day_end - day_start
    return Coverage(availability=min(1.0, covered / total) if total > 0 else 0.0,
                    samples=sum(s.npts for s in ordered), gaps=gaps, gap_seconds=gap_s, overlaps=overlaps,
                    overlap_seconds=overlap_s)


def timing_quality(qualities: np.ndarray) -> tuple[float | None, float | None]:
    """(mean, minimum) of the records' blockette 1001 timing quality (%), ignoring records without one
    (-1); (None, None) when no record has one."""
    q = np.asarray(qualities)
    q = q[q >= 0]
    if q.size == 0:
        return None, None
    return float(q.mean()), float(q.min())


def hourly(pieces: Sequence[tuple[float, np.ndarray]], sampling_rate: float, day_start: float,
           min_fill: float = 0.9) -> Hourly:
    """Hourly statistics of the pieces (start time, samples): hours with at least ``min_fill`` of their
    samples. The noise is σ of the first differences / √2: white noise's σ, blind to slow trends."""
    n_hours = 24
    sums, counts = np.zeros(n_hours), np.zeros(n_hours)
    dsq, dn = np.zeros(n_hours), np.zeros(n_hours)
    for start, data in pieces:
        if data.size == 0:
            continue
        x = data.astype(np.float64)
        h = np.floor((start + np.arange(x.size) / sampling_rate - day_start) / HOUR).astype(np.intp)
        ok = (h >= 0) & (h < n_hours)
        sums += np.bincount(h[ok], x[ok], n_hours)
        counts += np.bincount(h[ok], minlength=n_hours)
        d = np.diff(x)
        hd = h[1:]
        same = (hd == h[:-1]) & ok[1:]
        dsq += np.bincount(hd[same], d[same] ** 2, n_hours)
        dn += np.bincount(hd[same], minlength=n_hours)
    full = counts >= min_fill * HOUR * sampling_rate
    idx = np.flatnonzero(full & (dn > 0))
    mean = sums[idx] / counts[idx]
    noise = np.sqrt(dsq[idx] / dn[idx] / 2.0)
    return Hourly(hours=idx.tolist(), mean=mean.tolist(), noise=noise.tolist(), n=counts[idx].astype(int).tolist())


def max_hourly_step(h: Hourly) -> float:
    """The largest |difference| between the means of consecutive hours (both present); 0 with fewer
    than two hours."""
    hours, mean = np.asarray(h.hours), np.asarray(h.mean)
    if hours.size < 2:
        return 0.0
    adjacent = np.diff(hours) == 1
    steps = np.abs(np.diff(mean))[adjacent]
    return float(steps.max()) if steps.size else 0.0


def quiet_mean(h: Hourly, n_quiet: int, by: Hourly | None = None) -> QuietMean | None:
    """The mean over the ``n_quiet`` quietest hours (by ``by``'s noise, e.g. a vertical accelerometer's,
    else the channel's own), with the standard error from the hourly means' scatter; None without
    two such hours."""
    ref = by or h
    noise = dict(zip(ref.hours, ref.noise, strict=True))
    means = dict(zip(h.hours, h.mean, strict=True))
    candidates = sorted((noise[k], k) for k in h.hours if k in noise)
    chosen = sorted(k for _, k in candidates[:n_quiet])
    if len(chosen) < 2:
        return None
    values = np.array([means[k] for k in chosen])
    return QuietMean(hours=chosen, mean=float(values.mean()),
                     std_error=float(values.std(ddof=1) / math.sqrt(values.size)))


def dc_and_rms(pieces: Sequence[np.ndarray]) -> tuple[float, float]:
    """The day's mean (DC offset) and RMS about it, counts."""
    data = [p.astype(np.float64) for p in pieces if p.size]
    if not data:
        return math.nan, math.nan
    x = np.concatenate(data)
    return float(x.mean()), float(x.std())

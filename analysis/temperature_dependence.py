"""Temperature dependence of the self-noise (paper §2.4, §3.3).

For recordings at several temperatures: the median and the standard deviation of √PSD in every
half-octave band (Figures 10b-15b), and at chosen centre frequencies (the paper: 0.125, 1, 8 and
45.255 Hz) a straight-line fit of the median amplitude against the mean temperature, with the slope's
standard error from the residuals (ordinary least squares, ν = n − 2; none for two recordings).
Temperature scatter is reported (horizontal error bars) but, as in the paper, not used in the fit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pydantic import BaseModel

from analysis.bands import band_centres, band_edges, bin_statistics, nearest_centre
from analysis.paper_settings import PAPER_CENTRES
from analysis.psd import PsdResult


class TemperatureRecording(BaseModel):
    """One self-noise recording: its label, temperature (mean and standard deviation, °C) and PSD."""

    label: str
    temperature: float
    temperature_std: float | None = None
    psd: PsdResult


class TemperatureFit(BaseModel):
    """Median √PSD against temperature at one band: slope in unit/√Hz per °C."""

    centre_frequency: float  # as requested
    band_centre: float  # the half-octave centre used
    slope: float
    slope_std: float | None
    intercept: float
    n: int


class TemperatureDependence(BaseModel):
    labels: list[str]
    temperatures: list[float]
    temperature_std: list[float | None]
    band_centres: list[float]
    median: list[list[float]]  # [recording][band], unit/√Hz
    spread: list[list[float]]  # standard deviation of √PSD in the band
    n_bins: list[int]
    fits: list[TemperatureFit]
    unit: str


def linear_fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float | None, float]:
    """Ordinary least squares y = a + b·x: (b, standard error of b or None, a)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    n = len(x)
    xm, ym = x.mean(), y.mean()
    sxx = float(np.sum((x - xm) ** 2))
    if n < 2 or sxx == 0.0:
        raise ValueError("a temperature fit needs at least two different temperatures")
    b = float(np.sum((x - xm) * (y - ym)) / sxx)
    a = float(ym - b * xm)
    if n < 3:
        return b, None, a
    s2 = float(np.sum((y - a - b * x) ** 2)) / (n - 2)
    return b, math.sqrt(s2 / sxx), a


def temperature_dependence(recordings: Sequence[TemperatureRecording], *,
                           centres: Sequence[float] = PAPER_CENTRES, min_bins: int = 2) -> TemperatureDependence:
    """Half-octave √PSD statistics of every recording and linear fits against temperature."""
    if len(recordings) < 2:
        raise ValueError("temperature dependence needs recordings at two or more temperatures")
    segs = {round(r.psd.segment_seconds, 6) for r in recordings}
    if len(segs) > 1:
        raise ValueError(f"recordings have different PSD segment lengths {sorted(segs)} s")
    ref = recordings[0].psd
    top = min(min(r.psd.lowpass_hz or r.psd.sampling_rate / 2, r.psd.sampling_rate / 2) for r in recordings)
    bottom = 3 * ref.resolution
    cs = band_centres(bottom * 2 ** 0.25, top, 2)
    lo, hi = band_edges(cs, 2)
    hi = np.minimum(hi, top)
    medians, spreads, counts = [], [], None
    for rec in recordings:
        f = np.asarray(rec.psd.frequency)
        asd = np.sqrt(np.asarray(rec.psd.psd))
        med, std, cnt = bin_statistics(f, asd, lo, hi)
        medians.append(med)
        spreads.append(std)
        counts = cnt if counts is None else np.minimum(counts, cnt)
    assert counts is not None
    keep = counts >= min_bins
    cs, counts = cs[keep], counts[keep]
    medians = [m[keep] for m in medians]
    spreads = [s[keep] for s in spreads]
    temps = np.array([r.temperature for r in recordings])
    fits: list[TemperatureFit] = []
    for c in centres:
        bc = nearest_centre(c)
        k = np.flatnonzero(np.isclose(cs, bc, rtol=1e-6))
        if len(k) == 0:
            continue  # outside the usable band (too low for the record, above Nyquist)
        y = np.array([m[k[0]] for m in medians])
        slope, slope_std, intercept = linear_fit(temps, y)
        fits.append(TemperatureFit(centre_frequency=c, band_centre=float(cs[k[0]]), slope=slope,
                                   slope_std=slope_std, intercept=intercept, n=len(temps)))
    return TemperatureDependence(
        labels=[r.label for r in recordings], temperatures=temps.tolist(),
        temperature_std=[r.temperature_std for r in recordings], band_centres=cs.tolist(),
        median=[m.tolist() for m in medians], spread=[s.tolist() for s in spreads],
        n_bins=counts.tolist(), fits=fits, unit=f"{ref.unit}/√Hz",
    )

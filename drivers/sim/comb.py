"""The FOGs' "ramp-peak" comb: a periodic, non-sinusoidal rate error Σ_h a_h sin(h x + ψ_h), x = 2π φ.

Its phase φ runs at ~0.95 Hz and advances with the input rotation (:mod:`drivers.sim.sensor_model`
keeps both). The sum costs 12 harmonics × 3 axes per sample, and a simulated day has 8.6 M samples,
so it is read from one tabulated cycle per axis, interpolated linearly.
"""

from __future__ import annotations

import math

import numpy as np

#: points per cycle of the tabulated waveform; linear interpolation between them is off by
#: (2π h / N)² / 8 of harmonic h: 3e-5 of the 12th harmonic's amplitude, 1e-11 rad/s at most
COMB_TABLE = 8192


def comb_table(harmonics: np.ndarray, coef: np.ndarray, points: int = COMB_TABLE) -> tuple[np.ndarray, np.ndarray]:
    """One cycle of each axis' comb, (3, points + 1) with the first point repeated at the end,
    flattened, and the step from each point to the next. ``harmonics`` (H,) are the orders h,
    ``coef`` (3, H) the complex a_h·exp(iψ_h) per (axis, h)."""
    x = 2.0 * math.pi * np.arange(points + 1, dtype=np.float64) / points
    hx = np.outer(harmonics, x)  # (H, N+1)
    a_cos, a_sin = coef.imag, coef.real  # a_h sin ψ_h, a_h cos ψ_h per (axis, h)
    tab = (a_sin @ np.sin(hx) + a_cos @ np.cos(hx)).ravel()
    slope = np.zeros_like(tab)
    slope[:-1] = tab[1:] - tab[:-1]  # the last point of an axis is never the lower end of a step
    return tab, slope


def comb_rows(tab: np.ndarray, slope: np.ndarray, cycles_per_sample: np.ndarray, phase0: np.ndarray,
              k0: int, n: int, rot: np.ndarray, points: int = COMB_TABLE) -> np.ndarray:
    """The comb (rad/s, channel-major (3, n)) of samples k0 .. k0+n, read from :func:`comb_table`'s
    ``tab`` and ``slope``: each axis at ``cycles_per_sample`` (3,) from ``phase0`` (3,, cycles at
    sample 0), plus the rotation-driven phase ``rot`` (cycles; (3,) or per sample (3, n))."""
    k = k0 + np.arange(n, dtype=np.float64) + 0.5  # at each sample's midpoint
    u = np.outer(cycles_per_sample, k)
    if rot.ndim == 1:
        u += (phase0 + rot)[:, None]
    else:
        u += phase0[:, None]
        u += rot
    u %= 1.0
    u *= points
    i = u.astype(np.intp)
    np.minimum(i, points - 1, out=i)  # u rounds up to exactly N once in a while
    u -= i
    i += (np.arange(3) * (points + 1))[:, None]
    wave = tab.take(i)
    u *= slope.take(i)
    wave += u
    return wave

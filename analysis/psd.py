"""Welch power spectral density of self-noise (paper §2.3, §3.2.2), peaks and the ramp-peak comb.

The paper's settings are the defaults: segments of 2^14 samples at 100 Hz (163.84 s; given in seconds
so that 100 Hz and 200 Hz records compare), 70 % overlap, Hann window, after a 49 Hz low-pass
(4-pole Butterworth, causal, as ObsPy's ``Trace.filter("lowpass")`` applies it). The estimate is the
one-sided density with constant detrend per segment, identical to ``scipy.signal.welch``, but computed
in batches of segments so that a 43 M-sample record needs no full-size matrix of segments.

Peaks are found on the PSD in dB by their prominence; a comb is a fundamental whose harmonics are
peaks too (the FOG "ramp peaks" at about 0.95 Hz, §3.2.2).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from pydantic import BaseModel
from scipy import signal

from analysis.paper_settings import PAPER_LOWPASS_HZ, PAPER_OVERLAP, PAPER_SEGMENT_SECONDS

Progress = Callable[[float], None]

BATCH_SAMPLES = 1 << 21  # samples per batch of segments (16 MiB of float64)


class PsdResult(BaseModel):
    """One-sided PSD in ``unit``²/Hz (counts²/Hz unless a scale factor was applied)."""

    frequency: list[float]
    psd: list[float]
    sampling_rate: float
    segment_seconds: float
    nperseg: int
    overlap: float
    n_segments: int
    window: str
    lowpass_hz: float | None
    n_samples: int
    unit: str = "counts"

    @property
    def resolution(self) -> float:
        """Frequency spacing Δf, Hz."""
        return self.sampling_rate / self.nperseg

    def level(self, fmin: float, fmax: float) -> float:
        """Mean PSD over [fmin, fmax] (a white-noise level)."""
        f = np.asarray(self.frequency)
        sel = (f >= fmin) & (f <= fmax)
        if not np.any(sel):
            raise ValueError(f"no PSD bins between {fmin} and {fmax} Hz")
        return float(np.mean(np.asarray(self.psd)[sel]))


def lowpass(data: np.ndarray, sampling_rate: float, cutoff_hz: float, order: int = 4,
            chunk: int = 1 << 20) -> np.ndarray:
    """Causal Butterworth low-pass into a new array, chunk by chunk with the filter state carried."""
    sos = signal.butter(order, cutoff_hz, btype="lowpass", fs=sampling_rate, output="sos")
    x = np.asarray(data, dtype=np.float64)
    out = np.empty_like(x)
    zi = signal.sosfilt_zi(sos) * (x[0] if len(x) else 0.0)  # start settled on the first sample
    for i in range(0, len(x), chunk):
        out[i : i + chunk], zi = signal.sosfilt(sos, x[i : i + chunk], zi=zi)
    return out


def welch_psd(data: np.ndarray | Sequence[np.ndarray], sampling_rate: float, *,
              segment_seconds: float = PAPER_SEGMENT_SECONDS, overlap: float = PAPER_OVERLAP,
              window: str = "hann", lowpass_hz: float | None = PAPER_LOWPASS_HZ, lowpass_order: int = 4,
              scale: float = 1.0, unit: str = "counts", progress: Progress | None = None) -> PsdResult:
    """Welch PSD of one record or of several pieces (segments never span a gap between pieces).

    ``scale`` divides the data (counts per unit → unit); the PSD is divided by scale². A low-pass at
    or above Nyquist is skipped (``lowpass_hz`` is then None in the result).
    """
    pieces = [data] if isinstance(data, np.ndarray) else list(data)
    if not (math.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be a finite number above 0, not {scale}")
    for p in pieces:
        if not np.all(np.isfinite(p)):  # one NaN makes every bin of the PSD NaN
            raise ValueError("the data contain NaN or infinite samples")
    nperseg = int(round(segment_seconds * sampling_rate))
    if nperseg < 8:
        raise ValueError(f"segment of {segment_seconds} s at {sampling_rate} Hz is too short")
    noverlap = int(overlap * nperseg)
    step = nperseg - noverlap
    if not 0 <= overlap < 1 or step < 1:
        raise ValueError(f"overlap must be in [0, 1), not {overlap}")
    usable = [p for p in pieces if len(p) >= nperseg]
    if not usable:
        longest = max((len(p) for p in pieces), default=0)
        raise ValueError(f"no piece holds one segment of {segment_seconds} s "
                         f"({nperseg} samples); the longest has {longest}")
    if lowpass_hz is not None and lowpass_hz >= sampling_rate / 2:
        lowpass_hz = None
    win = signal.get_window(window, nperseg)
    n_freq = nperseg // 2 + 1
    acc = np.zeros(n_freq)
    n_seg_total = sum((len(p) - nperseg) // step + 1 for p in usable)
    batch = max(1, BATCH_SAMPLES // nperseg)
    done = 0
    for piece in usable:
        x = np.asarray(piece, dtype=np.float64)
        if lowpass_hz is not None:
            x = lowpass(x, sampling_rate, lowpass_hz, lowpass_order)
        frames = np.lib.stride_tricks.sliding_window_view(x, nperseg)[::step]  # a view, no copy
        for b in range(0, len(frames), batch):
            seg = frames[b : b + batch] - frames[b : b + batch].mean(axis=1, keepdims=True)
            seg *= win
            spec = np.fft.rfft(seg, axis=1)
            acc += np.einsum("ij,ij->j", spec.real, spec.real) + np.einsum("ij,ij->j", spec.imag, spec.imag)
            done += len(seg)
            if progress is not None:
                progress(done / n_seg_total)
        del x, frames
    # One-sided density: |X|²/(fs·Σw²), doubled except at DC and (even nperseg) Nyquist.
    psd = acc / (n_seg_total * sampling_rate * float(np.sum(win**2)))
    psd[1 : n_freq - 1 if nperseg % 2 == 0 else n_freq] *= 2.0
    psd /= scale * scale
    freq = np.fft.rfftfreq(nperseg, 1.0 / sampling_rate)
    return PsdResult(frequency=freq.tolist(), psd=psd.tolist(), sampling_rate=sampling_rate,
                     segment_seconds=nperseg / sampling_rate, nperseg=nperseg, overlap=overlap,
                     n_segments=n_seg_total, window=window, lowpass_hz=lowpass_hz,
                     n_samples=int(sum(len(p) for p in pieces)), unit=unit)


class Peak(BaseModel):
    """A spectral peak: frequency (parabolic interpolation in dB) and prominence over its surroundings."""

    frequency: float
    prominence_db: float
    level: float  # PSD at the peak bin, unit²/Hz


class CombLine(BaseModel):
    order: int
    frequency: float
    prominence_db: float


class Comb(BaseModel):
    """Harmonics k·f0 present as peaks (FOG ramp peaks: f0 ≈ 0.95 Hz and its multiples)."""

    fundamental: float
    lines: list[CombLine]

    @property
    def n_harmonics(self) -> int:
        return len(self.lines)


def scatter_db(psd: PsdResult) -> float:
    """Standard deviation of one PSD bin in dB: 4.34/√n_eff, n_eff the Welch equivalent averages.

    Overlapping segments are correlated; for white noise Welch (1967) gives
    n_eff = K / (1 + 2 Σ_k (1 − k/K) ρ_k), ρ_k = (Σ w_i w_{i+k·step})² / (Σ w_i²)².
    """
    win = signal.get_window(psd.window, psd.nperseg)
    step = psd.nperseg - int(psd.overlap * psd.nperseg)
    k_count = psd.n_segments
    denom = 1.0
    w2 = float(np.dot(win, win))
    for k in range(1, min(k_count, psd.nperseg // max(step, 1) + 1)):
        shift = k * step
        if shift >= psd.nperseg:
            break
        rho = (float(np.dot(win[:-shift], win[shift:])) / w2) ** 2
        denom += 2.0 * (1.0 - k / k_count) * rho
    return 10.0 / math.log(10.0) / math.sqrt(k_count / denom)


def find_peaks(psd: PsdResult, *, min_prominence_db: float = 3.0, sigma_factor: float = 8.0,
               window_hz: float = 0.5, fmin: float | None = None, fmax: float | None = None,
               max_peaks: int = 60) -> list[Peak]:
    """Peaks of the PSD in dB, strongest first.

    The prominence is measured within ±``window_hz`` so that broad trends do not count. The threshold
    is at least ``sigma_factor`` times the scatter of the estimate itself (``scatter_db``), so that
    short records do not turn noise into peaks: noise alone rarely reaches 6 σ between a maximum and
    the minima around it. By default the first three bins and the band above 0.95 × the low-pass (or
    Nyquist) are left out.
    """
    f = np.asarray(psd.frequency)
    p = np.asarray(psd.psd)
    df = psd.resolution
    top = 0.95 * (psd.lowpass_hz or psd.sampling_rate / 2)
    lo = fmin if fmin is not None else 3 * df
    hi = min(fmax, top) if fmax is not None else top
    sel = np.flatnonzero((f >= lo) & (f <= hi) & (p > 0))
    if len(sel) < 3:
        return []
    db = 10.0 * np.log10(p[sel])
    threshold = max(min_prominence_db, sigma_factor * scatter_db(psd))
    wlen = max(3, int(2 * window_hz / df) | 1)
    idx, props = signal.find_peaks(db, prominence=threshold, wlen=wlen)
    peaks: list[Peak] = []
    for k, prom in zip(idx, props["prominences"], strict=True):
        freq = float(f[sel[k]])
        if 0 < k < len(db) - 1:  # parabola through three dB values
            a, b, c = db[k - 1], db[k], db[k + 1]
            den = a - 2 * b + c
            if den < 0:
                freq += 0.5 * (a - c) / den * df
        peaks.append(Peak(frequency=freq, prominence_db=float(prom), level=float(p[sel[k]])))
    peaks.sort(key=lambda pk: -pk.prominence_db)
    return peaks[:max_peaks]


def find_comb(peaks: Sequence[Peak], resolution: float, *, anchors: Sequence[Peak] | None = None,
              min_lines: int = 3, min_anchored: int = 2, max_misses: int = 3,
              fmax: float | None = None) -> Comb | None:
    """The fundamental f0 with the most harmonics among ``peaks`` (at least ``min_lines`` lines).

    Each candidate is a peak taken as f0; harmonics k·f0 are matched outward within
    max(3Δf, 1 % of f0), refining f0 by least squares (f0 = Σk·f_k/Σk²) after every match so that
    high orders stay on the comb; the search stops after ``max_misses`` missing orders in a row.
    With ``anchors`` (the strong peaks), f0 must be one of them and at least ``min_anchored`` lines
    must be, so that chance alignments of weak noise peaks do not make a comb.
    """
    if not peaks:
        return None
    freqs = np.array([pk.frequency for pk in peaks])
    strong = np.array([pk.frequency for pk in anchors]) if anchors is not None else freqs

    def anchored(f: float) -> bool:
        return bool(len(strong)) and float(np.min(np.abs(strong - f))) <= resolution

    limit = fmax if fmax is not None else float(freqs.max()) + resolution
    best: Comb | None = None
    for cand in sorted(peaks, key=lambda pk: pk.frequency):
        f0 = cand.frequency
        if not anchored(f0):
            continue
        if f0 <= 2 * resolution or 2 * f0 > limit:
            continue
        lines = [CombLine(order=1, frequency=f0, prominence_db=cand.prominence_db)]
        sk2, skf = 1.0, f0
        misses, k = 0, 2
        while k * f0 <= limit and misses < max_misses:
            tol = max(3 * resolution, 0.01 * f0)
            j = int(np.argmin(np.abs(freqs - k * f0)))
            if abs(freqs[j] - k * f0) <= tol:
                lines.append(CombLine(order=k, frequency=float(freqs[j]), prominence_db=peaks[j].prominence_db))
                sk2 += k * k
                skf += k * freqs[j]
                f0 = skf / sk2
                misses = 0
            else:
                misses += 1
            k += 1
        n_anchored = sum(anchored(line.frequency) for line in lines)
        if len(lines) >= min_lines and n_anchored >= min(min_anchored, min_lines) and (
                best is None or len(lines) > best.n_harmonics):
            best = Comb(fundamental=f0, lines=lines)
    return best


COMB_SIGMA_FACTOR = 4.0  # harmonics confirm each other, so comb lines may be weaker than lone peaks


def peaks_and_comb(psd: PsdResult, *, min_prominence_db: float = 3.0) -> tuple[list[Peak], Comb | None]:
    """Peaks (strongest first) and the comb of harmonics, if any, of a PSD."""
    peaks = find_peaks(psd, min_prominence_db=min_prominence_db)
    weak = find_peaks(psd, min_prominence_db=min(min_prominence_db, 2.0), sigma_factor=COMB_SIGMA_FACTOR,
                      max_peaks=400)
    return peaks, find_comb(weak, psd.resolution, anchors=peaks)

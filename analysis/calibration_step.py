"""Accelerometer scale factor from the step table (paper section 2.2), with automatic step detection.

The acceleration channel is integrated twice to a displacement in count·s²; each table step (0.662 mm
on the OSOP manual table) is compared with its input displacement → counts per m/s².

Double integration turns any offset (gravity on the vertical axis, sensor bias) into a parabola, and
white noise into an integrated random walk, so each step is measured locally:
1. detection: the velocity (one integral, median removed) minus its running median over ``hp_s``
   seconds takes out the drift but keeps the ~1 s velocity pulse of a movement (a running *mean*
   would smear each pulse's area into lobes ``hp_s`` wide and widen every detected movement); the
   pulses are found as in :mod:`analysis.motion` (robust threshold, merging, guard in seconds);
2. per step, over the quiet window before and after it (each at most ``window_s`` long, ``guard_s``
   clear of the movement): the acceleration is integrated to velocity, a polynomial trend in time
   (order ``trend_order``, default 1: a velocity offset and a constant acceleration bias) is fitted to
   the velocity in both quiet windows, where the table is at rest, and removed; the corrected velocity
   is integrated to displacement, and the step height is the difference of its means over the two
   windows. Short windows close to the movement are deliberate: with white acceleration noise the
   displacement wanders as t^(3/2), so far-away samples add noise, not information.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from pydantic import Field
from scipy.ndimage import median_filter

from analysis.io import AnalysisInputError, Piece, Segment, read_channel
from analysis.motion import Detection, DetectionOptions, detect_motions, step_windows
from analysis.results import StepCalibrationResult, StepFigure, StepValue, Trace, Window
from analysis.selection import require_live_pieces, select_pieces, span
from analysis.step_stats import Shift, finalize_steps, iso, paired_shift, shift_note, step_result, summarise
from analysis.uncertainty import UncertaintyComponent, combine, component, type_a_component

SF_UNIT = "counts/(m/s²)"


class StepTableOptions(DetectionOptions):
    """Detection defaults for velocity pulses, plus the drift-removal parameters."""

    smooth_s: float = Field(0.1, ge=0.0)
    # integrated noise minus a running median has heavier tails than a normal σ: over 10 min of pure
    # noise its excursions reach 11 σ; table steps are 25–250 σ even for a noisy sensor
    threshold_sigma: float = Field(12.0, gt=0.0)
    hp_s: float = Field(4.0, gt=0.0)  # running-median high-pass of the velocity, for detection only
    window_s: float = Field(0.5, gt=0.0)  # quiet window used on each side of a step
    trend_order: int = Field(1, ge=0, le=3)  # polynomial velocity trend removed per step


def detection_signal(acc: np.ndarray, fs: float, hp_s: float) -> np.ndarray:
    """High-passed velocity (count·s) in which each table movement is one pulse."""
    v = np.cumsum(acc - np.median(acc)) / fs
    w = max(3, int(round(hp_s * fs)))
    # Pad each end with the median of its first/last w samples, not with the edge sample: a piece that
    # ends (at a gap) in the middle of a movement ends at a high velocity, and repeating that value
    # would hide the cut movement instead of showing it touching the edge.
    h = w // 2 + 1
    padded = np.concatenate((np.full(h, np.median(v[:w])), v, np.full(h, np.median(v[-w:]))))
    return v - median_filter(padded, size=w, mode="nearest")[h:-h]


def _step_height(acc: np.ndarray, fs: float, before: tuple[int, int], after: tuple[int, int],
                 order: int) -> tuple[float, float, float]:
    """(height, level before, level after) in count·s² from the samples ``before[0]:after[1]``."""
    b0, b1 = before
    a0, a1 = after
    seg = acc[b0:a1] - np.median(acc[b0:b1])
    v = np.cumsum(seg) / fs
    t = np.arange(seg.size) / fs
    quiet = np.concatenate((np.arange(0, b1 - b0), np.arange(a0 - b0, a1 - b0)))
    coef = np.polynomial.polynomial.polyfit(t[quiet], v[quiet], order)
    z = np.cumsum(v - np.polynomial.polynomial.polyval(t, coef)) / fs
    lb = float(z[: b1 - b0].mean())
    la = float(z[a0 - b0:].mean())
    return la - lb, lb, la


def measure_table_steps(
    piece: Piece, det: Detection, options: StepTableOptions, piece_no: int = 0, first_index: int = 0,
) -> list[StepValue]:
    """Signed step heights (count·s²) of one contiguous piece."""
    fs = piece.sampling_rate
    steps: list[StepValue] = []
    for j, w in enumerate(step_windows(det, fs, options, cap_s=options.window_s)):
        m = w.motion
        height = None
        before = after = None
        if w.before is not None and w.after is not None:
            height, lb, la = _step_height(piece.data, fs, w.before, w.after, options.trend_order)
            before = Window(start=piece.start + w.before[0] / fs, end=piece.start + w.before[1] / fs,
                            n=w.before[1] - w.before[0], level=lb)
            after = Window(start=piece.start + w.after[0] / fs, end=piece.start + w.after[1] / fs,
                           n=w.after[1] - w.after[0], level=la)
        t = piece.start + m.peak / fs
        sign = 1 if m.peak_value > 0 else -1  # direction of the movement, independent of the noise
        steps.append(StepValue(
            index=first_index + j, piece=piece_no, time=t, time_iso=iso(t), sign=sign,
            height=height, scale_factor=None, accepted=False, reason=w.reason,
            motion_start=piece.start + m.start / fs, motion_end=piece.start + m.end / fs,
            peak=m.peak_value, before=before, after=after,
        ))
    return steps


def _all_steps(pieces: Sequence[Piece], dets: Sequence[Detection], options: StepTableOptions) -> list[StepValue]:
    steps: list[StepValue] = []
    for k, (p, d) in enumerate(zip(pieces, dets, strict=True)):
        steps.extend(measure_table_steps(p, d, options, k, first_index=len(steps)))
    return steps


def step_budget_components(
    sf: float, height_mm: float, height_tol_mm: float, fs: float, time_base_ppm: float,
    window_shift: Shift | None, guard_s: float,
) -> list[UncertaintyComponent]:
    """Type B lines of a step-table budget: table displacement, time base, quiet-window definition."""
    out = [
        component("table displacement h (gauge)", height_mm, "mm", height_tol_mm, "rectangular",
                  -sf / height_mm, note="nominal step of the table; gauge tolerance"),
        component("time base (sampling rate)", fs, "Hz", fs * time_base_ppm * 1e-6, "rectangular",
                  -2.0 * sf / fs, note=f"±{time_base_ppm:g} ppm crystal; displacement ∝ 1/fs²"),
    ]
    if window_shift is not None:
        out.append(component(f"quiet-window definition (guard {guard_s:g} s vs {2 * guard_s:g} s)", 0.0,
                             SF_UNIT, window_shift.mean, "rectangular", 1.0, note=shift_note(window_shift)))
    return out


def step_scale_factor(
    pieces: Sequence[Piece],
    height_mm: float = 0.662,
    *,
    height_tol_mm: float = 0.0005,
    options: StepTableOptions | None = None,
    time_base_ppm: float = 20.0,
    with_figure: bool = True,
) -> StepCalibrationResult:
    """Scale factor (counts per m/s²) of an accelerometer channel from step-table steps of ``height_mm``.

    Raises :class:`AnalysisInputError` for a dead channel or when no step can be measured.
    """
    if not pieces:
        raise AnalysisInputError("no data to analyse")
    if height_mm <= 0:
        raise AnalysisInputError(f"step height must be positive, got {height_mm:g} mm")
    channel = pieces[0].channel
    require_live_pieces(pieces, channel)
    opt = options or StepTableOptions()
    h_m = height_mm * 1e-3
    # Resolution of the velocity: the counts' mean is known to about one count, and integrated over the
    # ~1 s of a movement that is ~1 count·s; finer "noise" than that is rounding, not motion.
    dets = [detect_motions(detection_signal(p.data, p.sampling_rate, opt.hp_s), p.sampling_rate, opt,
                           resolution=1.0) for p in pieces]
    steps = finalize_steps(_all_steps(pieces, dets, opt), h_m, opt.outlier_sigma, opt.outlier_rel,
                           height_unit="count·s²")
    summ = summarise(steps, channel)
    sf = summ.stats.mean
    wide = opt.model_copy(update={"guard_s": 2.0 * opt.guard_s})
    wide_steps = finalize_steps(_all_steps(pieces, dets, wide), h_m, opt.outlier_sigma, opt.outlier_rel)
    shift = paired_shift(steps, wide_steps)
    fs = float(np.mean([p.sampling_rate for p in pieces]))
    comps: list[UncertaintyComponent] = []
    notes: list[str] = []
    if summ.stats.u is not None:
        comps.append(type_a_component("repeatability of the steps (Type A)", summ.stats, SF_UNIT))
    else:
        notes.append("a single step: no Type A evaluation possible")
    comps += step_budget_components(sf, height_mm, height_tol_mm, fs, time_base_ppm, shift, opt.guard_s)
    budget = combine(f"scale factor {channel} (step table)", sf, SF_UNIT, comps)
    figure = None
    if with_figure:
        traces = []
        for k, p in enumerate(pieces):
            v = np.cumsum(p.data - np.median(p.data)) / p.sampling_rate
            traces.append(Trace.from_array(f"{channel} velocity (median removed), piece {k}", "count·s",
                                           p.start, p.sampling_rate, v))
        figure = StepFigure(traces=traces)
    params: dict[str, float | int | str | None] = {
        "height_mm": height_mm, "height_tol_mm": height_tol_mm, "time_base_ppm": time_base_ppm,
        **opt.model_dump(),
    }
    return step_result(
        "step", channel, summ, steps, pieces, unit=SF_UNIT, input_value=h_m, input_unit="m",
        height_unit="count·s²", budget=budget, parameters=params, notes=notes, figure=figure,
    )


def analyze_step(
    sources: Sequence[str | Path],
    channel: str = "HNZ",
    *,
    segments: Sequence[Segment] | None = None,
    pattern: str | None = None,
    height_mm: float = 0.662,
    height_tol_mm: float = 0.0005,
    options: StepTableOptions | None = None,
    time_base_ppm: float = 20.0,
    with_figure: bool = True,
) -> StepCalibrationResult:
    """Read ``channel`` from ``sources``, keep the windows of the ``segments`` matching ``pattern``
    (every segment's without one: the caller chooses which) and run :func:`step_scale_factor`."""
    pattern = pattern or "*"
    pieces = read_channel(sources, channel, span(segments, pattern))
    if segments is not None:
        pieces = select_pieces(pieces, segments, pattern)
    return step_scale_factor(pieces, height_mm, height_tol_mm=height_tol_mm, options=options,
                             time_base_ppm=time_base_ppm, with_figure=with_figure)

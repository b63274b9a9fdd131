"""FOG scale factor from the tilt table (paper section 2.1).

The rate channel is integrated once to an angle in count·s; each table movement shows as a rate peak
and as a step of the angle between two flat sections. The step height (difference of the flat means)
divided by the input angle θ = arcsin(a·h/L) is the scale factor in counts per rad/s.

What the paper leaves implicit and this module makes explicit:
- The channel carries a constant offset (sensor bias + the earth-rate component on that axis, a few
  hundred counts) which, integrated, would tilt every flat. A polynomial (order ``bias_order``, default
  1: offset and a slow drift) is fitted to the rate of the quiet samples only and removed before
  integrating, so the flats are flat and the step heights unbiased.
- Each contiguous piece (data between gaps) is integrated on its own; a movement that touches a piece
  edge has no flat on one side and is dropped rather than mis-measured.
- Flats are the samples between movements with a guard of ``guard_s`` seconds after the end and before
  the start of each movement (the paper: 50 samples around the peak at 100 Hz). By default a flat
  shared by two steps is split at its middle (see :func:`analysis.motion.step_windows`);
  ``flat_mode="full"`` is the paper's whole-flat averaging.
- Steps alternate up and down; the scale factor is the magnitude, the per-step list keeps the sign.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from analysis.geometry import TiltGeometry
from analysis.io import AnalysisInputError, Piece, Segment, read_channel
from analysis.motion import Detection, DetectionOptions, detect_motions, quiet_mask, step_windows
from analysis.results import StepCalibrationResult, StepFigure, StepValue, Trace, Window
from analysis.selection import require_live_pieces, select_pieces, span
from analysis.step_stats import Shift, finalize_steps, iso, paired_shift, shift_note, step_result, summarise
from analysis.uncertainty import UncertaintyComponent, combine, component, type_a_component

SF_UNIT = "counts/(rad/s)"


def remove_bias(data: np.ndarray, fs: float, quiet: np.ndarray, order: int) -> np.ndarray:
    """``data`` minus a polynomial in time fitted to its quiet samples (offset and slow drift)."""
    n = data.size
    t = (np.arange(n) - 0.5 * n) / fs  # centred: a well-conditioned fit even for long pieces
    if quiet.sum() <= 2 * (order + 1):
        return data - np.median(data)
    coef = np.polynomial.polynomial.polyfit(t[quiet], data[quiet], order)
    return data - np.polynomial.polynomial.polyval(t, coef)


def _level(prefix: np.ndarray, win: tuple[int, int]) -> float:
    i0, i1 = win
    return float((prefix[i1] - prefix[i0]) / (i1 - i0))


def measure_tilt_steps(
    piece: Piece, det: Detection, options: DetectionOptions, piece_no: int = 0, bias_order: int = 1,
    first_index: int = 0,
) -> tuple[list[StepValue], np.ndarray]:
    """Signed step heights (count·s) of one contiguous piece, and its bias-free integrated angle."""
    fs = piece.sampling_rate
    x = piece.data
    guard = int(round(options.guard_s * fs))
    quiet = quiet_mask(x.size, det.motions, guard)
    angle = np.cumsum(remove_bias(x, fs, quiet, bias_order)) / fs
    prefix = np.concatenate(([0.0], np.cumsum(angle)))
    steps: list[StepValue] = []
    for j, w in enumerate(step_windows(det, fs, options)):
        m = w.motion
        before = after = None
        height = None
        if w.before is not None and w.after is not None:
            lb, la = _level(prefix, w.before), _level(prefix, w.after)
            height = la - lb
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
    return steps, angle


def _all_steps(
    pieces: Sequence[Piece], dets: Sequence[Detection], options: DetectionOptions, bias_order: int
) -> tuple[list[StepValue], list[np.ndarray]]:
    steps: list[StepValue] = []
    angles: list[np.ndarray] = []
    for k, (p, d) in enumerate(zip(pieces, dets, strict=True)):
        s, a = measure_tilt_steps(p, d, options, k, bias_order, first_index=len(steps))
        steps.extend(s)
        angles.append(a)
    return steps, angles


def tilt_budget_components(
    sf: float, theta: float, fs: float, *, geometry: TiltGeometry | None, angle_tol_rad: float,
    time_base_ppm: float, flat_shift: Shift | None, guard_s: float,
) -> list[UncertaintyComponent]:
    """Type B lines of a tilt-table budget (geometry or given angle, time base, flat definition)."""
    out: list[UncertaintyComponent] = []
    if geometry is not None:
        da, dh, dl = geometry.partials()
        k = -sf / theta  # ∂SF/∂θ
        src = geometry.sources
        out += [
            component("lever factor a", geometry.lever, "1", geometry.lever_tol, "rectangular", k * da,
                      note=src.get("lever_factor", "position of the bridge on the rolling lever")
                      if geometry.lever_tol > 0 or "lever_factor" in src else
                      "no tolerance stated (rig file geometry.lever_factor_tolerance): taken as exact"),
            component("table step h (gauge)", geometry.height_mm, "mm", geometry.height_tol_mm, "rectangular",
                      k * dh, note=src.get("tilt_step", f"gauge {geometry.height_mm:g} ± {geometry.height_tol_mm:g} mm; "
                                           "the stroke's variation from step to step is in the Type A")),
            component("bridge length L", geometry.length_mm, "mm", geometry.length_tol_mm, "rectangular",
                      k * dl, note=src.get("bridge_length", f"±{geometry.length_tol_mm:g} mm (rig file)")),
        ]
        if geometry.alignment_tol_rad > 0:
            # the sensing axis turned by α from the tilt axis sees θ·cos α, in either position: one-sided,
            # so it does not average out under the 180° turn
            a = geometry.alignment_tol_rad
            out.append(component("alignment on the bridge (θ·cos α, one-sided)", 0.0, "1", 1.0 - math.cos(a),
                                 "rectangular", sf, note=src.get("alignment", f"placement within ±{math.degrees(a):g}°")
                                 + f"; reads low by at most {1.0 - math.cos(a):.2g}"))
    else:
        out.append(component("input angle θ (given)", theta, "rad", angle_tol_rad, "rectangular", -sf / theta))
    out.append(component("time base (sampling rate)", fs, "Hz", fs * time_base_ppm * 1e-6, "rectangular",
                         -sf / fs, note=f"±{time_base_ppm:g} ppm crystal; step height ∝ 1/fs"))
    if flat_shift is not None:
        out.append(component(f"flat-section definition (guard {guard_s:g} s vs {2 * guard_s:g} s)", 0.0,
                             SF_UNIT, flat_shift.mean, "rectangular", 1.0, note=shift_note(flat_shift)))
    return out


def tilt_scale_factor(
    pieces: Sequence[Piece],
    geometry: TiltGeometry | None = None,
    *,
    angle_rad: float | None = None,
    angle_tol_rad: float = 0.0,
    options: DetectionOptions | None = None,
    bias_order: int = 1,
    time_base_ppm: float = 20.0,
    with_figure: bool = True,
) -> StepCalibrationResult:
    """Scale factor (counts per rad/s) of a FOG rate channel from tilt-table steps.

    ``pieces``: contiguous pieces of one channel (raw counts). The input angle is ``angle_rad`` when
    given (with rectangular tolerance ``angle_tol_rad``), else ``geometry.angle()`` (default: the
    paper's a = 1/3, h = 1 mm, L = 405 mm → 8.23e-4 rad). Raises :class:`AnalysisInputError` for a
    dead channel or when no step can be measured.
    """
    if not pieces:
        raise AnalysisInputError("no data to analyse")
    channel = pieces[0].channel
    require_live_pieces(pieces, channel)
    opt = options or DetectionOptions()
    if angle_rad is None:
        geometry = geometry or TiltGeometry()
        theta = geometry.angle()
    else:
        geometry = None
        theta = float(angle_rad)
    if theta <= 0:
        raise AnalysisInputError(f"input angle must be positive, got {theta:g} rad")
    dets = [detect_motions(p.data, p.sampling_rate, opt) for p in pieces]
    raw, angles = _all_steps(pieces, dets, opt, bias_order)
    steps = finalize_steps(raw, theta, opt.outlier_sigma, opt.outlier_rel, height_unit="count·s")
    summ = summarise(steps, channel)
    sf = summ.stats.mean
    # the same movements with a doubled guard: how much the flat definition moves the result
    wide = opt.model_copy(update={"guard_s": 2.0 * opt.guard_s})
    wide_steps = finalize_steps(_all_steps(pieces, dets, wide, bias_order)[0], theta, opt.outlier_sigma, opt.outlier_rel)
    shift = paired_shift(steps, wide_steps)
    fs = float(np.mean([p.sampling_rate for p in pieces]))
    comps = []
    notes: list[str] = []
    if summ.stats.u is not None:
        comps.append(type_a_component("repeatability of the steps (Type A)", summ.stats, SF_UNIT))
    else:
        notes.append("a single step: no Type A evaluation possible")
    if opt.flat_mode == "full":
        notes.append("flat_mode=full: neighbouring steps share flats, so s/√n underestimates the Type A "
                     "uncertainty of the mean")
    comps += tilt_budget_components(sf, theta, fs, geometry=geometry, angle_tol_rad=angle_tol_rad,
                                    time_base_ppm=time_base_ppm, flat_shift=shift, guard_s=opt.guard_s)
    budget = combine(f"scale factor {channel} (tilt table)", sf, SF_UNIT, comps)
    params: dict[str, float | int | str | None] = {
        "theta_rad": theta, "bias_order": bias_order, "time_base_ppm": time_base_ppm,
        **opt.model_dump(),
    }
    if geometry is not None:
        params.update({f"geometry_{k}": v for k, v in geometry.model_dump(exclude={"sources"}).items()})
    figure = None
    if with_figure:
        figure = StepFigure(traces=[
            Trace.from_array(f"{channel} angle, piece {k}", "count·s", p.start, p.sampling_rate, a)
            for k, (p, a) in enumerate(zip(pieces, angles, strict=True))
        ])
    return step_result(
        "tilt", channel, summ, steps, pieces, unit=SF_UNIT, input_value=theta, input_unit="rad",
        height_unit="count·s", budget=budget, parameters=params, notes=notes, figure=figure,
    )


def analyze_tilt(
    sources: Sequence[str | Path],
    channel: str = "HJY",
    *,
    segments: Sequence[Segment] | None = None,
    pattern: str | None = None,
    geometry: TiltGeometry | None = None,
    angle_rad: float | None = None,
    angle_tol_rad: float = 0.0,
    options: DetectionOptions | None = None,
    bias_order: int = 1,
    time_base_ppm: float = 20.0,
    with_figure: bool = True,
) -> StepCalibrationResult:
    """Read ``channel`` from ``sources`` (miniSEED files, folders, run directories), keep the windows of
    the ``segments`` matching ``pattern`` (every segment's without one: the caller chooses which) and run
    :func:`tilt_scale_factor`."""
    pattern = pattern or "*"
    pieces = read_channel(sources, channel, span(segments, pattern))
    if segments is not None:
        pieces = select_pieces(pieces, segments, pattern)
    return tilt_scale_factor(pieces, geometry, angle_rad=angle_rad, angle_tol_rad=angle_tol_rad,
                             options=options, bias_order=bias_order, time_base_ppm=time_base_ppm,
                             with_figure=with_figure)

"""Scale factors against constant earth signals: the earth's rotation (FOGs) and gravity (vertical MEMS).

Paper sections 2.1 and 2.2: a quiet recording is cut into sections of N points (6001 at 100 Hz = 60 s)
and, per section, the mean output is compared with the input:
- vertical = |mean HJZ| / (Ω sin φ), horizontal = √(mean HJX² + mean HJY²) / (Ω cos φ) (the heading
  need not be known), total = √(Σ of the three squared means) / Ω (the orientation need not be known);
- gravity = |mean HNZ| / g.
Mean and sample standard deviation over the sections are the result.

Sections never span a gap: they are laid out inside the time spans where every channel used has
contiguous data. Their Type A is that of batch means (:mod:`analysis.section_stats`): the sections
of a quiet recording are not independent.

A static recording in one orientation cannot tell the sensor bias from the earth signal. The result
then carries the bias in its budget, from the limits a data sheet states (:class:`BiasLimits`: the
turn-on value and its drift since power-on, both rectangular), or, without such limits, it is
*indicative*: a value without an uncertainty and without a verdict. A known bias can be subtracted
(``bias_counts``). The multi-position method (:mod:`analysis.earth_multiposition`) separates it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from pydantic import BaseModel

from analysis.io import AnalysisInputError, Piece, Segment, read_channel
from analysis.results import EarthRotationResult, GravityResult, SectionFigure, SectionScaleFactor
from analysis.section_stats import section_type_a
from analysis.selection import require_live_pieces, select_pieces, span
from analysis.uncertainty import UncertaintyComponent, combine, component

EARTH_RATE = 7.292115e-5  # rad/s (IERS/WGS84 nominal), given to 7 digits
EARTH_RATE_TOL = 5e-12  # rad/s: half a unit of the last digit given
GYRO_UNIT = "counts/(rad/s)"
ACC_UNIT = "counts/(m/s²)"
INDICATIVE = "indicative — bias not separated"


class BiasLimits(BaseModel):
    """What bounds a bias one orientation cannot separate: rectangular half-widths of the turn-on value
    (rad/s or m/s²) and of its drift per second since power-on, as a data sheet states them."""

    bias: float
    drift: float = 0.0
    source: str = "data sheet"


def _bias_lines(sf: float, reference: float, limits: BiasLimits, since_s: float | None, what: str,
                unit: str, sens: float = 1.0) -> list[UncertaintyComponent]:
    """The bias lines of a one-orientation result: r = S·(ref + b), so ∂SF/∂b = SF/ref (times ``sens``,
    the share of the bias along the reference direction)."""
    c = sens * sf / reference
    out = [component(f"{what} bias, turn-on (not separable)", 0.0, unit, limits.bias, "rectangular", c,
                     note=f"±{limits.bias:.3g} {unit} ({limits.source})")]
    if limits.drift > 0 and since_s is not None:
        out.append(component(f"{what} bias drift since power-on", 0.0, unit, limits.drift * since_s,
                             "rectangular", c,
                             note=f"±{limits.drift:.3g} {unit}/s for {since_s / 3600:.3g} h ({limits.source})"))
    return out


def common_spans(channels: Sequence[Sequence[Piece]]) -> list[tuple[float, float]]:
    """Time spans [start, end) covered by a contiguous piece of every channel."""
    spans = [(p.start, p.end) for p in channels[0]]
    for pieces in channels[1:]:
        other = [(p.start, p.end) for p in pieces]
        spans = [(max(a0, b0), min(a1, b1)) for a0, a1 in spans for b0, b1 in other
                 if min(a1, b1) > max(a0, b0)]
    return sorted(spans)


def section_means(
    channels: Sequence[Sequence[Piece]], points: int
) -> tuple[np.ndarray, np.ndarray, float]:
    """Per-section means (array sections × channels, counts), section start times, sampling rate.

    Sections of ``points`` samples follow one another inside each common span; the tail shorter than a
    section is left out. Means come from cumulative sums, so the cost is one pass over the data.
    """
    rates = {p.sampling_rate for pieces in channels for p in pieces}
    if len(rates) != 1:
        raise AnalysisInputError(f"channels have different sampling rates {sorted(rates)}")
    fs = rates.pop()
    starts: list[np.ndarray] = []
    means: list[np.ndarray] = []
    for t0, t1 in common_spans(channels):
        n_sec = int(math.floor((t1 - t0) * fs + 1e-6)) // points
        if n_sec == 0:
            continue
        cols = []
        for pieces in channels:
            # the span is an intersection of pieces, so exactly one piece of each channel holds it
            holders = [q for q in pieces if q.start <= t0 + 0.5 / fs and q.end >= t1 - 0.5 / fs]
            if not holders:
                raise AnalysisInputError(f"channel {pieces[0].channel}: pieces overlap inconsistently")
            p = holders[0]
            i0 = int(round((t0 - p.start) * fs))
            prefix = np.concatenate(([0.0], np.cumsum(p.data[i0: i0 + n_sec * points])))
            edges = np.arange(n_sec + 1) * points
            cols.append((prefix[edges[1:]] - prefix[edges[:-1]]) / points)
        means.append(np.column_stack(cols))
        starts.append(t0 + np.arange(n_sec) * points / fs)
    if not means:
        raise AnalysisInputError(
            f"no complete section of {points} points ({points / fs:g} s) in the common data of the channels"
        )
    return np.vstack(means), np.concatenate(starts), fs


def section_points(section_s: float, fs: float) -> int:
    """Points per section: section_s·fs + 1, as the paper's 6001 points for 60 s at 100 Hz."""
    return int(round(section_s * fs)) + 1


def _section_result(values: np.ndarray, reference: float, ref_unit: str, unit: str, measurand: str,
                    type_b: list[UncertaintyComponent], indicative: bool) -> SectionScaleFactor:
    ta = section_type_a([values])
    st = ta.stats
    if indicative:
        return SectionScaleFactor(scale_factor=st.mean, std=st.std, n_sections=st.n, reference=reference,
                                  reference_unit=ref_unit, values=[float(v) for v in values], uncertainty=None,
                                  indicative=INDICATIVE)
    comps = [component("scatter of the sections (Type A, batch means)", st.mean, unit, st.u or 0.0, "normal",
                       1.0, divisor=1.0, dof=float(st.dof), type="A", note=ta.note)] if st.u is not None else []
    budget = combine(measurand, st.mean, unit, comps + type_b)
    return SectionScaleFactor(scale_factor=st.mean, std=st.std, n_sections=st.n, reference=reference,
                              reference_unit=ref_unit, values=[float(v) for v in values], uncertainty=budget)


def _since_power_on(starts: np.ndarray, section_s: float, power_on: float | None) -> float | None:
    """Mean time of the sections since the sensor was powered on (None when that is not known)."""
    if power_on is None or starts.size == 0:
        return None
    return max(0.0, float(starts.mean()) + section_s / 2.0 - power_on)


def earth_rotation_scale_factors(
    x: Sequence[Piece],
    y: Sequence[Piece],
    z: Sequence[Piece],
    latitude_deg: float,
    *,
    section_s: float = 60.0,
    points: int | None = None,
    latitude_tol_deg: float = 0.01,
    level_tol_deg: float = 0.1,
    bias_counts: tuple[float, float, float] = (0.0, 0.0, 0.0),
    bias_limits: BiasLimits | None = None,
    misalignment_tol_rad: float = 0.0,
    power_on: float | None = None,
    with_figure: bool = True,
) -> EarthRotationResult:
    """FOG scale factors (counts per rad/s) from a quiet recording against the earth's rotation.

    ``x``, ``y``: the two horizontal gyro channels, ``z`` the vertical one (pieces of raw counts).
    ``points``: section length in samples (default ``section_s``·fs + 1). Type B: latitude (±
    ``latitude_tol_deg``, rectangular), levelling of the vertical axis (±``level_tol_deg``: a spirit
    level; it moves the vertical scale factor by δ·cot φ and the horizontal one by δ·tan φ at most, and
    leaves the total unchanged), Ω to its 7 given digits, the gyros' misalignment (each sensing axis
    leaning by up to ±``misalignment_tol_rad`` towards each other one sees that much of their earth
    rate), and the bias: ``bias_limits`` (turn-on and its drift over the time since ``power_on``, clock
    seconds), or without them the results are indicative (no uncertainty, no verdict).
    """
    names = {"x": x[0].channel if x else "?", "y": y[0].channel if y else "?", "z": z[0].channel if z else "?"}
    for role, pieces in (("x", x), ("y", y), ("z", z)):
        require_live_pieces(pieces, names[role])
    if not 0.0 < abs(latitude_deg) < 90.0:
        raise AnalysisInputError(f"latitude {latitude_deg:g}° must be strictly between -90° and 90° (not 0)")
    fs0 = x[0].sampling_rate
    n_pts = points or section_points(section_s, fs0)
    means, starts, fs = section_means([x, y, z], n_pts)
    means = means - np.asarray(bias_counts, dtype=np.float64)
    phi = math.radians(latitude_deg)
    om = EARTH_RATE
    ref_v, ref_h = om * abs(math.sin(phi)), om * math.cos(phi)
    sf_v = np.abs(means[:, 2]) / ref_v
    sf_h = np.hypot(means[:, 0], means[:, 1]) / ref_h
    sf_t = np.sqrt(np.sum(means**2, axis=1)) / om
    delta = math.radians(level_tol_deg)
    cot, tan = 1.0 / math.tan(abs(phi)), math.tan(abs(phi))
    # without a known power-on the data's own start is the latest it can have been (the drift line is
    # then a lower bound)
    since = _since_power_on(starts, n_pts / fs, power_on if power_on is not None else min(p.start for p in z))
    mis = misalignment_tol_rad

    def type_b(sf: float, ref: float, lat_sens: float, level_rel: float | None,
               mis_rel: float) -> list[UncertaintyComponent]:
        out = [component("latitude φ", latitude_deg, "deg", latitude_tol_deg, "rectangular",
                         lat_sens * sf * math.pi / 180.0, note=f"±{latitude_tol_deg:g}° (site coordinates)"),
               component("earth rotation rate Ω", om, "rad/s", EARTH_RATE_TOL, "rectangular", -sf / om,
                         note="7.292115e-5 rad/s, rounding of the last digit")]
        if level_rel is not None:
            out.append(component("levelling of the vertical axis", 0.0, "rad", delta, "rectangular",
                                 level_rel * sf, note=f"±{level_tol_deg:g}° (the rig file's levelling tolerance)"))
        if mis > 0 and mis_rel > 0:
            out.append(component("misalignment of the gyros (sees the other axes' earth rate)", 0.0, "rad", mis,
                                 "rectangular", mis_rel * sf, note=f"±{mis * 1e3:.3g} mrad towards each other axis"))
        if bias_limits is not None:
            out += _bias_lines(sf, ref, bias_limits, since, "gyro", "rad/s")
        return out

    mv, mh, mt = float(sf_v.mean()), float(sf_h.mean()), float(sf_t.mean())
    indicative = bias_limits is None
    # d ln(1/sin φ)/dφ = −cot φ; d ln(1/cos φ)/dφ = tan φ; the total does not depend on φ. A vertical
    # gyro leaning by m towards a horizontal axis sees m·Ω cos φ more: relative m·cot φ; a horizontal
    # one m·tan φ from the vertical rate (and at most m/√2 from the other horizontal axis)
    vertical = _section_result(sf_v, ref_v, "rad/s", GYRO_UNIT, f"scale factor {names['z']} (earth rotation, vertical)",
                               type_b(mv, ref_v, -cot, cot, cot), indicative)
    horizontal = _section_result(sf_h, ref_h, "rad/s", GYRO_UNIT,
                                 f"scale factor {names['x']}/{names['y']} (earth rotation, horizontal)",
                                 type_b(mh, ref_h, tan, tan, math.hypot(tan, math.sqrt(0.5))), indicative)
    total = _section_result(sf_t, om, "rad/s", GYRO_UNIT, "scale factor, all gyros (earth rotation, total)",
                            type_b(mt, om, 0.0, None, math.sqrt(2.0 / 3.0)), indicative)
    if bias_limits is None:
        notes = [f"{INDICATIVE}: a static recording in one orientation cannot tell the sensor bias from the "
                 "earth rate, and no bias limits were given; no uncertainty is stated"]
    else:
        notes = ["the sensor bias is not separated from the earth rate in a static recording: it is in the "
                 f"budget as the {bias_limits.source}'s limits"]
    figure = None
    if with_figure:
        figure = SectionFigure(section_start=[float(t) for t in starts],
                               means={names[r]: [float(v) for v in means[:, i]] for i, r in enumerate("xyz")})
    return EarthRotationResult(
        vertical=vertical, horizontal=horizontal, total=total, n_sections=int(means.shape[0]),
        section_points=n_pts, section_s=n_pts / fs, latitude_deg=latitude_deg, earth_rate=om,
        channels=names, parameters={"latitude_tol_deg": latitude_tol_deg, "level_tol_deg": level_tol_deg,
                                    "bias_limit_rad_s": bias_limits.bias if bias_limits else None,
                                    "bias_drift_limit_rad_s2": bias_limits.drift if bias_limits else None,
                                    "misalignment_tol_rad": mis, "since_power_on_s": since, "sampling_rate": fs},
        notes=notes, figure=figure,
    )


def gravity_scale_factor(
    pieces: Sequence[Piece],
    g: float = 9.80782,
    *,
    section_s: float = 60.0,
    points: int | None = None,
    g_tol: float = 0.001,
    level_tol_deg: float = 0.1,
    bias_counts: float = 0.0,
    bias_limits: BiasLimits | None = None,
    misalignment_tol_rad: float = 0.0,
    power_on: float | None = None,
    with_figure: bool = True,
) -> GravityResult:
    """Vertical accelerometer scale factor (counts per m/s²) against local gravity ``g`` (m/s²).

    ``g_tol``: rectangular half-width of the g reference (the rig file's ``gravity_uncertainty``).
    Levelling (±``level_tol_deg``) and the axis' misalignment (±``misalignment_tol_rad``) enter as
    g·cos δ: one-sided and second order. The bias: ``bias_limits`` (m/s²), or indicative without them.
    """
    if not pieces:
        raise AnalysisInputError("no data to analyse")
    channel = pieces[0].channel
    require_live_pieces(pieces, channel)
    if g <= 0:
        raise AnalysisInputError(f"g must be positive, got {g:g}")
    n_pts = points or section_points(section_s, pieces[0].sampling_rate)
    means, starts, fs = section_means([pieces], n_pts)
    m = means[:, 0] - bias_counts
    sf = np.abs(m) / g
    ta = section_type_a([sf])
    st = ta.stats
    delta = math.radians(level_tol_deg)
    comps = [component("scatter of the sections (Type A, batch means)", st.mean, ACC_UNIT, st.u or 0.0, "normal",
                       1.0, divisor=1.0, dof=float(st.dof), type="A", note=ta.note)] if st.u is not None else []
    comps += [
        component("local gravity g", g, "m/s²", g_tol, "rectangular", -st.mean / g,
                  note=f"±{g_tol:g} m/s² (the rig file's gravity uncertainty)"),
        # a tilt δ shows g·cos δ ≈ g(1 − δ²/2): a one-sided relative change of at most δ²/2
        component("levelling of the vertical axis (g·cos δ)", 0.0, "1", delta**2 / 2.0, "rectangular", st.mean,
                  note=f"±{level_tol_deg:g}° (the rig file's levelling tolerance); second order"),
    ]
    if misalignment_tol_rad > 0:
        comps.append(component("misalignment of the axis (g·cos m)", 0.0, "1", misalignment_tol_rad**2,
                               "rectangular", st.mean, note=f"±{misalignment_tol_rad * 1e3:.3g} mrad towards "
                               "each other axis; second order"))
    since = _since_power_on(starts, n_pts / fs, power_on if power_on is not None else min(p.start for p in pieces))
    if bias_limits is not None:
        comps += _bias_lines(st.mean, g, bias_limits, since, "accelerometer", "m/s²")
    indicative = bias_limits is None
    budget = None if indicative else combine(f"scale factor {channel} (gravity)", st.mean, ACC_UNIT, comps)
    figure = None
    if with_figure:
        figure = SectionFigure(section_start=[float(t) for t in starts], means={channel: [float(v) for v in m]})
    note = (f"{INDICATIVE}: a static recording in one orientation cannot tell the accelerometer bias from g, "
            "and no bias limits were given; no uncertainty is stated" if bias_limits is None else
            f"the accelerometer bias is not separated from g in a static recording: it is in the budget as the "
            f"{bias_limits.source}'s limits")
    return GravityResult(
        channel=channel, scale_factor=st.mean, std=st.std, n_sections=st.n, section_points=n_pts,
        section_s=n_pts / fs, g=g, values=[float(v) for v in sf], uncertainty=budget,
        indicative=INDICATIVE if indicative else None,
        parameters={"g_tol": g_tol, "level_tol_deg": level_tol_deg,
                    "bias_limit": bias_limits.bias if bias_limits else None,
                    "bias_drift_limit": bias_limits.drift if bias_limits else None,
                    "misalignment_tol_rad": misalignment_tol_rad, "since_power_on_s": since, "sampling_rate": fs},
        notes=[note], figure=figure,
    )


def _read(sources: Sequence[str | Path], channel: str, segments: Sequence[Segment] | None,
          pattern: str) -> list[Piece]:
    pieces = read_channel(sources, channel, span(segments, pattern))
    return select_pieces(pieces, segments, pattern) if segments is not None else pieces


def analyze_earth_rotation(
    sources: Sequence[str | Path],
    latitude_deg: float,
    *,
    channels: tuple[str, str, str] = ("HJX", "HJY", "HJZ"),
    segments: Sequence[Segment] | None = None,
    pattern: str = "*",
    section_s: float = 60.0,
    points: int | None = None,
    latitude_tol_deg: float = 0.01,
    level_tol_deg: float = 0.1,
    bias_counts: tuple[float, float, float] = (0.0, 0.0, 0.0),
    bias_limits: BiasLimits | None = None,
    misalignment_tol_rad: float = 0.0,
    power_on: float | None = None,
    with_figure: bool = True,
) -> EarthRotationResult:
    """Read the gyro channels (horizontal, horizontal, vertical) from ``sources``, keep the windows of
    the ``segments`` matching ``pattern`` (every segment's by default: the caller chooses which) and run
    :func:`earth_rotation_scale_factors`."""
    x, y, z = (_read(sources, ch, segments, pattern) for ch in channels)
    return earth_rotation_scale_factors(
        x, y, z, latitude_deg, section_s=section_s, points=points, latitude_tol_deg=latitude_tol_deg,
        level_tol_deg=level_tol_deg, bias_counts=bias_counts, bias_limits=bias_limits,
        misalignment_tol_rad=misalignment_tol_rad, power_on=power_on, with_figure=with_figure,
    )


def analyze_gravity(
    sources: Sequence[str | Path],
    channel: str = "HNZ",
    g: float = 9.80782,
    *,
    segments: Sequence[Segment] | None = None,
    pattern: str = "*",
    section_s: float = 60.0,
    points: int | None = None,
    g_tol: float = 0.001,
    level_tol_deg: float = 0.1,
    bias_counts: float = 0.0,
    bias_limits: BiasLimits | None = None,
    misalignment_tol_rad: float = 0.0,
    power_on: float | None = None,
    with_figure: bool = True,
) -> GravityResult:
    """Read ``channel`` from ``sources``, keep the windows of the ``segments`` matching ``pattern`` and
    run :func:`gravity_scale_factor`."""
    return gravity_scale_factor(
        _read(sources, channel, segments, pattern), g, section_s=section_s, points=points, g_tol=g_tol,
        level_tol_deg=level_tol_deg, bias_counts=bias_counts, bias_limits=bias_limits,
        misalignment_tol_rad=misalignment_tol_rad, power_on=power_on, with_figure=with_figure,
    )

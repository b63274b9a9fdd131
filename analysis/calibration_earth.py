"""Scale factors against constant earth signals: the earth's rotation (FOGs) and gravity (vertical MEMS).

Paper sections 2.1 and 2.2: a quiet recording is cut into sections of N points (6001 at 100 Hz = 60 s)
and, per section, the mean output is compared with the input:
- vertical = |mean HJZ| / (Ω sin φ), horizontal = √(mean HJX² + mean HJY²) / (Ω cos φ) (the heading
  need not be known), total = √(Σ of the three squared means) / Ω (the orientation need not be known);
- gravity = |mean HNZ| / g.
Mean and sample standard deviation over the sections are the result.

Sections never span a gap: they are laid out inside the time spans where every channel used has
contiguous data. A static recording cannot tell the sensor bias from the earth signal; a known bias can
be subtracted (``bias_counts``) and a bias tolerance put into the budget (``bias_tol``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from analysis.io import AnalysisInputError, Piece, Segment, read_channel
from analysis.results import EarthRotationResult, GravityResult, SectionFigure, SectionScaleFactor
from analysis.selection import require_live_pieces, select_pieces, span
from analysis.uncertainty import UncertaintyComponent, combine, component, type_a, type_a_component

EARTH_RATE = 7.292115e-5  # rad/s (IERS/WGS84 nominal), given to 7 digits
EARTH_RATE_TOL = 5e-12  # rad/s: half a unit of the last digit given
GYRO_UNIT = "counts/(rad/s)"
ACC_UNIT = "counts/(m/s²)"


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
                    type_b: list[UncertaintyComponent]) -> SectionScaleFactor:
    st = type_a(values)
    comps = [type_a_component("scatter of the sections (Type A)", st, unit,
                              note=(f"s/√n with s = {st.std:.6g}, n = {st.n}; sections are treated as "
                                    "independent (white noise); bias instability makes this optimistic")
                              if st.std is not None else "")] if st.u is not None else []
    budget = combine(measurand, st.mean, unit, comps + type_b)
    return SectionScaleFactor(scale_factor=st.mean, std=st.std, n_sections=st.n, reference=reference,
                              reference_unit=ref_unit, values=[float(v) for v in values], uncertainty=budget)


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
    bias_tol_rad_s: float = 0.0,
    with_figure: bool = True,
) -> EarthRotationResult:
    """FOG scale factors (counts per rad/s) from a quiet recording against the earth's rotation.

    ``x``, ``y``: the two horizontal gyro channels, ``z`` the vertical one (pieces of raw counts).
    ``points``: section length in samples (default ``section_s``·fs + 1). Type B: latitude (±
    ``latitude_tol_deg``, rectangular), levelling of the vertical axis (±``level_tol_deg``: a spirit
    level; it moves the vertical scale factor by δ·cot φ and the horizontal one by δ·tan φ at most, and
    leaves the total unchanged), Ω to its 7 given digits, and an optional bias tolerance.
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

    def type_b(sf: float, ref: float, lat_sens: float, level_rel: float | None) -> list[UncertaintyComponent]:
        out = [component("latitude φ", latitude_deg, "deg", latitude_tol_deg, "rectangular",
                         lat_sens * sf * math.pi / 180.0, note=f"±{latitude_tol_deg:g}° (site coordinates)"),
               component("earth rotation rate Ω", om, "rad/s", EARTH_RATE_TOL, "rectangular", -sf / om,
                         note="7.292115e-5 rad/s, rounding of the last digit")]
        if level_rel is not None:
            out.append(component("levelling of the vertical axis", 0.0, "rad", delta, "rectangular",
                                 level_rel * sf, note=f"±{level_tol_deg:g}° assumed (spirit level)"))
        if bias_tol_rad_s > 0:
            out.append(component("sensor bias (not separable from Ω)", 0.0, "rad/s", bias_tol_rad_s,
                                 "rectangular", sf / ref, note="bias tolerance given by the user"))
        return out

    mv, mh, mt = float(sf_v.mean()), float(sf_h.mean()), float(sf_t.mean())
    # d ln(1/sin φ)/dφ = −cot φ; d ln(1/cos φ)/dφ = tan φ; the total does not depend on φ
    vertical = _section_result(sf_v, ref_v, "rad/s", GYRO_UNIT, f"scale factor {names['z']} (earth rotation, vertical)",
                               type_b(mv, ref_v, -cot, cot))
    horizontal = _section_result(sf_h, ref_h, "rad/s", GYRO_UNIT,
                                 f"scale factor {names['x']}/{names['y']} (earth rotation, horizontal)",
                                 type_b(mh, ref_h, tan, tan))
    total = _section_result(sf_t, om, "rad/s", GYRO_UNIT, "scale factor, all gyros (earth rotation, total)",
                            type_b(mt, om, 0.0, None))
    notes = ["sensor bias is not separated from the earth rate in a static recording"
             + ("" if bias_tol_rad_s > 0 or any(bias_counts) else "; assumed zero")]
    figure = None
    if with_figure:
        figure = SectionFigure(section_start=[float(t) for t in starts],
                               means={names[r]: [float(v) for v in means[:, i]] for i, r in enumerate("xyz")})
    return EarthRotationResult(
        vertical=vertical, horizontal=horizontal, total=total, n_sections=int(means.shape[0]),
        section_points=n_pts, section_s=n_pts / fs, latitude_deg=latitude_deg, earth_rate=om,
        channels=names, parameters={"latitude_tol_deg": latitude_tol_deg, "level_tol_deg": level_tol_deg,
                                    "bias_tol_rad_s": bias_tol_rad_s, "sampling_rate": fs},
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
    bias_tol: float = 0.0,
    with_figure: bool = True,
) -> GravityResult:
    """Vertical accelerometer scale factor (counts per m/s²) against local gravity ``g`` (m/s²).

    Default g = 9.80782 m/s² (Munich, the paper's reference [32]) with an assumed ±``g_tol`` = 0.001
    m/s² rectangular (a table value used a few km away and some 100 m higher or lower); use a measured
    local g where there is one. Levelling (±``level_tol_deg``) enters as g·cos δ: second order.
    ``bias_tol`` (m/s²): optional accelerometer bias tolerance, not separable from g.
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
    st = type_a(sf)
    delta = math.radians(level_tol_deg)
    comps = [type_a_component("scatter of the sections (Type A)", st, ACC_UNIT)] if st.u is not None else []
    comps += [
        component("local gravity g", g, "m/s²", g_tol, "rectangular", -st.mean / g,
                  note=f"±{g_tol:g} m/s² assumed for the g reference"),
        # a tilt δ shows g·cos δ ≈ g(1 − δ²/2): a one-sided relative change of at most δ²/2
        component("levelling of the vertical axis (g·cos δ)", 0.0, "1", delta**2 / 2.0, "rectangular", st.mean,
                  note=f"±{level_tol_deg:g}° assumed (spirit level); second order"),
    ]
    if bias_tol > 0:
        comps.append(component("accelerometer bias (not separable from g)", 0.0, "m/s²", bias_tol, "rectangular",
                               st.mean / g, note="bias tolerance given by the user"))
    budget = combine(f"scale factor {channel} (gravity)", st.mean, ACC_UNIT, comps)
    figure = None
    if with_figure:
        figure = SectionFigure(section_start=[float(t) for t in starts], means={channel: [float(v) for v in m]})
    return GravityResult(
        channel=channel, scale_factor=st.mean, std=st.std, n_sections=st.n, section_points=n_pts,
        section_s=n_pts / fs, g=g, values=[float(v) for v in sf], uncertainty=budget,
        parameters={"g_tol": g_tol, "level_tol_deg": level_tol_deg, "bias_tol": bias_tol, "sampling_rate": fs},
        notes=["accelerometer bias is not separated from g in a static recording"
               + ("" if bias_tol > 0 or bias_counts else "; assumed zero")],
        figure=figure,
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
    pattern: str = "earth/*",
    section_s: float = 60.0,
    points: int | None = None,
    latitude_tol_deg: float = 0.01,
    level_tol_deg: float = 0.1,
    bias_counts: tuple[float, float, float] = (0.0, 0.0, 0.0),
    bias_tol_rad_s: float = 0.0,
    with_figure: bool = True,
) -> EarthRotationResult:
    """Read the gyro channels (horizontal, horizontal, vertical) from ``sources``, keep the windows of
    the ``segments`` matching ``pattern`` and run :func:`earth_rotation_scale_factors`."""
    x, y, z = (_read(sources, ch, segments, pattern) for ch in channels)
    return earth_rotation_scale_factors(
        x, y, z, latitude_deg, section_s=section_s, points=points, latitude_tol_deg=latitude_tol_deg,
        level_tol_deg=level_tol_deg, bias_counts=bias_counts, bias_tol_rad_s=bias_tol_rad_s,
        with_figure=with_figure,
    )


def analyze_gravity(
    sources: Sequence[str | Path],
    channel: str = "HNZ",
    g: float = 9.80782,
    *,
    segments: Sequence[Segment] | None = None,
    pattern: str = "earth/*",
    section_s: float = 60.0,
    points: int | None = None,
    g_tol: float = 0.001,
    level_tol_deg: float = 0.1,
    bias_counts: float = 0.0,
    bias_tol: float = 0.0,
    with_figure: bool = True,
) -> GravityResult:
    """Read ``channel`` from ``sources``, keep the windows of the ``segments`` matching ``pattern`` and
    run :func:`gravity_scale_factor`."""
    return gravity_scale_factor(
        _read(sources, channel, segments, pattern), g, section_s=section_s, points=points, g_tol=g_tol,
        level_tol_deg=level_tol_deg, bias_counts=bias_counts, bias_tol=bias_tol, with_figure=with_figure,
    )

"""Beyond the reference method: earth-rate scale factor and bias of each gyro from several orientations.

In one orientation a gyro reads r = S·(ω + b): the bias b adds straight to the earth rate ω (on the
vertical axis only Ω·sin φ ≈ 5.4e-5 rad/s, about 11 counts), and the paper's single-orientation
result S₁ = r/ω carries the error S·b/ω. Recording the same quiet signal in P orientations p, with
earth rates ω_p along the gyro known from latitude φ, heading ψ_p and roll ρ_p, gives

    r_p = S·ω_p + B          (B = S·b, counts)

a straight line in ω_p: its slope is the scale factor and its intercept the bias, by weighted least
squares over the positions (weights 1/u(r_p)², u(r_p) the Type A of the position mean: batch means
of its 60 s sections, :mod:`analysis.section_stats`). Turning by 180° about the vertical flips the
horizontal rates; lying on the side (roll ±90° about X) puts the horizontal rate onto Z and the
vertical one onto Y, so every gyro sees two different rates. The sensor frame is right-handed, Z up:
level at heading ψ (X at ψ clockwise from north, Y at ψ − 90°), ω = (Ω cos φ cos ψ, Ω cos φ sin ψ,
Ω sin φ), then rolled by ρ about X.

Type B: latitude, a common heading error of the pier mark (±``heading_tol_deg``), each placement's
own turn about the vertical (±``placement_tol_deg``) and levelling (±``level_tol_deg`` about X and Y),
independent per position, the gyro's misalignment towards the other axes (±``misalignment_tol_rad``)
and the bias drift while the positions are recorded one after another (±``bias_drift_tol``, rad/s per
s: the fit takes one bias for all), each propagated by a numerical derivative of the fit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pydantic import BaseModel, Field

from analysis.calibration_earth import EARTH_RATE, section_means, section_points
from analysis.cross_axis import BEYOND
from analysis.io import AnalysisInputError, Piece, Segment
from analysis.orientations import Orientation, in_sensor_frame, orientation_of
from analysis.section_stats import section_type_a
from analysis.selection import select_segments
from analysis.uncertainty import UncertaintyBudget, UncertaintyComponent, combine, component

GYROS = ("HJX", "HJY", "HJZ")
GYRO_UNIT = "counts/(rad/s)"
RAD_S_TO_DEG_H = 180.0 / math.pi * 3600.0


def earth_rate_in_sensor(latitude_deg: float, heading_deg: float, roll_deg: float,
                         tilt_x: float = 0.0, tilt_y: float = 0.0, pitch_deg: float = 0.0) -> np.ndarray:
    """Earth rate (rad/s) along the sensor axes; ``tilt_x``, ``tilt_y``: small levelling errors (rad)."""
    phi, psi = math.radians(latitude_deg), math.radians(heading_deg)
    h = EARTH_RATE * math.cos(phi)
    w = np.array([h * math.cos(psi), h * math.sin(psi), EARTH_RATE * math.sin(phi)])
    return in_sensor_frame(w, roll_deg, pitch_deg, tilt_x, tilt_y)


class PositionMean(BaseModel):
    """Mean rates (counts) of the gyros in one orientation, with their Type A."""

    orientation: Orientation
    n_sections: int
    mid_time: float = 0.0  # clock time of the middle of its sections
    mean_counts: dict[str, float]
    u_counts: dict[str, float]
    earth_rate: dict[str, float]  # rad/s along each gyro


class GyroBiasScale(BaseModel):
    """Scale factor and bias of one gyro from the fit over the positions."""

    channel: str
    scale_factor: float
    bias_counts: float
    bias_rad_s: float
    bias_deg_h: float
    n_positions: int
    uncertainty: UncertaintyBudget  # of the scale factor
    bias_uncertainty: UncertaintyBudget  # of the bias, rad/s
    single_position_scale_factor: float  # r/ω in the first position usable alone (the bias left in)
    single_position_error: float  # single − multi-position, counts/(rad/s)
    expected_bias_error: float  # S·b/ω of that position: what the bias alone does to the single result


class EarthMultipositionResult(BaseModel):
    """Each gyro's earth-rate scale factor and bias, separated by recording in several orientations."""

    method: str = f"earth rotation, multi-position ({BEYOND})"
    latitude_deg: float
    positions: list[PositionMean]
    gyros: dict[str, GyroBiasScale]
    not_separable: dict[str, str] = Field(default_factory=dict)
    section_s: float
    notes: list[str] = Field(default_factory=list)


class PositionSections(BaseModel):
    """A triad's section means in one orientation: each channel's mean and its batch-means Type A."""

    n_sections: int
    mid_time: float  # clock time of the middle of its sections
    mean_counts: dict[str, float]
    u_counts: dict[str, float]


def position_sections(orient: Orientation, chans: Sequence[Sequence[Piece]], names: Sequence[str],
                      section_s: float) -> PositionSections:
    """The section means of ``chans`` (one list of pieces per channel of ``names``) in one orientation."""
    fs = chans[0][0].sampling_rate if chans and chans[0] else 100.0
    m, starts, _ = section_means(list(chans), section_points(section_s, fs))
    if m.shape[0] < 2:
        raise AnalysisInputError(f"{orient.label}: needs two {section_s:g} s sections or more for a Type A")
    st = [section_type_a([m[:, i]]).stats for i in range(len(names))]
    return PositionSections(n_sections=int(m.shape[0]), mid_time=float(starts.mean()) + section_s / 2.0,
                            mean_counts={c: s.mean for c, s in zip(names, st, strict=True)},
                            u_counts={c: float(s.u or 0.0) for c, s in zip(names, st, strict=True)})


def _fit(w: np.ndarray, r: np.ndarray, u: np.ndarray) -> tuple[float, float, np.ndarray]:
    """Weighted straight line r = S·w + B: (S, B, covariance 2×2)."""
    a = np.column_stack([w, np.ones_like(w)])
    wt = 1.0 / u**2
    n = a.T @ (a * wt[:, None])
    cov = np.linalg.inv(n)
    s, b = cov @ (a.T @ (wt * r))
    return float(s), float(b), cov


def earth_multiposition(
    positions: Sequence[tuple[Orientation, Sequence[Sequence[Piece]]]],
    latitude_deg: float,
    *,
    section_s: float = 60.0,
    latitude_tol_deg: float = 0.01,
    heading_tol_deg: float = 0.5,
    level_tol_deg: float = 0.05,
    misalignment_tol_rad: float = 1e-3,
    placement_tol_deg: float = 0.0,
    bias_drift_tol: float = 0.0,
) -> EarthMultipositionResult:
    """Fit S and B per gyro over ``positions``: (orientation, [HJX pieces, HJY pieces, HJZ pieces]).

    ``misalignment_tol_rad``: how far each sensing axis may lean towards the other two (the gyro then
    also sees m·ω of the other axes, which changes between positions); use the ``cross-axis`` result's
    size where there is one."""
    if len(positions) < 2:
        raise AnalysisInputError(f"multi-position earth rate needs two orientations or more, got {len(positions)}")
    means: list[PositionMean] = []
    for orient, chans in positions:
        ps = position_sections(orient, chans, GYROS, section_s)
        w = earth_rate_in_sensor(latitude_deg, orient.heading_deg, orient.roll_deg, pitch_deg=orient.pitch_deg)
        means.append(PositionMean(orientation=orient, n_sections=ps.n_sections, mid_time=ps.mid_time,
                                  mean_counts=ps.mean_counts, u_counts=ps.u_counts,
                                  earth_rate={g: float(v) for g, v in zip(GYROS, w, strict=True)}))
    lat_u = math.radians(latitude_tol_deg) / math.sqrt(3.0)
    head_u = math.radians(heading_tol_deg) / math.sqrt(3.0)
    lev_u = math.radians(level_tol_deg) / math.sqrt(3.0)
    mis_u = misalignment_tol_rad / math.sqrt(3.0)
    place_u = math.radians(placement_tol_deg) / math.sqrt(3.0)
    drift_u = bias_drift_tol / math.sqrt(3.0)
    t_mid = np.array([pm.mid_time for pm in means])
    t_mid = t_mid - t_mid.mean()

    def rates(i: int, lat: float = latitude_deg, dpsi: float = 0.0, tilts: np.ndarray | None = None,
              turns: np.ndarray | None = None) -> np.ndarray:
        out = []
        for p, pm in enumerate(means):
            o = pm.orientation
            tx, ty = (0.0, 0.0) if tilts is None else (tilts[2 * p], tilts[2 * p + 1])
            turn = 0.0 if turns is None else float(turns[p])
            out.append(earth_rate_in_sensor(lat, o.heading_deg + math.degrees(dpsi + turn), o.roll_deg, tx, ty,
                                            o.pitch_deg)[i])
        return np.array(out)

    gyros: dict[str, GyroBiasScale] = {}
    skipped: dict[str, str] = {}
    for i, g in enumerate(GYROS):
        w = rates(i)
        r = np.array([pm.mean_counts[g] for pm in means])
        u = np.array([max(pm.u_counts[g], 1e-9) for pm in means])
        if np.ptp(w) < 0.05 * EARTH_RATE:
            skipped[g] = "every position gives this gyro nearly the same earth rate: add a turned or side position"
            continue
        if np.all(r == 0.0):
            skipped[g] = "dead channel"
            continue
        s, b, cov = _fit(w, r, u)

        def refit(wp: np.ndarray, r: np.ndarray = r, u: np.ndarray = u) -> tuple[float, float]:
            s2, b2, _ = _fit(wp, r, u)
            return s2, b2

        # numerical sensitivities of (S, B) to each Type B input
        eps = 1e-6
        lat_d = np.subtract(refit(rates(i, lat=latitude_deg + math.degrees(eps))), (s, b)) / eps
        head_d = np.subtract(refit(rates(i, dpsi=eps)), (s, b)) / eps
        lev = []
        for k in range(2 * len(means)):
            t = np.zeros(2 * len(means))
            t[k] = eps
            lev.append(np.subtract(refit(rates(i, tilts=t)), (s, b)) / eps)
        lev_rss = np.sqrt(np.sum(np.square(lev), axis=0)) if lev else np.zeros(2)
        turn = []
        for k in range(len(means)):
            t = np.zeros(len(means))
            t[k] = eps
            turn.append(np.subtract(refit(rates(i, turns=t)), (s, b)) / eps)
        turn_rss = np.sqrt(np.sum(np.square(turn), axis=0))
        # the gyro leaning by m towards each other axis j reads ω_i + m·ω_j
        mis = [np.subtract(refit(w + eps * rates(j)), (s, b)) / eps for j in range(3) if j != i]
        mis_rss = np.sqrt(np.sum(np.square(mis), axis=0))
        # a bias drifting by ḃ reads S·ḃ·t more at time t: the fit's one bias cannot follow it
        drift_d = np.subtract(_fit(w, r + s * 1e-9 * t_mid, u)[:2], (s, b)) / 1e-9
        dof = max(1, sum(int(pm.n_sections) for pm in means) - 2)

        sens = {"fit": np.sqrt(np.diag(cov)), "lat": lat_d, "head": head_d, "lev": lev_rss, "mis": mis_rss,
                "turn": turn_rss, "drift": drift_d}
        u_in = (lat_u, head_u, lev_u, mis_u, place_u, drift_u)
        tols = (latitude_tol_deg, heading_tol_deg, level_tol_deg, misalignment_tol_rad, placement_tol_deg,
                bias_drift_tol)
        sf_budget = _budget(f"scale factor {g} (earth rotation, multi-position, {BEYOND})", s, GYRO_UNIT,
                            {k: v[0] for k, v in sens.items()}, dof, u_in, tols)
        b_rad = b / s
        b_budget = _budget(f"bias {g} (earth rotation, multi-position, {BEYOND})", b_rad, "rad/s",
                           {k: v[1] / s for k, v in sens.items()}, dof, u_in, tols)
        # the paper's single-orientation estimate in the first position where the gyro sees a real rate
        p0 = int(np.argmax(np.abs(w) > 0.1 * EARTH_RATE))
        single = float(r[p0] / w[p0])
        gyros[g] = GyroBiasScale(
            channel=g, scale_factor=s, bias_counts=b, bias_rad_s=b_rad, bias_deg_h=b_rad * RAD_S_TO_DEG_H,
            n_positions=len(means), uncertainty=sf_budget, bias_uncertainty=b_budget,
            single_position_scale_factor=single, single_position_error=single - s,
            expected_bias_error=float(b / w[p0]),
        )
    if not gyros:
        raise AnalysisInputError("no gyro could be separated: " + "; ".join(f"{k}: {v}" for k, v in skipped.items()))
    return EarthMultipositionResult(
        latitude_deg=latitude_deg, positions=means, gyros=gyros, not_separable=skipped, section_s=section_s,
        notes=[f"{BEYOND}: the paper records one orientation, where the bias cannot be told from the earth rate"],
    )


def _budget(name: str, value: float, unit: str, sens: dict[str, float], dof: int,
            u_in: tuple[float, ...], tols: tuple[float, ...]) -> UncertaintyBudget:
    """The budget of one fitted quantity: Type A through the fit, then latitude, heading, levelling,
    misalignment, each placement's turn and the bias drift."""
    lat_u, head_u, lev_u, mis_u, place_u, drift_u = u_in
    lat_t, head_t, lev_t, mis_t, place_t, drift_t = tols
    comps: list[UncertaintyComponent] = [
        component("position means (Type A, weighted fit)", value, unit, float(sens["fit"]), "normal", 1.0,
                  divisor=1.0, dof=float(dof), type="A", note="each position's batch-means Type A through the fit"),
        component("latitude φ", 0.0, "rad", lat_u, "normal", float(sens["lat"]), divisor=1.0,
                  note=f"±{lat_t:g}° (site coordinates)"),
        component("heading of the pier mark", 0.0, "rad", head_u, "normal", float(sens["head"]), divisor=1.0,
                  note=f"±{head_t:g}° common to all positions"),
        component("levelling of each position", 0.0, "rad", lev_u, "normal", float(sens["lev"]), divisor=1.0,
                  note=f"±{lev_t:g}° about X and Y, independent per position"),
        component("misalignment of the gyro towards the other axes", 0.0, "rad", mis_u, "normal",
                  float(sens["mis"]), divisor=1.0, note=f"±{mis_t:g} rad towards each of the other two axes"),
    ]
    if place_u > 0:
        comps.append(component("turn of each placement from its heading", 0.0, "rad", place_u, "normal",
                               float(sens["turn"]), divisor=1.0, note=f"±{place_t:g}°, independent per position"))
    if drift_u > 0:
        comps.append(component("bias drift between the positions", 0.0, "rad/s²", drift_u, "normal",
                               float(sens["drift"]), divisor=1.0, note=f"±{drift_t:.3g} rad/s per s (data sheet)"))
    return combine(name, value, unit, comps)


def group_positions(segments: Sequence[Segment], pattern: str) -> list[tuple[Orientation, list[Segment]]]:
    """Segments matching ``pattern`` grouped by the orientation their labels carry, in time order."""
    groups: dict[tuple[float, float, float], tuple[Orientation, list[Segment]]] = {}
    for s in select_segments(segments, pattern):
        o = orientation_of(s.label)
        groups.setdefault(o.key, (o, []))[1].append(s)
    return list(groups.values())

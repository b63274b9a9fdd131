"""Beyond the reference method: each accelerometer's scale factor, bias and misalignment from quiet
recordings on several faces of the sensor (the paper, end of section 3.1.2: tilting the sensor so
that the component of gravity along each axis is known).

On a face p the specific force of gravity in the sensor frame is g·u_p, u_p the unit vector up
(:mod:`analysis.orientations`). Accelerometer i reads

    r_ip = a_i · (g u_p) + B_i          (counts; a_i = S_i (e_i + m_i), B_i = S_i b_i)

linear in its four unknowns: the weighted least-squares fit over the faces (weights 1/u(r_ip)², u the
batch-means Type A of the face's mean, :mod:`analysis.section_stats`) gives the scale factor S_i = a_ii,
the misalignment m_ij = a_ij / a_ii towards each other axis j, and the bias b_i = B_i / S_i. Six faces
give each axis +g, −g and 0 twice: the bias cancels from the scale factor, and the scale factor from
the bias. Axes that no face excites are left out of the fit (their terms named not separable).

Type B: local gravity (±``g_tol``, rectangular, common to all faces), the levelling of each placement
(±``level_tol_deg`` about X and Y, independent per face: first order on the misalignment, second on
the scale factor) and the bias drift while the faces are recorded one after another
(±``bias_drift_tol`` m/s² per s: the fit takes one bias), each through a numerical derivative of the fit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pydantic import BaseModel, Field

from analysis.cross_axis import BEYOND
from analysis.earth_multiposition import position_sections
from analysis.io import AnalysisInputError, Piece
from analysis.orientations import Orientation, in_sensor_frame
from analysis.uncertainty import UncertaintyBudget, UncertaintyComponent, combine, component

ACCELS = ("HNX", "HNY", "HNZ")
ACCEL_UNIT = "counts/(m/s²)"
#: a face excites an axis when gravity along it is at least this share of g
_EXCITED = 0.05


class FaceMean(BaseModel):
    """Mean outputs (counts) of the accelerometers on one face, with their Type A."""

    orientation: Orientation
    n_sections: int
    mid_time: float
    mean_counts: dict[str, float]
    u_counts: dict[str, float]
    gravity: dict[str, float]  # m/s² along each accelerometer


class AccelBiasScale(BaseModel):
    """Scale factor, bias and misalignment of one accelerometer from the fit over the faces."""

    channel: str
    scale_factor: float
    bias_counts: float
    bias_m_s2: float
    bias_mg: float
    misalignment_rad: dict[str, float]  # towards each other axis the faces excite
    misalignment_expanded_rad: dict[str, float]
    n_positions: int
    uncertainty: UncertaintyBudget  # of the scale factor
    bias_uncertainty: UncertaintyBudget  # of the bias, m/s²


class GravityMultipositionResult(BaseModel):
    """Each accelerometer's scale factor, bias and misalignment from recordings on several faces."""

    method: str = f"gravity, multi-position ({BEYOND})"
    gravity: float
    positions: list[FaceMean]
    accelerometers: dict[str, AccelBiasScale]
    not_separable: dict[str, str] = Field(default_factory=dict)
    section_s: float
    notes: list[str] = Field(default_factory=list)


def _up(o: Orientation, tilt_x: float = 0.0, tilt_y: float = 0.0) -> np.ndarray:
    return in_sensor_frame(np.array([0.0, 0.0, 1.0]), o.roll_deg, o.pitch_deg, tilt_x, tilt_y)


def _fit(x: np.ndarray, r: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weighted linear least squares r = x·p: (p, covariance)."""
    wt = 1.0 / u**2
    n = x.T @ (x * wt[:, None])
    cov = np.linalg.inv(n)
    return cov @ (x.T @ (wt * r)), cov


def gravity_multiposition(
    positions: Sequence[tuple[Orientation, Sequence[Sequence[Piece]]]],
    gravity: float,
    *,
    g_tol: float = 0.0,
    section_s: float = 60.0,
    level_tol_deg: float = 0.1,
    bias_drift_tol: float = 0.0,
) -> GravityMultipositionResult:
    """Fit scale factor, misalignment and bias per accelerometer over ``positions``: (orientation,
    [HNX pieces, HNY pieces, HNZ pieces]); ``g_tol``: half-width of the local gravity (m/s²)."""
    if len(positions) < 2:
        raise AnalysisInputError(f"multi-position gravity needs two faces or more, got {len(positions)}")
    faces: list[FaceMean] = []
    for orient, chans in positions:
        ps = position_sections(orient, chans, ACCELS, section_s)
        faces.append(FaceMean(orientation=orient, n_sections=ps.n_sections, mid_time=ps.mid_time,
                              mean_counts=ps.mean_counts, u_counts=ps.u_counts,
                              gravity={a: float(gravity * v) for a, v in zip(ACCELS, _up(orient), strict=True)}))
    ups = np.array([_up(f.orientation) for f in faces])
    excited = [j for j in range(3) if np.ptp(ups[:, j]) > _EXCITED]
    t_mid = np.array([f.mid_time for f in faces])
    t_mid = t_mid - t_mid.mean()
    lev_u = math.radians(level_tol_deg) / math.sqrt(3.0)
    g_u = g_tol / math.sqrt(3.0)
    drift_u = bias_drift_tol / math.sqrt(3.0)

    def design(g: float = gravity, tilts: np.ndarray | None = None) -> np.ndarray:
        rows = []
        for p, f in enumerate(faces):
            tx, ty = (0.0, 0.0) if tilts is None else (tilts[2 * p], tilts[2 * p + 1])
            rows.append(g * _up(f.orientation, tx, ty)[excited])
        return np.column_stack([np.array(rows), np.ones(len(faces))])

    accels: dict[str, AccelBiasScale] = {}
    skipped: dict[str, str] = {}
    x0 = design()
    if len(faces) < x0.shape[1]:
        raise AnalysisInputError(f"multi-position gravity: {len(faces)} faces cannot separate "
                                 f"{x0.shape[1]} unknowns per accelerometer: record more faces")
    for i, a in enumerate(ACCELS):
        if i not in excited:
            skipped[a] = "no face changes the gravity along this axis: add a face with it up or down"
            continue
        r = np.array([f.mean_counts[a] for f in faces])
        if np.all(r == 0.0):
            skipped[a] = "dead channel"
            continue
        u = np.array([max(f.u_counts[a], 1e-9) for f in faces])
        col = excited.index(i)
        p, cov = _fit(x0, r, u)

        def derived(q: np.ndarray, col: int = col) -> np.ndarray:
            """(S, bias in m/s², misalignment towards each other excited axis)."""
            s = q[col]
            mis = [q[k] / s for k in range(len(excited)) if k != col]
            return np.array([s, q[-1] / s, *mis])

        d0 = derived(p)
        # the fit's covariance through the derived quantities (their Jacobian, numerically)
        eps_p = np.maximum(np.abs(p) * 1e-7, 1e-9)
        jac = np.column_stack([(derived(p + e) - d0) / e[k] for k, e in enumerate(np.diag(eps_p))])
        fit_u = np.sqrt(np.diag(jac @ cov @ jac.T))
        eps = 1e-6
        g_d = (derived(_fit(design(g=gravity + eps), r, u)[0]) - d0) / eps
        lev = []
        for k in range(2 * len(faces)):
            t = np.zeros(2 * len(faces))
            t[k] = eps
            lev.append((derived(_fit(design(tilts=t), r, u)[0]) - d0) / eps)
        lev_rss = np.sqrt(np.sum(np.square(lev), axis=0))
        drift_d = (derived(_fit(x0, r + d0[0] * 1e-9 * t_mid, u)[0]) - d0) / 1e-9
        dof = max(1, sum(f.n_sections for f in faces) - x0.shape[1])
        sens = {"fit": fit_u, "g": g_d, "lev": lev_rss, "drift": drift_d}
        tols = (g_u, lev_u, drift_u, g_tol, level_tol_deg, bias_drift_tol)
        sf_budget = _budget(f"scale factor {a} (gravity, multi-position, {BEYOND})", d0[0], ACCEL_UNIT,
                            {k: v[0] for k, v in sens.items()}, dof, tols)
        b_budget = _budget(f"bias {a} (gravity, multi-position, {BEYOND})", d0[1], "m/s²",
                           {k: v[1] for k, v in sens.items()}, dof, tols)
        others = [ACCELS[j] for j in excited if j != i]
        mis_u = {o: 2.0 * math.sqrt(sum((v[2 + n] * uu) ** 2 for v, uu in
                                        ((sens["fit"], 1.0), (sens["g"], g_u), (sens["lev"], lev_u),
                                         (sens["drift"], drift_u))))
                 for n, o in enumerate(others)}
        accels[a] = AccelBiasScale(
            channel=a, scale_factor=float(d0[0]), bias_counts=float(p[-1]), bias_m_s2=float(d0[1]),
            bias_mg=float(d0[1] / gravity * 1e3),
            misalignment_rad={o: float(d0[2 + n]) for n, o in enumerate(others)},
            misalignment_expanded_rad=mis_u, n_positions=len(faces), uncertainty=sf_budget,
            bias_uncertainty=b_budget)
    if not accels:
        raise AnalysisInputError("no accelerometer could be separated: "
                                 + "; ".join(f"{k}: {v}" for k, v in skipped.items()))
    return GravityMultipositionResult(
        gravity=gravity, positions=faces, accelerometers=accels, not_separable=skipped, section_s=section_s,
        notes=[f"{BEYOND}: the paper calibrates HNX and HNZ on the step table and HNZ against gravity in one "
               "orientation, where the bias cannot be told from g"])


def _budget(name: str, value: float, unit: str, sens: dict[str, float], dof: int,
            tols: tuple[float, ...]) -> UncertaintyBudget:
    """Type A through the fit, then local gravity, the levelling of each face and the bias drift."""
    g_u, lev_u, drift_u, g_t, lev_t, drift_t = tols
    comps: list[UncertaintyComponent] = [
        component("face means (Type A, weighted fit)", value, unit, float(sens["fit"]), "normal", 1.0,
                  divisor=1.0, dof=float(dof), type="A", note="each face's batch-means Type A through the fit"),
        component("local gravity g", 0.0, "m/s²", g_u, "normal", float(sens["g"]), divisor=1.0,
                  note=f"±{g_t:g} m/s² (site gravity), common to all faces"),
        component("levelling of each face", 0.0, "rad", lev_u, "normal", float(sens["lev"]), divisor=1.0,
                  note=f"±{lev_t:g}° about X and Y, independent per face"),
    ]
    if drift_u > 0:
        comps.append(component("bias drift between the faces", 0.0, "m/s**3", drift_u, "normal",
                               float(sens["drift"]), divisor=1.0, note=f"±{drift_t:.3g} m/s² per s (data sheet)"))
    return combine(name, value, unit, comps)

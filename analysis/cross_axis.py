"""Beyond the reference method: horizontal accelerometer scale factors and the triads' sensitivity matrices.

Horizontal accelerometers from the tilt steps. A tilt of θ about Y moves g·sin θ onto X, a tilt
about X moves −g·sin θ onto Y, so the accelerometer perpendicular to the tilt axis has the scale factor

    S_a = |Δa| / (g · sin θ)      (counts per m/s², per step; mean over the steps)

HNX from the HJY runs, HNY from the HJX runs — the axis the paper could not calibrate.

Sensitivity matrices. Channel i answers an input ω along axis j with S_ij = S_ii·m_ij, where m_ij
(rad) is how far sensing axis i leans towards axis j (misalignment, cross-axis sensitivity). In the
run about axis j, channel i changes by h_i = S_ii·m_ij·Δ while channel j changes by h_j = S_jj·Δ, so

    m_ij = (h_i / h_j) · (S_jj / S_ii)

per step, independent of the tilt geometry; the mean over the steps is the estimate. The gyro matrix
comes from the three tilt runs (HJX, HJY, HJZ); the accelerometer's X and Y columns from the HJY and HJX
tilt runs, its Z column from the step table (HNZ vertical; HNX, HNY respond through m_xz, m_yz).
On the tilt runs the vertical accelerometer also sees g·(cos θ − 1) per step, a second-order change of
−tan(θ/2)·(g sin θ) that is removed before the ratio. What is measured is the sensing axis against the
rig's tilt axis: the mount's own alignment enters the budget (``mount_tol_rad``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from pydantic import BaseModel, Field

from analysis.calibration_step import StepTableOptions, detection_signal
from analysis.geometry import TiltGeometry
from analysis.io import AnalysisInputError, Piece
from analysis.motion import detect_motions, step_windows
from analysis.tilt_responses import ACCELS, GYROS, TiltRunResponses, _aligned
from analysis.uncertainty import (
    UncertaintyBudget,
    UncertaintyComponent,
    combine,
    component,
    type_a,
    type_a_component,
)

BEYOND = "beyond the reference method"
ACC_UNIT = "counts/(m/s²)"
GYRO_UNIT = "counts/(rad/s)"
#: the accelerometer perpendicular to each tilt axis, and the sign of g·sin θ it sees
PERPENDICULAR = {"HJY": ("HNX", 1.0), "HJX": ("HNY", -1.0)}


class AccelTiltStep(BaseModel):
    """One tilt step on the horizontal accelerometer."""

    time: float
    delta_counts: float
    scale_factor: float


class AccelTiltResult(BaseModel):
    """Scale factor of a horizontal accelerometer from tilt-table steps."""

    method: str = f"accelerometer-tilt ({BEYOND})"
    channel: str
    from_runs: list[str]  # e.g. ["HJY pos1", "HJY pos2"]
    scale_factor: float
    std: float | None
    n_steps: int
    unit: str = ACC_UNIT
    input_value: float  # g·sin θ, m/s²
    input_unit: str = "m/s²"
    g: float
    steps: list[AccelTiltStep]
    uncertainty: UncertaintyBudget
    notes: list[str] = Field(default_factory=list)


def _theta_components(sf: float, theta: float, geometry: TiltGeometry | None, angle_tol_rad: float,
                      dsf_dtheta: float) -> list[UncertaintyComponent]:
    if geometry is None:
        return [component("input angle θ (given)", theta, "rad", angle_tol_rad, "rectangular", dsf_dtheta)]
    da, dh, dl = geometry.partials()
    return [
        component("lever factor a", geometry.lever, "1", geometry.lever_tol, "rectangular", dsf_dtheta * da),
        component("table step h (gauge)", geometry.height_mm, "mm", geometry.height_tol_mm, "rectangular",
                  dsf_dtheta * dh),
        component("bridge length L", geometry.length_mm, "mm", geometry.length_tol_mm, "rectangular",
                  dsf_dtheta * dl),
    ]


def accelerometer_tilt_scale_factor(
    runs: Sequence[TiltRunResponses], channel: str, g: float, *, g_tol: float = 0.001,
    geometry: TiltGeometry | None = None, angle_tol_rad: float = 0.0,
) -> AccelTiltResult:
    """Scale factor of ``channel`` (HNX or HNY) from the tilt runs about the perpendicular axis.

    The input θ is each run's ``theta_rad`` (from ``geometry`` when given, whose tolerances enter the
    budget, else with ``angle_tol_rad``); ``g`` (m/s²) with its rectangular tolerance ``g_tol``.
    """
    axis = {v[0]: k for k, v in PERPENDICULAR.items()}.get(channel)
    if axis is None:
        raise AnalysisInputError(f"{channel}: only HNX (from HJY runs) and HNY (from HJX runs) see the tilt")
    used = [r for r in runs if r.axis == axis]
    if not used:
        raise AnalysisInputError(f"{channel}: no tilt run about {axis} to take it from")
    thetas = {r.theta_rad for r in used}
    if len(thetas) != 1:
        raise AnalysisInputError(f"{channel}: the {axis} runs have different tilt angles {sorted(thetas)}")
    theta = thetas.pop()
    ref = g * math.sin(theta)
    steps = [AccelTiltStep(time=s.time, delta_counts=s.accel[channel], scale_factor=abs(s.accel[channel]) / ref)
             for r in used for s in r.accepted() if channel in s.accel]
    if not steps:
        raise AnalysisInputError(f"{channel}: no accepted step carries {channel} (dead channel?)")
    st = type_a([s.scale_factor for s in steps])
    sf = st.mean
    comps: list[UncertaintyComponent] = []
    notes = [f"{BEYOND}: the paper reads the tilt steps on the gyro only"]
    if st.u is not None:
        comps.append(type_a_component("repeatability of the steps (Type A)", st, ACC_UNIT))
    else:
        notes.append("a single step: no Type A evaluation possible")
    # S = Δa / (g sin θ): ∂S/∂θ = −S·cot θ, ∂S/∂g = −S/g
    comps += _theta_components(sf, theta, geometry, angle_tol_rad, -sf / math.tan(theta))
    comps.append(component("local gravity g", g, "m/s²", g_tol, "rectangular", -sf / g,
                           note=f"±{g_tol:g} m/s² for the g reference"))
    budget = combine(f"scale factor {channel} (tilt table, {BEYOND})", sf, ACC_UNIT, comps)
    return AccelTiltResult(channel=channel, from_runs=[f"{r.axis} pos{r.position}" for r in used],
                           scale_factor=sf, std=st.std, n_steps=st.n, input_value=ref, g=g, steps=steps,
                           uncertainty=budget, notes=notes)


class MatrixEntry(BaseModel):
    """One off-diagonal element: misalignment m_ij (rad) of sensing axis ``row`` towards input ``column``."""

    row: str
    column: str
    misalignment_rad: float
    sensitivity: float  # S_ij = S_ii·m_ij, counts per input unit
    n_steps: int
    source: str  # which runs it came from
    uncertainty: UncertaintyBudget


class SensitivityMatrixResult(BaseModel):
    """A triad's 3×3 sensitivity matrix S = diag(S_ii)·(I + M) with the budgets of its off-diagonal terms."""

    method: str = f"sensitivity matrix from the tilt and step runs ({BEYOND})"
    triad: str  # "gyro" or "accelerometer"
    channels: list[str]
    unit: str
    scale_factors: dict[str, float]  # the diagonal used (measured where a run gave it, else nominal)
    scale_factor_sources: dict[str, str]
    matrix: list[list[float | None]]  # S_ij; None where no run gave the column
    misalignment: list[list[float | None]]  # m_ij, rad (0 on the diagonal)
    entries: list[MatrixEntry]
    notes: list[str] = Field(default_factory=list)



class CrossAxisResult(BaseModel):
    """Both triads' sensitivity matrices from one run."""

    gyro: SensitivityMatrixResult
    accelerometer: SensitivityMatrixResult


def _entry(row: str, column: str, ratios: np.ndarray, s_row: float, s_col: float, source: str,
           sf_rel_u: float, mount_tol_rad: float) -> MatrixEntry:
    """m = mean(h_i/h_j)·S_jj/S_ii with Type A of the ratios, the scale-factor ratio and the mount."""
    k = s_col / s_row
    st = type_a(ratios * k)
    m = st.mean
    comps: list[UncertaintyComponent] = []
    if st.u is not None:
        comps.append(type_a_component("repeatability of the steps (Type A)", st, "rad"))
    comps.append(component("scale-factor ratio S_jj/S_ii", 1.0, "1", sf_rel_u, "normal", m,
                           note="relative standard uncertainty of the ratio of the diagonal terms"))
    if mount_tol_rad > 0:
        comps.append(component("alignment of the sensor on the rig", 0.0, "rad", mount_tol_rad, "rectangular",
                               1.0, note="the tilt/step axis against the sensor case; part of what is measured"))
    budget = combine(f"misalignment m({row},{column}) ({BEYOND})", m, "rad", comps)
    return MatrixEntry(row=row, column=column, misalignment_rad=m, sensitivity=m * s_row, n_steps=st.n,
                       source=source, uncertainty=budget)


def _assemble(triad: str, names: Sequence[str], unit: str, sf: Mapping[str, float], sources: Mapping[str, str],
              entries: list[MatrixEntry], notes: list[str]) -> SensitivityMatrixResult:
    idx = {c: i for i, c in enumerate(names)}
    mis: list[list[float | None]] = [[0.0 if i == j else None for j in range(3)] for i in range(3)]
    mat: list[list[float | None]] = [[sf.get(names[i]) if i == j else None for j in range(3)] for i in range(3)]
    for e in entries:
        i, j = idx[e.row], idx[e.column]
        mis[i][j] = e.misalignment_rad
        mat[i][j] = e.sensitivity
    return SensitivityMatrixResult(triad=triad, channels=list(names), unit=unit, scale_factors=dict(sf),
                                   scale_factor_sources=dict(sources), matrix=mat, misalignment=mis,
                                   entries=entries, notes=notes)


def gyro_sensitivity_matrix(
    runs: Sequence[TiltRunResponses], nominal: Mapping[str, float], *, nominal_rel_tol: float = 0.02,
    mount_tol_rad: float = 1e-4,
) -> SensitivityMatrixResult:
    """The FOG triad's matrix from tilt runs about any of HJX, HJY, HJZ (both positions pooled).

    The diagonal S_jj = mean |h_j|/θ comes from the run about j where there is one, else from
    ``nominal`` (with ±``nominal_rel_tol`` rectangular in the ratio's budget).
    """
    if not runs:
        raise AnalysisInputError("no tilt run to take the gyro matrix from")
    sf: dict[str, float] = {}
    rel_u: dict[str, float] = {}
    src: dict[str, str] = {}
    for ax in GYROS:
        hs = [abs(s.gyro[ax]) / r.theta_rad for r in runs if r.axis == ax for s in r.accepted()]
        if len(hs) >= 2:
            st = type_a(hs)
            sf[ax], rel_u[ax], src[ax] = st.mean, (st.u or 0.0) / st.mean, "tilt runs (Type A only; θ cancels in m)"
        elif ax in nominal:
            sf[ax], rel_u[ax], src[ax] = nominal[ax], nominal_rel_tol / math.sqrt(3.0), "nominal"
    entries: list[MatrixEntry] = []
    for col in GYROS:
        col_runs = [r for r in runs if r.axis == col]
        for row in GYROS:
            if row == col or row not in sf or col not in sf:
                continue
            ratios = np.array([s.gyro[row] / s.gyro[col] for r in col_runs for s in r.accepted() if row in s.gyro])
            if ratios.size == 0:
                continue
            u = math.hypot(rel_u[row], rel_u[col])
            source = ", ".join(sorted({f"tilt {r.axis} pos{r.position}" for r in col_runs}))
            entries.append(_entry(row, col, ratios, sf[row], sf[col], source, u, mount_tol_rad))
    return _assemble("gyro", GYROS, GYRO_UNIT, sf, src, entries,
                     [f"{BEYOND}: the paper uses only the gyro about the tilt axis"])


class StepRunResponses(BaseModel):
    """Step-table movements seen by every accelerometer: per movement, the regression slope of each
    channel's acceleration on the vertical one's (dimensionless, S_iz/S_zz)."""

    axis: str
    slopes: list[dict[str, float]]


def measure_step_run(channels: Mapping[str, Sequence[Piece]], axis: str = "HNZ",
                     options: StepTableOptions | None = None) -> StepRunResponses:
    """Per movement of the table (found on ``axis``), each accelerometer's slope against ``axis``.

    A cross-axis response is a scaled copy of the vertical acceleration pulse, so it is measured by
    regressing each channel on the vertical one over the movement (offsets from the quiet windows on
    either side): that uses the whole pulse, where twice-integrated step heights drown the small
    cross-axis signal in integrated noise.
    """
    opt = options or StepTableOptions()
    out: list[dict[str, float]] = []
    for ref in channels.get(axis, []):
        fs = ref.sampling_rate
        det = detect_motions(detection_signal(ref.data, fs, opt.hp_s), fs, opt, resolution=1.0)
        data = {ch: x for ch in channels if (x := _aligned(channels[ch], ref)) is not None and np.ptp(x) > 0}
        if axis not in data:
            continue
        for w in step_windows(det, fs, opt, cap_s=opt.window_s):
            if w.before is None or w.after is None:
                continue
            move = slice(w.before[1], w.after[0])

            def pulse(x: np.ndarray, w: object = w, move: slice = move) -> np.ndarray:
                base = np.concatenate((x[w.before[0]:w.before[1]], x[w.after[0]:w.after[1]])).mean()  # type: ignore[attr-defined]
                return x[move] - base

            z = pulse(data[axis])
            zz = float(z @ z)
            if zz <= 0:
                continue
            out.append({ch: float(pulse(x) @ z) / zz for ch, x in data.items()})
    if not out:
        raise AnalysisInputError(f"step run on {axis}: no step could be measured")
    return StepRunResponses(axis=axis, slopes=out)


def accelerometer_sensitivity_matrix(
    tilt_runs: Sequence[TiltRunResponses], g: float, nominal: Mapping[str, float], *,
    step_runs: Sequence[StepRunResponses] = (), measured: Mapping[str, float] | None = None,
    nominal_rel_tol: float = 0.02, mount_tol_rad: float = 1e-4,
) -> SensitivityMatrixResult:
    """The MEMS triad's matrix: X and Y columns from the HJY and HJX tilt runs, Z from the HNZ step runs.

    ``measured``: diagonal terms known from this campaign (e.g. the tilt HNX/HNY and step HNZ results);
    the rest come from ``nominal``.
    """
    sf: dict[str, float] = {}
    src: dict[str, str] = {}
    for ch in ACCELS:
        if measured and ch in measured:
            sf[ch], src[ch] = measured[ch], "measured in this campaign"
        elif ch in nominal:
            sf[ch], src[ch] = nominal[ch], "nominal"
    rel_u = {ch: (0.0 if src.get(ch) == "measured in this campaign" else nominal_rel_tol / math.sqrt(3.0))
             for ch in sf}
    entries: list[MatrixEntry] = []
    for axis, (col, _sign) in PERPENDICULAR.items():
        runs = [r for r in tilt_runs if r.axis == axis]
        if not runs or col not in sf:
            continue
        theta = runs[0].theta_rad
        for row in ACCELS:
            if row == col or row not in sf:
                continue
            ratios = []
            for r in runs:
                for s in r.accepted():
                    if row not in s.accel or col not in s.accel:
                        continue
                    d = s.accel[row]
                    if row == "HNZ":  # gravity's own g·(cos θ − 1) per step on the vertical axis
                        d -= sf[row] * g * (math.cos(theta) - 1.0) * s.direction
                    ratios.append(d / s.accel[col])
            if ratios:
                u = math.hypot(rel_u[row], rel_u[col])
                source = ", ".join(sorted({f"tilt {r.axis} pos{r.position}" for r in runs}))
                entries.append(_entry(row, col, np.array(ratios), sf[row], sf[col], source, u, mount_tol_rad))
    for sr in step_runs:
        col = sr.axis
        for row in ACCELS:
            if row == col or row not in sf or col not in sf:
                continue
            step_ratios = np.array([h[row] for h in sr.slopes if row in h])
            if step_ratios.size:
                u = math.hypot(rel_u[row], rel_u[col])
                entries.append(_entry(row, col, step_ratios, sf[row], sf[col], f"step {col}", u, mount_tol_rad))
    if not entries:
        raise AnalysisInputError("no tilt run about HJX/HJY and no step run: nothing to take the accelerometer "
                                 "matrix from")
    return _assemble("accelerometer", ACCELS, ACC_UNIT, sf, src, entries,
                     [f"{BEYOND}: the paper reads HNX and HNZ on the step table only"])

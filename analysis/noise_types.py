"""Noise types from an Allan deviation curve (paper §2.3) and IEEE Std 952 coefficients.

1. The log-log OADEV curve is cut into straight sections by dynamic programming: each section is a
   weighted least-squares line, weights from the EDF of each point (var(log10 σ̂) ≈ 1/(2·edf·ln²10))
   plus a model floor ``MODEL_SIGMA`` (real curves bend between power laws), and every extra section
   costs ``SECTION_PENALTY`` (in χ² units), so only slope changes the data really show make sections.
2. Each section's fitted slope is rounded to the nearest half integer; neighbours with the same rounded
   slope are merged and refitted. The rounded slopes of the ADEV and of the modified ADEV over the same
   τ name the noise type (``NOISE_TABLE``, after IEEE Std 952-1997 Annex C and IEEE Std 1139-2008).
   The paper's Table 1 differs in two rows, and those follow the standards here: quantization noise is
   white angle noise (α = 2), whose modified slope is −3/2, not −1, so MDEV tells white angle noise
   and quantization (−3/2) from flicker angle noise (−1) but not from each other; rate ramp has
   α = −3 (S ∝ f⁻³, ADEV ∝ τ^+1), not −2, which is rate random walk's.
3. The IEEE 952 coefficients Q, N, B, K, R with their uncertainties (or upper bounds) come from the
   weighted fit of all five terms at once (``analysis.ieee952``), in ``NoiseTypes.fit``.
4. Kept for comparison with the paper, the read-offs, each from a fixed-slope weighted fit over its
   section: angle/velocity random walk N = σ(1 s) on the −½ line, bias instability B = σ_min/0.664
   (σ_min, τ_min the minimum of the curve in the flat section; 0.664 = √(2 ln2/π)), rate/acceleration
   random walk K = σ(3 s) on the +½ line; also quantisation Q = σ(√3 s) on the −1 line and rate ramp
   R = σ(√2 s) on the +1 line. The minimum is where the white noise still adds to the flicker floor,
   so B read there is high (19 % on 12 h of white plus flicker noise of equal weight at 900 s), and a
   curve without a flat section gives none: the fit's B is the figure to quote.

All values are in the unit of the Allan result (SI when the caller scaled counts to rad/s or m/s²):
N in unit·√s, B in unit, K in unit/√s, Q in unit·s, R in unit/s.
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple

import numpy as np
from pydantic import BaseModel

from analysis.allan import AllanResult
from analysis.ieee952 import BIAS_FACTOR, Ieee952Fit, fit_allan

Quantity = Literal["rotation_rate", "acceleration"]

MODEL_SIGMA = 0.01  # log10 units (2.3 %): how far a real curve may stray from a section's power law
SECTION_PENALTY = 12.0  # χ² cost of one more section
MIN_POINTS = 3


class NoiseKind(NamedTuple):
    """One power-law noise: its rate PSD exponent α (S_y ∝ f^α) and the log-log slopes it gives."""

    alpha: int
    adev_slope: float  # σ_ADEV ∝ τ^μ
    mdev_slope: float  # σ_MDEV ∝ τ^μ'
    names: tuple[str, str, str]  # gyro, accelerometer, either


#: IEEE Std 952-1997 Annex C (gyro terms) and IEEE Std 1139-2008 (α, μ of the Allan and modified Allan
#: variance): ADEV ∝ τ^((−α−1)/2) for −3 ≤ α < 1 and τ^−1 for α = 1, 2; MDEV ∝ τ^((−α−1)/2) for
#: −3 ≤ α ≤ 1 and τ^−3/2 for α = 2
NOISE_TABLE: tuple[NoiseKind, ...] = (
    NoiseKind(2, -1.0, -1.5, ("white angle noise (quantization)", "white velocity noise (quantization)",
                              "white angle/velocity noise (quantization)")),
    NoiseKind(1, -1.0, -1.0, ("flicker angle noise", "flicker velocity noise", "flicker angle/velocity noise")),
    NoiseKind(0, -0.5, -0.5, ("angle random walk", "velocity random walk", "angle/velocity random walk")),
    NoiseKind(-1, 0.0, 0.0, ("bias instability", "bias instability", "bias instability")),
    NoiseKind(-2, 0.5, 0.5, ("rate random walk", "acceleration random walk", "rate/acceleration random walk")),
    NoiseKind(-3, 1.0, 1.0, ("rate ramp", "acceleration ramp", "rate/acceleration ramp")),
)


class NoiseSection(BaseModel):
    """One straight section of the log-log Allan deviation."""

    tau_min: float
    tau_max: float
    slope: float  # fitted
    rounded_slope: float  # to the nearest half integer
    mdev_slope: float | None  # fitted over the same τ
    rounded_mdev_slope: float | None = None  # to the nearest half integer
    noise_type: str
    psd_slope: int | None  # α (IEEE 1139) of the identified type
    n_points: int


class NoiseTypes(BaseModel):
    """Sections with their noise types, the fitted IEEE 952 coefficients (``fit``) and, for comparison
    with the paper, the coefficients read at a slope (None where no section has that slope)."""

    sections: list[NoiseSection]
    fit: Ieee952Fit | None = None  # None: too few τ for five terms
    arw: float | None  # N, unit·√s
    bias_instability: float | None  # B = σ_min/0.664, unit
    bias_instability_sigma_min: float | None
    bias_instability_tau: float | None  # τ_min, s
    rrw: float | None  # K, unit/√s
    quantization: float | None  # Q, unit·s
    rate_ramp: float | None  # R, unit/s
    unit: str
    quantity: Quantity | None

    def human_lines(self) -> list[str]:
        """The coefficients in the units engineers quote (deg/√h, deg/h, ...) when the unit is SI."""
        return _human(self)


def _weights(edf: np.ndarray, model_sigma: float = MODEL_SIGMA) -> np.ndarray:
    """1/var(log10 σ̂): statistical part from the EDF, plus the model floor used for segmenting."""
    var_stat = 1.0 / (2.0 * np.maximum(edf, 1.0) * math.log(10.0) ** 2)
    return 1.0 / (var_stat + model_sigma**2)


def _line(u: np.ndarray, w: np.ndarray, wt: np.ndarray) -> tuple[float, float, float]:
    """Weighted LS line w = a + b·u; returns (slope, intercept, weighted SSE)."""
    sw = wt.sum()
    um = float(np.dot(wt, u) / sw)
    wm = float(np.dot(wt, w) / sw)
    du = u - um
    suu = float(np.dot(wt, du * du))
    b = float(np.dot(wt, du * (w - wm)) / suu) if suu > 0 else 0.0
    a = wm - b * um
    r = w - a - b * u
    return b, a, float(np.dot(wt, r * r))


def _segment(u: np.ndarray, w: np.ndarray, wt: np.ndarray) -> list[tuple[int, int]]:
    """Optimal sections [i, j) by dynamic programming over all break points."""
    n = len(u)
    if n < 2 * MIN_POINTS:
        return [(0, n)]
    cost = np.full((n + 1, n + 1), np.inf)
    for i in range(n):
        for j in range(i + MIN_POINTS, n + 1):
            cost[i, j] = _line(u[i:j], w[i:j], wt[i:j])[2]
    best = np.full(n + 1, np.inf)
    prev = np.zeros(n + 1, dtype=int)
    best[0] = 0.0
    for j in range(MIN_POINTS, n + 1):
        cand = best[:j] + cost[:j, j] + SECTION_PENALTY
        i = int(np.argmin(cand))
        best[j], prev[j] = cand[i], i
    cuts = []
    j = n
    while j > 0:
        cuts.append((int(prev[j]), j))
        j = int(prev[j])
    return cuts[::-1]


def classify(adev_slope: float, mdev_slope: float | None, quantity: Quantity | None = None) -> tuple[str, int | None]:
    """The noise type (name, α) of ``NOISE_TABLE`` whose ADEV and MDEV slopes are nearest the given ones.

    The ADEV slope, rounded to the nearest half integer, picks the rows; where two share it (−1: white
    and flicker angle noise), the MDEV slope decides, and without one the name says both.
    """
    k = {"rotation_rate": 0, "acceleration": 1}.get(quantity or "", 2)
    rounded = round(2.0 * adev_slope) / 2.0
    rows = [r for r in NOISE_TABLE if r.adev_slope == rounded]
    if not rows:
        return f"unidentified (slope {rounded:+.1f})", None
    if len(rows) > 1:
        if mdev_slope is None or not math.isfinite(mdev_slope):
            return " or ".join(r.names[k] for r in rows), None
        rows = [min(rows, key=lambda r: abs(r.mdev_slope - mdev_slope))]
    return rows[0].names[k], rows[0].alpha


def _local_slopes(u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """d log σ / d log τ at each point, from the neighbours on either side (one-sided at the ends)."""
    if len(u) < 2:
        return np.zeros(len(u))
    return np.gradient(w, u)


def _core(local: np.ndarray, i: int, j: int, target: float) -> np.ndarray:
    """Indices of section [i, j) whose local slope is closest to the nominal slope.

    A section's ends bend into its neighbours; reading a coefficient off the whole section would
    carry their contribution into it (e.g. white angle noise inflating the ARW). Points within 0.05
    of the nominal slope are used if there are two, else within 0.1, else the single closest point
    (the usual IEEE 952 practice).
    """
    idx = np.arange(i, j)
    dist = np.abs(local[i:j] - target)
    for tol in (0.05, 0.1):
        near = idx[dist <= tol]
        if len(near) >= 2:
            return near
    return idx[[int(np.argmin(dist))]]


def _fixed_slope_level(u: np.ndarray, w: np.ndarray, wt: np.ndarray, slope: float) -> float:
    """10^a of the weighted fit w = a + slope·u: σ at τ = 1 s on the line of the given slope."""
    return float(10.0 ** (np.dot(wt, w - slope * u) / wt.sum()))


def identify_noise(allan: AllanResult, quantity: Quantity | None = None) -> NoiseTypes:
    """Sections, noise types and IEEE 952 coefficients of an Allan result."""
    tau = np.asarray(allan.taus, dtype=np.float64)
    dev = np.asarray(allan.adev, dtype=np.float64)
    ok = (dev > 0) & np.isfinite(dev)
    tau, dev = tau[ok], dev[ok]
    edf = np.asarray(allan.adev_edf, dtype=np.float64)[ok]
    mdev = np.asarray(allan.mdev, dtype=np.float64)[ok]
    u, w, wt = np.log10(tau), np.log10(dev), _weights(edf)
    # Read-offs weight points by their statistics only: the best-determined τ of a section fix its level,
    # and the bend into the next section (where the model floor would give equal weight) does not.
    ws = _weights(edf, 0.0)
    wt_m = _weights(np.asarray(allan.mdev_edf, dtype=np.float64)[ok])
    wm = np.log10(np.where(mdev > 0, mdev, np.nan))

    # Segment, round, merge neighbours that round alike, refit.
    raw = _segment(u, w, wt) if len(u) >= 2 else [(0, len(u))]
    merged: list[tuple[int, int, float]] = []
    for i, j in raw:
        s = round(2.0 * _line(u[i:j], w[i:j], wt[i:j])[0]) / 2.0 if j - i >= 2 else 0.0
        if merged and merged[-1][2] == s:
            merged[-1] = (merged[-1][0], j, s)
        else:
            merged.append((i, j, s))

    sections: list[NoiseSection] = []
    for i, j, _ in merged:
        slope = _line(u[i:j], w[i:j], wt[i:j])[0] if j - i >= 2 else float("nan")
        rounded = round(2.0 * slope) / 2.0 if math.isfinite(slope) else float("nan")
        m_slope = None
        if j - i >= 2 and np.all(np.isfinite(wm[i:j])):
            m_slope = _line(u[i:j], wm[i:j], wt_m[i:j])[0]
        name, alpha = classify(slope, m_slope, quantity) if math.isfinite(slope) else ("unidentified", None)
        sections.append(NoiseSection(tau_min=float(tau[i]), tau_max=float(tau[j - 1]), slope=float(slope),
                                     rounded_slope=float(rounded), mdev_slope=m_slope,
                                     rounded_mdev_slope=None if m_slope is None else round(2.0 * m_slope) / 2.0,
                                     noise_type=name, psd_slope=alpha, n_points=j - i))

    def first(rounded: float) -> tuple[int, int] | None:
        for (i, j, _), sec in zip(merged, sections, strict=True):
            if sec.rounded_slope == rounded:
                return i, j
        return None

    local = _local_slopes(u, w)

    def level(rounded: float) -> float | None:
        r = first(rounded)
        if r is None:
            return None
        k = _core(local, r[0], r[1], rounded)
        return _fixed_slope_level(u[k], w[k], ws[k], rounded)

    arw, rrw, q, ramp = level(-0.5), level(0.5), level(-1.0), level(1.0)
    rrw = rrw * math.sqrt(3.0) if rrw is not None else None
    q = q / math.sqrt(3.0) if q is not None else None
    ramp = ramp * math.sqrt(2.0) if ramp is not None else None
    b = s_min = t_min = None
    # The bias-instability floor is where the curve bottoms out: a flat stretch after which it goes
    # lower again (a hump from a periodic artefact, such as the FOGs' 0.95 Hz ramp-peak comb, between
    # two white-noise stretches) is no floor, and reading B there overstates it by orders of magnitude.
    for (i, j, _), sec in zip(merged, sections, strict=True):
        if sec.rounded_slope != 0.0:
            continue
        k = i + int(np.argmin(dev[i:j]))
        if j < len(dev) and float(np.min(dev[j:])) < float(dev[k]):
            continue
        s_min, t_min = float(dev[k]), float(tau[k])
        b = s_min / BIAS_FACTOR
        break
    return NoiseTypes(sections=sections, fit=fit_allan(allan), arw=arw, bias_instability=b, bias_instability_sigma_min=s_min,
                      bias_instability_tau=t_min, rrw=rrw, quantization=q, rate_ramp=ramp,
                      unit=allan.unit, quantity=quantity)


DEG = 180.0 / math.pi

#: coefficient → key of the unit conversion below
_CONV_KEY = {"Q": "q", "N": "arw", "B": "bias", "K": "rrw", "R": "ramp"}


def _conversions(nt: NoiseTypes) -> tuple[dict[str, tuple[float, str]], dict[str, str]]:
    """Factors to the units engineers quote (when the unit is SI) and the names of the five terms."""
    unit = nt.unit
    if nt.quantity == "rotation_rate" and unit == "rad/s":
        conv = {
            "arw": (DEG * 60.0, "deg/√h"), "bias": (DEG * 3600.0, "deg/h"),
            "rrw": (DEG * 3600.0 * 60.0, "deg/h/√h"), "q": (DEG * 3600.0, "arcsec"),
            "ramp": (DEG * 3600.0 * 3600.0, "deg/h²"),
        }
        names = {"Q": "quantization", "N": "angle random walk", "B": "bias instability",
                 "K": "rate random walk", "R": "rate ramp"}
    elif nt.quantity == "acceleration" and unit == "m/s^2":
        conv = {
            "arw": (60.0, "m/s/√h"), "bias": (1e6 / 9.80665, "µg"), "rrw": (60.0, "m/s²/√h"),
            "q": (1.0, "m/s"), "ramp": (3600.0, "m/s²/h"),
        }
        names = {"Q": "quantization", "N": "velocity random walk", "B": "bias instability",
                 "K": "acceleration random walk", "R": "acceleration ramp"}
    else:
        conv = {
            "arw": (1.0, f"{unit}·√s"), "bias": (1.0, unit), "rrw": (1.0, f"{unit}/√s"),
            "q": (1.0, f"{unit}·s"), "ramp": (1.0, f"{unit}/s"),
        }
        names = {"Q": "quantization", "N": "angle/velocity random walk", "B": "bias instability",
                 "K": "rate/acceleration random walk", "R": "rate/acceleration ramp"}
    return conv, names


def _human(nt: NoiseTypes) -> list[str]:
    conv, names = _conversions(nt)
    lines: list[str] = []
    if nt.fit is None:
        lines.append("IEEE 952 fit: too few τ for the five terms")
    else:
        excl = (f"; τ left out (beyond the model): {', '.join(f'{t:g}' for t in nt.fit.excluded_taus)} s"
                if nt.fit.excluded_taus else "")
        lines.append(f"IEEE 952 fit of {len(nt.fit.taus)} octave-spaced τ, weighted by their EDF (χ²/dof "
                     f"{nt.fit.chi2:.1f}/{nt.fit.dof}){excl}:")
        for term, c in nt.fit.coefficients.items():
            f, u = conv[_CONV_KEY[term]]
            where = f"τ {c.tau_range[0]:g}–{c.tau_range[1]:g} s"
            if c.value is not None and c.u is not None and c.lower is not None:
                lines.append(f"  {names[term]} {term}: {c.value * f:.4g} ± {c.u * f:.2g} {u} (k = 1), "
                             f"{100 * c.confidence:g} % [{c.lower * f:.4g}, {c.upper * f:.4g}] ({where})")
            else:
                lines.append(f"  {names[term]} {term}: < {c.upper * f:.3g} {u} ({100 * c.confidence:g} % upper "
                             f"bound; not resolved, {where} constrain it)")

    def fmt(key: str, value: float | None) -> str:
        if value is None:
            return "not present"
        f, u = conv[key]
        return f"{value * f:.4g} {u}"

    lines.append("read at a slope (the paper's way, for comparison):")
    lines.append(f"  {names['N']} (σ at τ=1 s on the −½ line): {fmt('arw', nt.arw)}")
    if nt.bias_instability is not None:
        lines.append(f"  bias instability (σ_min/0.664): {fmt('bias', nt.bias_instability)}"
                     f"  [σ_min {fmt('bias', nt.bias_instability_sigma_min)} at τ_min {nt.bias_instability_tau:g} s]")
    else:
        lines.append("  bias instability (σ_min/0.664): not present (no flat section)")
    lines.append(f"  {names['K']} (σ at τ=3 s on the +½ line): {fmt('rrw', nt.rrw)}")
    if nt.quantization is not None:
        lines.append(f"  quantization (σ at τ=√3 s on the −1 line): {fmt('q', nt.quantization)}")
    if nt.rate_ramp is not None:
        lines.append(f"  {names['R']} (σ at τ=√2 s on the +1 line): {fmt('ramp', nt.rate_ramp)}")
    return lines

"""Confidence intervals of Allan-type deviations: noise identification and equivalent degrees of freedom.

* EDF: the algorithm of C. A. Greenhall and W. J. Riley, "Uncertainty of stability variances based on
  finite differences", Proc. 35th PTTI (2003), which NIST SP1065 (§5.2.10, "Greenhall's EDF") adopts.
  It models the estimator as the mean of M squared d-th differences z of (averaged) phase and computes
  edf = M·s_z(0)² / BasicSum from the generalised autocovariance s_z of z. By default it runs as
  published, as Stable32 and allantools do: the basic sum term by term up to J = 100 terms, the
  paper's tabulated a0/a1 (and b0/b1) asymptotic coefficients above. ``exact=True`` sums every term
  instead (above ``EXACT_TERMS`` by the trapezoid/Euler-Maclaurin identity Σ h(j/S) ≈ S·∫h +
  (h(0)+h(end))/2, integrated piecewise between the kinks at integer lags by Gauss-Legendre, ~1e-4).
  Tabulated and exact differ by < 2 % in EDF on the Stable32 reference data, < 0.2 % in the bounds.
* Noise type per τ, as Stable32 does it: the lag-1 autocorrelation method of W. J. Riley and
  C. A. Greenhall, "Power law noise identification using the lag 1 autocorrelation", Proc. 18th EFTF
  (2004), on τ-averages where there are at least 30 of them; below that the B1 bias ratio (Barnes'
  N-sample over 2-sample variance) with R(n) = MVAR/AVAR where B1 points to phase noise (NIST SP1065
  §5.6). Checked τ by τ against Stable32 1.60's printed α on six reference data sets (tests/data).
* Interval: χ² bounds, SP1065 eq. (45): σ²·edf/χ²(1-p/2, edf) ≤ σ²_true ≤ σ²·edf/χ²(p/2, edf).

α is the exponent of the rate (frequency) PSD, S_y(f) ∝ f^α: for a gyro, 2 = white angle
(quantisation), 1 = flicker angle, 0 = white rate (ARW), -1 = flicker rate (bias instability),
-2 = rate random walk.
"""

from __future__ import annotations

import functools
from math import comb

import numpy as np
from scipy import stats

ALPHA_MIN = -2
ALPHA_MAX = 2
EXACT_TERMS = 4096
# Greenhall & Riley (2003) §4: the basic sum is evaluated up to JMAX terms, the tables below above it.
JMAX = 100
# Their tables 1-3, column d = 2 (the Allan variances): 1/edf ≈ (a0 − a1/r)/r with r = M/S. Checked
# against our exact sum at r = 20, 40 (m = 2000): all agree to the 3-4 digits printed.
TABLE1_MODIFIED = {2: (7.0 / 9.0, 0.5), 1: (0.997, 0.616), 0: (1.033, 0.607), -1: (1.048, 0.534),
                   -2: (1.302, 0.535)}
TABLE2_UNMODIFIED = {1: (790.0, 410.0), 0: (2.0 / 3.0, 1.0 / 3.0), -1: (0.852, 0.375), -2: (1.079, 0.368)}
TABLE3_FLICKER_PM = (15.23, 12.0)  # s_z(0) ≈ b0 + b1·ln m, unmodified α = 1
# Riley & Greenhall (2004) and Stable32: the lag-1 autocorrelation needs about 30 τ-averages.
MIN_LAG1_AVERAGES = 30
B1_MUS = (-2, -1, 0, 1)  # τ exponents of σ² that the B1 ratio chooses between
# Above this filter factor the finite-F second difference of s_w loses digits to cancellation;
# the F → ∞ limit (s_w with α+2, equal up to a constant factor that cancels in the EDF ratio) is used.
LARGE_F = 1000


@functools.cache
def _gauss_legendre() -> tuple[np.ndarray, np.ndarray]:
    """256-point Gauss-Legendre nodes and weights, made on first use: the eigenvalue problem behind
    them took 0.6 s of every start-up on a busy machine, and most runs never need them."""
    return np.polynomial.legendre.leggauss(256)


def _sw(t: np.ndarray, alpha: int) -> np.ndarray:
    """Generalised autocovariance of the integrated phase for S_y ∝ f^α, up to a constant.

    The spectrum of w = ∫x is ∝ f^(α-4), so its generalised autocovariance is ∝ |t|^(3-α), with a
    log factor when the power is even (odd α). Signs follow the paper; constant factors cancel.
    """
    a = np.abs(t)
    with np.errstate(divide="ignore", invalid="ignore"):
        log_a = np.where(a > 0, np.log(np.where(a > 0, a, 1.0)), 0.0)
    if alpha == 2:
        return -a
    if alpha == 1:
        return a**2 * log_a
    if alpha == 0:
        return a**3
    if alpha == -1:
        return -(a**4) * log_a
    if alpha == -2:
        return -(a**5)
    if alpha == -3:
        return a**6 * log_a
    if alpha == -4:
        return a**7
    raise ValueError(f"noise exponent alpha={alpha} outside -4..2")


def _sx(t: np.ndarray, f: float, alpha: int, limit: bool = False) -> np.ndarray:
    """Autocovariance of phase averaged over 1/F of τ (F = m: no averaging, F = 1: modified).

    ``limit`` gives the F → ∞ form, the second derivative of s_w up to a polynomial of degree < 2d
    (which the d-th difference removes): s_w(α+2) for α ≤ 0, 2·ln|t| for α = 1. For large F the
    finite form loses digits to cancellation, and the limit is what the sum tends to.
    """
    if limit:
        if alpha <= 0:
            return _sw(t, alpha + 2)
        if alpha == 1:
            a = np.abs(t)
            with np.errstate(divide="ignore"):
                return 2.0 * np.log(a)
        raise ValueError("no F → ∞ limit for white PM (alpha=2)")
    h = 1.0 / f
    return f * f * (2.0 * _sw(t, alpha) - _sw(t - h, alpha) - _sw(t + h, alpha))


def _binomial_autocorrelation(d: int) -> np.ndarray:
    """Coefficients of the autocorrelation of the d-th difference filter, lags -d..d."""
    c = np.array([1.0])
    for _ in range(d):
        c = np.convolve(c, [1.0, -1.0])
    return np.convolve(c, c[::-1])


def _sz(t: np.ndarray, f: float, alpha: int, d: int, limit: bool = False) -> np.ndarray:
    """Autocovariance of the d-th difference z at lag t (in units of τ)."""
    coeffs = _binomial_autocorrelation(d)
    out = np.zeros_like(t, dtype=np.float64)
    for k, c in zip(range(-d, d + 1), coeffs, strict=True):
        out += c * _sx(t + k, f, alpha, limit)
    return out


def _sum_exact(j_max: int, m_terms: float, s: float, f: float, alpha: int, d: int, limit: bool) -> float:
    """Σ_{j=1}^{J-1} (1 - j/M) s_z(j/S)², term by term."""
    if j_max <= 1:
        return 0.0
    j = np.arange(1, j_max, dtype=np.float64)
    return float(np.dot(1.0 - j / m_terms, _sz(j / s, f, alpha, d, limit) ** 2))


def _sum_sparse(j_max: int, m_terms: int, s: float, f: float, d: int) -> float:
    """The same sum for unmodified white PM: on the lag grid j/m, s_x is non-zero only at integer τ."""
    j = np.arange(int(s), j_max, int(s), dtype=np.float64)
    return float(np.dot(1.0 - j / m_terms, _sz(j / s, f, 2, d) ** 2))


def _sum_integral(j_max: int, m_terms: int, s: float, f: float, alpha: int, d: int) -> float:
    """The same sum for many terms: Σ_{j=0}^{J} h(j/S) ≈ S·∫h + (h(0) + h(J/S))/2, minus both ends.

    The integral is taken piecewise between integer lags (where s_z has its kinks) by Gauss-Legendre,
    with the F → ∞ form of s_z when F is large; the two end values use the exact finite-F form.
    """
    limit = f >= LARGE_F
    t_end = j_max / s
    edges = np.unique(np.concatenate([np.arange(0.0, np.floor(t_end) + 1.0), [t_end]]))
    integral = 0.0
    nodes, weights = _gauss_legendre()
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        t = 0.5 * (b - a) * nodes + 0.5 * (b + a)
        h = (1.0 - t * s / m_terms) * _sz(t, f, alpha, d, limit) ** 2
        integral += 0.5 * (b - a) * float(np.dot(weights, h))
    ends = _sz(np.array([0.0, t_end]), f, alpha, d, limit and alpha <= 0) ** 2
    ends *= np.array([1.0, 1.0 - j_max / m_terms])
    return s * integral - 0.5 * (ends[0] + ends[1])


def _edf_sum(j_max: int, m_terms: float, s: float, f: float, alpha: int, d: int, limit: bool) -> float:
    """M·s_z(0)²/BasicSum(J, M, S, F) with every term of the basic sum evaluated (paper eq. 10)."""
    sz0, sz_j = _sz(np.array([0.0, j_max / s]), f, alpha, d, limit)
    inner = _sum_exact(j_max, m_terms, s, f, alpha, d, limit)
    basic = sz0**2 + (1.0 - j_max / m_terms) * sz_j**2 + 2.0 * inner
    return float(m_terms * sz0**2 / basic)


def _edf_exact(alpha: int, m: int, f: float, s: float, m_terms: int, j_max: int, d: int,
               modified: bool) -> float:
    """The EDF from the basic sum at every J, with the quadrature above ``EXACT_TERMS`` terms."""
    # Large F: use the limit where the finite form cancels badly (α ≤ 0); white and flicker PM keep the
    # finite form at the lags that are evaluated one by one (it does not cancel for them).
    limit = f >= LARGE_F and alpha <= 0
    if j_max <= EXACT_TERMS:
        inner = _sum_exact(j_max, m_terms, s, f, alpha, d, limit)
    elif alpha == 2 and not modified:
        inner = _sum_sparse(j_max, m_terms, s, f, d)
    else:
        inner = _sum_integral(j_max, m_terms, s, f, alpha, d)
    sz0, sz_j = _sz(np.array([0.0, j_max / s]), f, alpha, d, limit)
    basic = sz0**2 + (1.0 - j_max / m_terms) * sz_j**2 + 2.0 * inner
    return float(m_terms * sz0**2 / basic)


def _edf_tabulated(alpha: int, m: int, f: float, s: float, m_terms: int, j_max: int, d: int,
                   modified: bool) -> float:
    """Greenhall & Riley (2003) §4 as published: the basic sum up to ``JMAX`` terms, their tables above.

    Case 1 modified (F = 1); case 2 unmodified α ≤ 0 (F = ∞ where m(d+1) > JMAX); case 3 unmodified
    flicker PM (tables 2 and 3); case 4 unmodified white PM (closed form). Where J > JMAX but
    r = M/S < d+1 the paper evaluates the sum for JMAX terms at the stride factor JMAX/r.
    """
    r = m_terms / s
    if modified:
        if j_max <= JMAX:
            return _edf_sum(j_max, m_terms, s, 1.0, alpha, d, False)
        if r >= d + 1:
            a0, a1 = TABLE1_MODIFIED[alpha]
            return r / (a0 - a1 / r)
        return _edf_sum(JMAX, JMAX, JMAX / r, 1.0, alpha, d, False)
    if alpha <= 0:
        if j_max <= JMAX:
            if m * (d + 1) <= JMAX:
                return _edf_sum(j_max, m_terms, s, float(m), alpha, d, False)
            return _edf_sum(j_max, m_terms, s, np.inf, alpha, d, True)
        if r >= d + 1:
            a0, a1 = TABLE2_UNMODIFIED[alpha]
            return r / (a0 - a1 / r)
        return _edf_sum(JMAX, JMAX, JMAX / r, np.inf, alpha, d, True)
    if alpha == 1:
        if j_max <= JMAX:
            return _edf_sum(j_max, m_terms, s, float(m), alpha, d, False)
        b = TABLE3_FLICKER_PM[0] + TABLE3_FLICKER_PM[1] * np.log(m)  # ≈ s_z(0) for large m
        if r >= d + 1:
            a0, a1 = TABLE2_UNMODIFIED[alpha]
            return b * b * r / (a0 - a1 / r)
        sp = JMAX / r
        sz0 = float(_sz(np.array([0.0]), sp, 1, d)[0])
        basic = sz0**2 + 2.0 * _sum_exact(JMAX, JMAX, sp, sp, 1, d, False)  # (1 − J/M) = 0 here
        return float(b * b * JMAX / basic)
    if np.ceil(r) <= d:  # white PM with very few terms: the paper's closed form does not apply
        return _edf_exact(alpha, m, f, s, m_terms, j_max, d, modified)
    a0 = comb(4 * d, 2 * d) / comb(2 * d, d) ** 2
    return m_terms / (a0 - 0.5 * d / r)


def edf_greenhall(alpha: int, m: int, n_phase: int, *, modified: bool, overlapping: bool = True,
                  d: int = 2, exact: bool = False) -> float:
    """Equivalent degrees of freedom of an Allan-type variance (Greenhall & Riley 2003).

    ``d`` = 2 for Allan and modified Allan variance; ``n_phase`` = number of phase points;
    ``modified`` selects phase averaging over τ (filter factor F = 1) versus none (F = m);
    ``overlapping`` selects stride 1 (stride factor S = m) versus stride m (S = 1).

    By default the paper's algorithm as published (and as Stable32 and allantools run it): the basic
    sum up to JMAX = 100 terms, the tabulated asymptotic forms above. ``exact=True`` sums every term
    (quadrature above ``EXACT_TERMS``) at the true F; the two differ by < 2 % in EDF on the reference
    data (PHASE.DAT m = 64: 21.24 tabulated, 20.92 exact, from the F = ∞ form of the table), which
    moves a 68 % bound by < 0.2 %. The table is the default so that a certificate's intervals can be
    reproduced with Stable32.
    """
    alpha = int(alpha)
    if not ALPHA_MIN - 2 <= alpha <= ALPHA_MAX:
        raise ValueError(f"noise exponent alpha={alpha} outside -4..2")
    f = 1.0 if modified else float(m)
    s = float(m) if overlapping else 1.0
    length = m / f + m * d
    if n_phase < length:
        raise ValueError(f"{n_phase} phase points are too few for m={m}")
    m_terms = 1 + int(np.floor(s * (n_phase - length) / m))
    j_max = min(m_terms, int((d + 1) * s))
    if exact or d != 2 or alpha < ALPHA_MIN:  # the tables below are those for d = 2, α = 2 … −2
        return _edf_exact(alpha, m, f, s, m_terms, j_max, d, modified)
    return _edf_tabulated(alpha, m, f, s, m_terms, j_max, d, modified)


def lag1_alpha(x: np.ndarray, m: int, max_points: int = 1 << 18, d_max: int = 2) -> int | None:
    """Noise exponent α at averaging factor m from the lag-1 autocorrelation (Riley & Greenhall 2004).

    ``x`` is phase in sample units; the τ-averaged rate is its m-lag first difference, decimated by m.
    At most ``max_points`` averages are used: the lag-1 correlation of 262,144 of them is known to ±0.002,
    against steps of 0.25 between noise types, and a day at 100 Hz has 8.6 M (each call was a
    strided pass over 1 M samples).
    Returns None when fewer than ``MIN_LAG1_AVERAGES`` averages exist: the estimate is unreliable there.
    """
    n_avg = (len(x) - 1) // m
    if n_avg < MIN_LAG1_AVERAGES:
        return None
    n_avg = min(n_avg, max_points)
    z = np.diff(x[: n_avg * m + 1 : m])
    for d in range(d_max + 1):
        z = z - z.mean()
        denom = float(np.dot(z, z))
        if denom <= 0.0:
            return None
        r1 = float(np.dot(z[:-1], z[1:])) / denom
        delta = r1 / (1.0 + r1)
        if delta < 0.25 or d == d_max:
            p = -2.0 * (delta + d)
            return int(np.clip(np.rint(p), ALPHA_MIN, ALPHA_MAX))
        z = np.diff(z)
    return None  # pragma: no cover - the loop always returns


def b1_expected(n: int, mu: float) -> float:
    """Barnes' bias ratio B1(N, r = 1, μ): expected N-sample over 2-sample variance for σ²(τ) ∝ τ^μ."""
    if mu == 0:
        return n * np.log(n) / (2.0 * (n - 1) * np.log(2.0))
    return n * (1.0 - n**mu) / (2.0 * (n - 1) * (1.0 - 2.0**mu))


def b1_ratio(x: np.ndarray, m: int) -> float | None:
    """Observed B1 at averaging factor m: N-sample variance of the N τ-averages over their Allan variance.

    A straight line is fitted to the averages and removed first (a frequency drift would otherwise
    read as random walk). Stable32's α below 30 averages are reproduced with this and not without
    it (17 of 17 τ on the reference data against 11). None with fewer than 3 averages or no variation.
    """
    n = (len(x) - 1) // m
    if n < 3:
        return None
    y = np.diff(x[: n * m + 1 : m])
    t = np.arange(n, dtype=np.float64) - 0.5 * (n - 1)
    resid = y - y.mean() - t * (np.dot(t, y) / np.dot(t, t))
    dy = np.diff(resid)
    avar = float(np.dot(dy, dy)) / (2.0 * (n - 1))
    if avar <= 0.0:
        return None
    return float(np.dot(resid, resid)) / (n - 1) / avar


def rn_expected(m: int, alpha: int) -> float:
    """R(n) = MVAR/AVAR at averaging factor m for white PM, flicker PM and white FM (IEEE 1139 levels).

    Flicker PM assumes the measurement bandwidth f_h = 1/(2τ0), so 2π·f_h·τ = π·m.
    """
    if alpha == 2:
        return 1.0 / m
    if alpha == 1:
        return 3.0 * np.log(256.0 / 27.0) / (2.0 * (1.038 + 3.0 * np.log(np.pi * m)))
    if alpha == 0:
        return 0.5
    raise ValueError("R(n) separates only white PM, flicker PM and white FM")


def b1_rn_alpha(x: np.ndarray, m: int, mod_ratio: float) -> int | None:
    """α from the B1 bias ratio, with R(n) = MVAR/AVAR (``mod_ratio``) where B1 says phase noise.

    The observed B1 picks μ ∈ {−2, −1, 0, 1} (α = 2/1, 0, −1, −2) with the boundaries at the geometric
    means of neighbouring expected values. B1 cannot tell white from flicker PM (both μ = −2) and with
    few averages barely tells them from white FM (B1 = (N+1)/1.5N against 1), so for μ = −2 the
    nearest R(n) among white PM, flicker PM and white FM decides. This reproduces every α Stable32
    1.60 prints for τ with fewer than 30 averages on its six reference data sets (17 τ, tests/data).
    """
    b1 = b1_ratio(x, m)
    if b1 is None or not np.isfinite(mod_ratio) or mod_ratio <= 0.0:
        return None
    n = (len(x) - 1) // m
    expected = [b1_expected(n, mu) for mu in B1_MUS]
    k = sum(b1 > np.sqrt(lo * hi) for lo, hi in zip(expected[:-1], expected[1:], strict=True))
    mu = B1_MUS[k]
    if mu != -2:
        return {-1: 0, 0: -1, 1: -2}[mu]
    return min((2, 1, 0), key=lambda a: abs(np.log(mod_ratio / rn_expected(m, a))))


def _mod_ratio(x: np.ndarray, m: int) -> float:
    """MVAR/AVAR of phase x at factor m, directly (for callers that have not computed both)."""
    v = x[2 * m :] - 2.0 * x[m:-m] + x[: -2 * m]
    c = np.concatenate([[0.0], np.cumsum(v)])
    u = c[m:] - c[:-m]
    return float(np.mean(u * u) / m**2 / np.mean(v * v)) if len(u) and np.any(v) else float("nan")


def identify_alphas(x: np.ndarray, ms: np.ndarray,
                    mod_ratio: np.ndarray | None = None) -> tuple[np.ndarray, list[str]]:
    """α per averaging factor as Stable32 identifies it, and the method used for each.

    Lag-1 autocorrelation where there are at least ``MIN_LAG1_AVERAGES`` τ-averages ("lag1"), below
    that the B1 ratio and R(n) ("b1"); where neither gives an answer (constant data) the previous α
    ("carried"). ``mod_ratio``: MVAR/AVAR per m of this record, computed here when not given.
    """
    out = np.zeros(len(ms), dtype=np.int64)
    methods: list[str] = []
    last = 0
    for i, m in enumerate(int(v) for v in ms):
        a = lag1_alpha(x, m)
        method = "lag1"
        if a is None and (len(x) - 1) // m < MIN_LAG1_AVERAGES:
            ratio = _mod_ratio(x, m) if mod_ratio is None else float(mod_ratio[i])
            a, method = b1_rn_alpha(x, m, ratio), "b1"
        if a is None:
            a, method = last, "carried"
        last = a
        out[i] = a
        methods.append(method)
    return out, methods


def chi2_interval(dev: np.ndarray, edf: np.ndarray, ci: float) -> tuple[np.ndarray, np.ndarray]:
    """Two-sided χ² confidence bounds of deviations with ``edf`` degrees of freedom, coverage ``ci``."""
    dev = np.asarray(dev, dtype=np.float64)
    edf = np.asarray(edf, dtype=np.float64)
    lo_q = stats.chi2.ppf(0.5 + ci / 2.0, edf)
    hi_q = stats.chi2.ppf(0.5 - ci / 2.0, edf)
    return dev * np.sqrt(edf / lo_q), dev * np.sqrt(edf / hi_q)

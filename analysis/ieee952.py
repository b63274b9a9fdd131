"""IEEE Std 952 noise coefficients fitted to an Allan variance curve, each with its uncertainty.

The model (IEEE 952-1997 Annex C) is linear in the squared coefficients:

    σ²(τ) = 3Q²/τ² + N²/τ + (0.664·B)² + K²τ/3 + R²τ²/2

(Q quantization, N angle/velocity random walk, B bias instability with the floor 0.664·B,
0.664 = √(2 ln2/π), K rate/acceleration random walk, R rate ramp). Reading each term off the curve at
one slope lets its neighbours leak in: the minimum of a curve is where the white noise still adds to
the flicker floor, so B read there is high. A fit of all five terms at once separates them.

* Observations: the octave OADEV² values. σ̂² at one τ is σ²·χ²_ν/ν with ν the EDF of the confidence
  intervals (``analysis.allan_edf``), so var(σ̂²) = 2σ⁴/ν. The weights 1/var use the *model's* σ², not
  the observed one, refitted until they agree (weighting by the observation gives low points more
  weight and biases every term low).
* The squared coefficients are constrained non-negative (non-negative least squares); their covariance
  is that of the weighted design matrix with all five terms free, scaled by the reduced χ² where that
  exceeds 1, so a term held at zero still widens the others as much as the data allow it to.
* τ whose deviation the five-term model cannot reach (a periodic artefact such as the FOGs' 0.95 Hz
  ramp-peak comb: a hump at 0.1-10 s) are left out and listed in the result: first the contiguous
  window of τ whose removal lowers χ² by more than ``OUTLIER_COST`` per τ the most, then single τ while
  the worst one's χ² tail probability is below ``OUTLIER_P``.
* A term is an estimate when its squared coefficient exceeds ``SIGNIFICANCE`` of its standard
  uncertainties; else it is given as an upper bound, the upper end of its ``CONFIDENCE`` interval
  (whose lower end is zero), with the τ range whose points carry 90 % of its variance (where the data
  constrain it). Never silently absent. Bound and interval use the same quantile, so the procedure
  covers the truth at ``CONFIDENCE`` whichever of the two the data choose (a one-sided 95 % bound
  beside a two-sided 95 % interval would cover a term near the threshold 92.5 % of the time).

Intervals are on the squared coefficient (where the estimate is linear in the data) and mapped through
the square root, so they are asymmetric; the standard uncertainty is the linearised u(θ)/(2√θ).
Units: those of the Allan result (Q unit·s, N unit·√s, B unit, K unit/√s, R unit/s).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Literal

import numpy as np
from pydantic import BaseModel, Field
from scipy import optimize, stats

from analysis.allan import AllanResult, edf_for_alphas

BIAS_FACTOR = math.sqrt(2.0 * math.log(2.0) / math.pi)  # 0.664282: the flicker floor is 0.664·B
TERMS: tuple[str, ...] = ("Q", "N", "B", "K", "R")
SIGNIFICANCE = 2.0  # standard uncertainties a squared coefficient must exceed to be an estimate
CONFIDENCE = 0.95  # of intervals and of upper bounds
OUTLIER_P = 1e-4  # χ² tail probability below which a τ is no part of the five-term model
OUTLIER_COST = float(stats.chi2.isf(OUTLIER_P, 1))  # 15.1: χ² a left-out τ must save
SUPPORT = 0.9  # share of a term's variance whose τ make its τ range
MAX_ITER = 50
OCTAVE = 1.99  # τ ratio of neighbouring fitted points (2 up to the rounding of m)

Term = Literal["Q", "N", "B", "K", "R"]


class Coefficient(BaseModel):
    """One IEEE 952 coefficient: an estimate with its uncertainty, or an upper bound."""

    term: Term
    kind: Literal["estimate", "upper bound"]
    value: float | None = Field(description="the estimate (None for an upper bound)")
    u: float | None = Field(description="standard uncertainty of the estimate (k = 1)")
    lower: float | None = Field(description="lower end of the two-sided interval at `confidence`")
    upper: float = Field(description="upper end of the interval, or the one-sided upper bound")
    confidence: float = CONFIDENCE
    tau_range: tuple[float, float] = Field(description="τ (s) of the points that carry 90 % of its variance")
    squared: float = Field(description="fitted squared coefficient (≥ 0)")
    squared_u: float = Field(description="its standard uncertainty")

    @property
    def figure(self) -> float:
        """The value to quote: the estimate, or the bound."""
        return self.value if self.value is not None else self.upper


class Ieee952Fit(BaseModel):
    """The weighted fit of the five-term model to the octave Allan variance."""

    coefficients: dict[str, Coefficient]
    taus: list[float] = Field(description="τ (s) used in the fit")
    excluded_taus: list[float] = Field(description="τ left out: the five-term model cannot reach them")
    model_adev: list[float] = Field(description="√ of the fitted model at every τ of the Allan deviation")
    chi2: float
    dof: int
    scale: float = Field(description="√(χ²/dof) where above 1: the factor the uncertainties were widened by")
    unit: str

    def get(self, term: str) -> Coefficient:
        return self.coefficients[term]


def design(taus: np.ndarray) -> np.ndarray:
    """Columns of the model in the squared coefficients (Q², N², B², K², R²)."""
    t = np.asarray(taus, dtype=np.float64)
    return np.column_stack([3.0 / t**2, 1.0 / t, np.full_like(t, BIAS_FACTOR**2), t / 3.0, t**2 / 2.0])


def _nnls_weighted(a: np.ndarray, y: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Non-negative weighted LS, with the columns scaled to unit weighted norm (they span ~20 decades)."""
    sw = np.sqrt(w)
    aw = a * sw[:, None]
    norm = np.linalg.norm(aw, axis=0)
    norm[norm == 0] = 1.0
    theta, _ = optimize.nnls(aw / norm, y * sw, maxiter=50 * a.shape[1])
    return theta / norm


def _irls(a: np.ndarray, y: np.ndarray, edf: np.ndarray, start: np.ndarray | None = None,
          max_iter: int = MAX_ITER) -> tuple[np.ndarray, np.ndarray]:
    """Fit with weights ν/(2·model²), iterated until the model settles, from the model ``start`` (else
    from the observations' own)."""
    model = y.copy() if start is None else start.copy()
    theta = np.zeros(a.shape[1])
    for _ in range(max_iter):
        w = edf / (2.0 * model**2)
        new = _nnls_weighted(a, y, w)
        new_model = np.maximum(a @ new, 1e-300)
        done = float(np.max(np.abs(new_model - model) / new_model)) < 1e-9
        theta, model = new, new_model
        if done:
            break
    return theta, model


def _tail_p(y: np.ndarray, model: np.ndarray, edf: np.ndarray) -> np.ndarray:
    """Two-sided χ² tail probability of each observed σ̂² under the model."""
    q = edf * y / model
    return 2.0 * np.minimum(stats.chi2.cdf(q, edf), stats.chi2.sf(q, edf))


def _chi2(a: np.ndarray, y: np.ndarray, nu: np.ndarray, start: np.ndarray, max_iter: int) -> float:
    _, model = _irls(a, y, nu, start, max_iter)
    return float(np.sum(nu / 2.0 * (y / model - 1.0) ** 2))


def _worst_window(a: np.ndarray, y: np.ndarray, nu: np.ndarray, max_len: int) -> tuple[int, int]:
    """The contiguous points [start, stop) whose exclusion lowers χ² by more than ``OUTLIER_COST`` per
    point the most (an empty window where none does). The EDF are held fixed while windows are tried,
    and each trial fit starts from the weights of the fit of all points (a few iterations rank them)."""
    _, model = _irls(a, y, nu)
    best, window = _chi2(a, y, nu, model, MAX_ITER), (0, 0)
    n = len(y)
    for k in range(1, max_len + 1):
        for i in range(n - k + 1):
            keep = np.r_[0:i, i + k:n]
            cost = _chi2(a[keep], y[keep], nu[keep], model[keep], 4) + OUTLIER_COST * k
            if cost < best:
                best, window = cost, (i, i + k)
    return window


def _tau_range(contrib: np.ndarray, taus: np.ndarray) -> tuple[float, float]:
    """τ span of the fewest points that carry ``SUPPORT`` of a term's variance."""
    total = float(contrib.sum())
    if not total > 0:
        return float(taus.min()), float(taus.max())
    order = np.argsort(contrib)[::-1]
    k = int(np.searchsorted(np.cumsum(contrib[order]) / total, SUPPORT)) + 1
    chosen = taus[order[:k]]
    return float(chosen.min()), float(chosen.max())


EXPONENTS = np.array([-2.0, -1.0, 0.0, 1.0, 2.0])  # of τ in each column


def model_alphas(taus: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """The noise exponent α (S_y ∝ f^α) that dominates the fitted model at each τ.

    From the local log-slope μ of the model's σ²: α = −μ − 1 between rate random walk (μ = 1, α = −2)
    and white rate (μ = −1, α = 0); μ = −2 is the model's quantization term, white angle (α = 2).
    The EDF tables stop at α = −2, so rate ramp (μ = 2) is taken as rate random walk.
    """
    parts = design(taus) * theta
    total = parts.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        mu = np.where(total > 0, parts @ EXPONENTS / total, -1.0)
    alpha = np.clip(np.rint(-mu - 1.0), -2, 0)
    return np.where(mu < -1.5, 2, alpha).astype(int)


EdfOf = Callable[[np.ndarray], np.ndarray]


def fit_ieee952(taus: Sequence[float], adev: Sequence[float], edf: Sequence[float], *,
                unit: str = "counts", edf_of: EdfOf | None = None) -> Ieee952Fit | None:
    """Weighted NNLS fit of the IEEE 952 model to an Allan deviation with its EDF per τ.

    ``edf_of`` gives the EDF of every τ for given noise exponents: the weights then follow the noise
    the fitted model has at each τ (refitted until that settles), not the α identified from the data,
    which at the last octaves rests on a handful of τ-averages (at τ = T/4 the B1 ratio of 4 averages
    took a white-plus-flicker floor for flicker angle noise, an EDF of 119 where 3 is right, and that one
    point pulled B below its truth). None when fewer usable points than twice the number of terms remain.
    """
    t_all = np.asarray(taus, dtype=np.float64)
    dev_all = np.asarray(adev, dtype=np.float64)
    edf_all = np.asarray(edf, dtype=np.float64)
    ok = np.isfinite(dev_all) & (dev_all > 0) & np.isfinite(edf_all) & (edf_all > 0) & (t_all > 0)
    p = len(TERMS)
    if ok.sum() < 2 * p:
        return None
    a_all = design(t_all)
    y_all = dev_all**2

    def fit(use: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """θ, model σ² and EDF of the points ``use``, the EDF following the model's noise types."""
        a, y, nu = a_all[use], y_all[use], edf_all[use]
        alphas = None
        for _ in range(8):
            theta, model = _irls(a, y, nu)
            if edf_of is None:
                break
            new_alphas = model_alphas(t_all, theta)
            if alphas is not None and np.array_equal(new_alphas, alphas):
                break
            alphas = new_alphas
            nu = np.maximum(edf_of(alphas)[use], 1e-3)
        return theta, model, nu

    # A hump the model cannot follow drags a fit of every point so far that the worst points of that fit
    # are not the hump's: first leave out the contiguous τ window whose removal lowers χ² most (each τ
    # must pay for itself, as one at the outlier threshold), then single points while any is an outlier.
    use = ok.copy()
    _, model_ok, nu_ok = fit(use)
    if np.min(_tail_p(y_all[ok], model_ok, nu_ok)) < OUTLIER_P:  # else no τ is beyond the model
        start, stop = _worst_window(a_all[ok], y_all[ok], nu_ok, max_len=int(ok.sum()) - 2 * p)
        use[np.flatnonzero(ok)[start:stop]] = False
    while True:
        theta, model, nu = fit(use)
        y = y_all[use]
        a = a_all[use]
        pv = _tail_p(y, model, nu)
        worst = int(np.argmin(pv))
        if pv[worst] >= OUTLIER_P or use.sum() <= 2 * p:
            break
        use[np.flatnonzero(use)[worst]] = False

    w = nu / (2.0 * model**2)
    r = (y - model) * np.sqrt(w)
    chi2 = float(r @ r)
    active = int(np.count_nonzero(theta > 0))
    dof = max(len(y) - active, 1)
    scale = max(1.0, math.sqrt(chi2 / dof))
    fisher = a.T @ (a * w[:, None])
    # Scaled to unit diagonal first: the raw matrix spans ~40 decades and is singular to working precision.
    d = np.sqrt(np.diag(fisher))
    d[d == 0] = 1.0
    cov = np.linalg.pinv(fisher / np.outer(d, d)) / np.outer(d, d) * scale**2
    estimator = cov @ (a.T * w)  # rows: each θ_j as a linear combination of the observations
    contrib = estimator**2 / w  # each observation's share of var(θ_j)
    t_used = t_all[use]

    # A bound takes the two-sided quantile too: choosing between interval and bound from the data
    # (flip-flopping) would otherwise cover a term near the threshold only 92.5 % of the time.
    z2 = stats.norm.ppf(0.5 + CONFIDENCE / 2.0)
    coeffs: dict[str, Coefficient] = {}
    for j, term in enumerate(TERMS):
        th, sd = float(theta[j]), float(math.sqrt(max(cov[j, j], 0.0)))
        rng = _tau_range(contrib[j], t_used)
        if th > SIGNIFICANCE * sd and th > 0:
            value = math.sqrt(th)
            coeffs[term] = Coefficient(term=term, kind="estimate", value=value, u=sd / (2.0 * value),
                                       lower=math.sqrt(max(th - z2 * sd, 0.0)), upper=math.sqrt(th + z2 * sd),
                                       tau_range=rng, squared=th, squared_u=sd)
        else:
            coeffs[term] = Coefficient(term=term, kind="upper bound", value=None, u=None, lower=None,
                                       upper=math.sqrt(max(th, 0.0) + z2 * sd), tau_range=rng,
                                       squared=th, squared_u=sd)
    model_all = np.sqrt(np.maximum(a_all @ theta, 0.0))
    return Ieee952Fit(coefficients=coeffs, taus=t_used.tolist(), excluded_taus=t_all[ok & ~use].tolist(),
                      model_adev=model_all.tolist(), chi2=chi2, dof=dof, scale=scale, unit=unit)


def octave_subset(taus: Sequence[float]) -> np.ndarray:
    """Indices of τ at least an octave apart, from the shortest: overlapping estimates at closer τ share
    most of their data, and a fit that took them as independent would understate its uncertainties."""
    keep: list[int] = []
    for i, t in enumerate(taus):
        if not keep or t >= OCTAVE * taus[keep[-1]]:
            keep.append(i)
    return np.asarray(keep, dtype=np.int64)


def fit_allan(res: AllanResult) -> Ieee952Fit | None:
    """The IEEE 952 fit of an Allan result at octave-spaced τ, its weights from the EDF of the model's
    noise at each τ."""
    idx = octave_subset(res.taus)
    taus = np.asarray(res.taus)[idx]
    sub = res.model_copy(update={"m": [res.m[i] for i in idx]})

    def edf_of(alphas: np.ndarray) -> np.ndarray:
        return edf_for_alphas(sub, alphas)

    fit = fit_ieee952(taus, np.asarray(res.adev)[idx], np.asarray(res.adev_edf)[idx], unit=res.unit, edf_of=edf_of)
    if fit is None:
        return None
    # the model curve at every τ of the result, for the figures
    theta = np.array([fit.coefficients[t].squared for t in TERMS])
    model = np.sqrt(np.maximum(design(np.asarray(res.taus)) @ theta, 0.0))
    return fit.model_copy(update={"model_adev": model.tolist()})

"""Overlapping and modified Allan deviation of rate or angle records with confidence intervals: the
API the analyses use. The per-τ sums are in ``analysis.allan_sums``, their numeric kernels in
``analysis.allan_kernels``, the noise identification and EDF in ``analysis.allan_edf``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Literal

import numpy as np
from pydantic import BaseModel, Field

from analysis.allan_edf import chi2_interval, edf_greenhall, identify_alphas
from analysis.allan_sums import LevelSums, Progress, adev_sums, mdev_sums, oadev_sums, rate_to_phase_with_lag1

DataType = Literal["rate", "angle"]
TauSpec = Literal["octave", "log"] | Sequence[float]

ONE_SIGMA = 0.682689492137


def tau_factors(n_samples: int, sampling_rate: float, taus: TauSpec = "octave",
                per_decade: int = 10) -> np.ndarray:
    """Averaging factors m (τ = m/fs) for a record of ``n_samples`` rate samples, τ ≤ T/4.

    ``taus``: "octave" (m = 1, 2, 4, ...), "log" (``per_decade`` per decade, rounded to distinct
    integers) or explicit τ values in seconds (rounded to the nearest m ≥ 1; longer than T/4 dropped).
    """
    m_max = n_samples // 4
    if m_max < 1:
        return np.zeros(0, dtype=np.int64)
    if isinstance(taus, str):
        if taus == "octave":
            ms = 2 ** np.arange(int(np.floor(np.log2(m_max))) + 1)
        elif taus == "log":
            k = np.arange(int(np.floor(np.log10(m_max) * per_decade)) + 1)
            ms = np.rint(10.0 ** (k / per_decade))
        else:
            raise ValueError(f"unknown τ spacing {taus!r}: use 'octave', 'log' or a list of seconds")
    else:
        ms = np.rint(np.asarray(list(taus), dtype=np.float64) * sampling_rate)
        ms = ms[ms >= 1]
    ms = np.unique(ms.astype(np.int64))
    return ms[ms <= m_max]


def _as_phase(data: np.ndarray, data_type: DataType) -> tuple[np.ndarray, LevelSums | None]:
    """Phase of the data, with the lag-1 sums when they come for free (rate input)."""
    if data_type == "rate":
        return rate_to_phase_with_lag1(data)
    if data_type == "angle":
        return np.ascontiguousarray(data, dtype=np.float64), None
    raise ValueError(f"data_type must be 'rate' or 'angle', not {data_type!r}")


class DeviationCurve(BaseModel):
    """One deviation against τ, before confidence intervals (rate units, or counts)."""

    taus: list[float]
    m: list[int]
    dev: list[float]
    n_terms: list[int]


def _curve(kind: str, data: np.ndarray, sampling_rate: float, taus: TauSpec, data_type: DataType,
           progress: Progress | None = None) -> DeviationCurve:
    x, lag1 = _as_phase(data, data_type)
    n_samples = len(x) - 1
    ms = tau_factors(n_samples, sampling_rate, taus)
    if kind == "oadev":
        sums, counts = oadev_sums(x, ms, progress=progress, lag1=lag1)
        var = sums / (2.0 * counts * ms.astype(np.float64) ** 2)
    elif kind == "mdev":
        sums, counts = mdev_sums(x, ms, progress=progress)
        var = sums / (2.0 * counts * ms.astype(np.float64) ** 4)
    else:
        sums, counts = adev_sums(x, ms)
        var = sums / (2.0 * counts * ms.astype(np.float64) ** 2)
    # Rate input: x is in rate·samples, so σ = √var directly; angle input: divide by τ0.
    unit = 1.0 if data_type == "rate" else float(sampling_rate)
    return DeviationCurve(taus=(ms / sampling_rate).tolist(), m=ms.tolist(),
                          dev=(np.sqrt(var) * unit).tolist(), n_terms=counts.tolist())


def oadev(data: np.ndarray, sampling_rate: float, taus: TauSpec = "octave", data_type: DataType = "rate",
          progress: Progress | None = None) -> DeviationCurve:
    """Overlapping Allan deviation of one contiguous record."""
    return _curve("oadev", data, sampling_rate, taus, data_type, progress)


def mdev(data: np.ndarray, sampling_rate: float, taus: TauSpec = "octave", data_type: DataType = "rate",
         progress: Progress | None = None) -> DeviationCurve:
    """Modified Allan deviation of one contiguous record."""
    return _curve("mdev", data, sampling_rate, taus, data_type, progress)


def adev(data: np.ndarray, sampling_rate: float, taus: TauSpec = "octave",
         data_type: DataType = "rate") -> DeviationCurve:
    """Non-overlapping Allan deviation of one contiguous record (for reference; OADEV is preferred)."""
    return _curve("adev", data, sampling_rate, taus, data_type)


class AllanResult(BaseModel):
    """Overlapping and modified Allan deviation with χ² confidence intervals.

    Values are in the unit of the input rate (counts unless the caller divided by a scale factor, see
    ``unit``). ``alpha`` is the noise exponent used for each EDF, identified per τ as Stable32 does
    (lag-1 autocorrelation with ≥ 30 τ-averages, B1 ratio and R(n) below; ``alpha_method``).
    """

    taus: list[float]
    m: list[int]
    adev: list[float]
    adev_lo: list[float]
    adev_hi: list[float]
    adev_edf: list[float]
    mdev: list[float]
    mdev_lo: list[float]
    mdev_hi: list[float]
    mdev_edf: list[float]
    alpha: list[int]
    alpha_method: list[Literal["lag1", "b1", "carried"]] = Field(
        default_factory=list, description="how α was identified per τ: lag-1 ACF, B1 + R(n), or carried over")
    n_terms: list[int]
    ci: float = ONE_SIGMA
    sampling_rate: float
    n_samples: int = Field(description="samples used, all pieces together")
    n_pieces: int = 1
    piece_samples: list[int] = Field(default_factory=list, description="samples of each piece, in order")
    data_type: DataType = "rate"
    unit: str = "counts"

    @property
    def adev_ci(self) -> list[tuple[float, float]]:
        """(low, high) confidence bounds of the OADEV, per τ."""
        return list(zip(self.adev_lo, self.adev_hi, strict=True))


def allan_deviation(data: np.ndarray | Sequence[np.ndarray], sampling_rate: float, *,
                    taus: TauSpec = "octave", data_type: DataType = "rate", scale: float = 1.0,
                    unit: str = "counts", ci: float = ONE_SIGMA, exact_edf: bool = False,
                    progress: Progress | None = None) -> AllanResult:
    """OADEV and MDEV with EDF-based confidence intervals of one record or of several pieces.

    Several pieces (a record split by gaps, or several segments) are pooled: every piece contributes
    its own differences (none spans a gap), and a τ uses the pieces at least 4τ long. τ is limited to a
    quarter of the longest piece. ``scale`` divides the result (counts per unit → unit).
    ``exact_edf`` sums Greenhall's EDF term by term instead of his tables above 100 terms (see
    ``analysis.allan_edf.edf_greenhall``; the default matches Stable32).
    """
    pieces = [data] if isinstance(data, np.ndarray) else list(data)
    lengths = [len(p) for p in pieces]
    if not pieces or max(lengths) < 4:
        raise ValueError("too few samples for an Allan deviation (need at least 4)")
    ms = tau_factors(max(lengths), sampling_rate, taus)
    if len(ms) == 0:
        raise ValueError("no τ left: every requested τ is longer than a quarter of the record")
    k = len(ms)
    a_sum, a_cnt, a_edf = np.zeros(k), np.zeros(k), np.zeros(k)
    m_sum, m_cnt, m_edf = np.zeros(k), np.zeros(k), np.zeros(k)
    alpha_w = np.zeros(k)
    alpha_method = ["carried"] * k
    longest = np.zeros(k, dtype=np.int64)
    total = float(sum(lengths))
    done = 0.0
    for piece in pieces:
        n_y = len(piece)
        use = ms <= n_y // 4
        if not np.any(use):
            done += n_y
            continue
        mp = ms[use]
        x, lag1 = _as_phase(piece, data_type)

        def sub_progress(f: float, base: float = done, n: int = n_y) -> None:
            if progress is not None:
                progress((base + f * n) / total)

        # MDEV costs about four times the OADEV per τ: weight the progress accordingly.
        def oadev_progress(f: float, p: Callable[[float], None] = sub_progress) -> None:
            p(0.2 * f)

        def mdev_progress(f: float, p: Callable[[float], None] = sub_progress) -> None:
            p(0.2 + 0.8 * f)

        sa, ca = oadev_sums(x, mp, progress=oadev_progress, lag1=lag1)
        a_sum[use] += sa
        a_cnt[use] += ca
        sm, cm = mdev_sums(x, mp, progress=mdev_progress)
        m_sum[use] += sm
        m_cnt[use] += cm
        mpf = mp.astype(np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):  # constant data: no ratio, α is carried
            mod_ratio = (sm / (cm * mpf**4)) / (sa / (ca * mpf**2))  # this piece's MVAR/AVAR, for R(n)
        alphas, methods = identify_alphas(x, mp, mod_ratio)
        n_x = len(x)
        # Independent pieces: degrees of freedom add; α is weighted by each piece's share.
        a_edf[use] += [edf_greenhall(int(a), int(m), n_x, modified=False, exact=exact_edf)
                       for a, m in zip(alphas, mp, strict=True)]
        m_edf[use] += [edf_greenhall(int(a), int(m), n_x, modified=True, exact=exact_edf)
                       for a, m in zip(alphas, mp, strict=True)]
        alpha_w[use] += alphas * n_y
        for i, method in zip(np.flatnonzero(use), methods, strict=True):
            if n_y > longest[i]:  # the method of the longest piece that has this τ
                longest[i], alpha_method[i] = n_y, method
        del x
        done += n_y
    mf = ms.astype(np.float64)
    unit_factor = (1.0 if data_type == "rate" else float(sampling_rate)) / scale
    a_dev = np.sqrt(a_sum / (2.0 * a_cnt * mf**2)) * unit_factor
    m_dev = np.sqrt(m_sum / (2.0 * m_cnt * mf**4)) * unit_factor
    a_lo, a_hi = chi2_interval(a_dev, a_edf, ci)
    m_lo, m_hi = chi2_interval(m_dev, m_edf, ci)
    weight = np.array([sum(n for n in lengths if n // 4 >= m) for m in ms], dtype=np.float64)
    alpha = np.rint(alpha_w / weight).astype(int)
    if progress is not None:
        progress(1.0)
    return AllanResult(
        taus=(mf / sampling_rate).tolist(), m=ms.tolist(),
        adev=a_dev.tolist(), adev_lo=a_lo.tolist(), adev_hi=a_hi.tolist(), adev_edf=a_edf.tolist(),
        mdev=m_dev.tolist(), mdev_lo=m_lo.tolist(), mdev_hi=m_hi.tolist(), mdev_edf=m_edf.tolist(),
        alpha=alpha.tolist(), alpha_method=alpha_method, n_terms=a_cnt.astype(int).tolist(), ci=ci, sampling_rate=sampling_rate,
        n_samples=int(total), n_pieces=len(pieces), piece_samples=lengths, data_type=data_type, unit=unit,
    )


def edf_for_alphas(res: AllanResult, alphas: Sequence[int] | np.ndarray, *, modified: bool = False) -> np.ndarray:
    """The EDF of each τ of ``res`` had its noise exponent been ``alphas`` (one per τ), summed over the
    pieces as ``allan_deviation`` sums them: for a fit whose model says which noise dominates where,
    where the identification from a handful of τ-averages cannot."""
    lengths = res.piece_samples or [res.n_samples]
    extra = 1 if res.data_type == "rate" else 0  # rate samples integrate to one more phase point
    out = np.zeros(len(res.m))
    for i, (m, a) in enumerate(zip(res.m, alphas, strict=True)):
        out[i] = sum(edf_greenhall(int(a), int(m), n + extra, modified=modified)
                     for n in lengths if int(m) <= n // 4)
    return out

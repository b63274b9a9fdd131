"""Allan deviation: NIST SP1065 reference values, agreement with allantools, τ lists, EDF and CIs."""

from __future__ import annotations

import math

import allantools
import allantools.ci as at_ci
import numpy as np
import pytest

from analysis import allan, allan_sums
from analysis.allan_edf import (
    b1_expected,
    b1_ratio,
    chi2_interval,
    edf_greenhall,
    identify_alphas,
    lag1_alpha,
)


def nbs14_1000() -> np.ndarray:
    """NIST SP1065 1000-point test set: n0 = 1234567890, n_{i+1} = 16807·n_i mod 2^31−1, y = n/(2^31−1)."""
    n = [1234567890]
    for _ in range(999):
        n.append(16807 * n[-1] % 2147483647)
    assert n[1:4] == [395529916, 1209410747, 633705974]
    return np.array(n, dtype=np.float64) / 2147483647


SP1065 = {
    "adev": [2.922319e-01, 9.965736e-02, 3.897804e-02],
    "oadev": [2.922319e-01, 9.159953e-02, 3.241343e-02],
    "mdev": [2.922319e-01, 6.172376e-02, 2.170921e-02],
}


@pytest.mark.parametrize("stat", ["adev", "oadev", "mdev"])
def test_nbs14_reference_values_to_seven_digits(stat):
    curve = getattr(allan, stat)(nbs14_1000(), 1.0, taus=[1, 10, 100])
    assert curve.taus == [1.0, 10.0, 100.0]
    got = [float(f"{v:.6e}") for v in curve.dev]
    assert got == SP1065[stat]


def test_nbs14_from_phase_input_matches_frequency_input():
    y = nbs14_1000()
    x = np.concatenate([[0.0], np.cumsum(y - y.mean())])
    for stat in ("oadev", "mdev"):
        a = getattr(allan, stat)(y, 1.0, taus=[1, 10, 100], data_type="rate").dev
        b = getattr(allan, stat)(x, 1.0, taus=[1, 10, 100], data_type="angle").dev
        np.testing.assert_allclose(a, b, rtol=1e-12)


@pytest.mark.parametrize("stat", ["oadev", "mdev"])
def test_matches_allantools_on_drifting_noise(stat):
    rng = np.random.default_rng(7)
    y = rng.standard_normal(60_000) + 1e-2 * np.cumsum(rng.standard_normal(60_000)) + 500.0
    ours = getattr(allan, stat)(y, 100.0, taus="log")
    ref = getattr(allantools, stat)(y, rate=100.0, data_type="freq", taus=np.array(ours.taus))
    np.testing.assert_allclose(ours.dev, ref[1], rtol=1e-9)
    assert ours.n_terms == list(ref[3])


def test_cancellation_fallback_keeps_strong_drift_exact():
    # A huge rate ramp makes d ≫ v: the three-term sum must hand over to the direct one.
    rng = np.random.default_rng(3)
    y = rng.standard_normal(40_000) + np.linspace(0, 1e4, 40_000)
    ours = allan.oadev(y, 10.0, taus="octave")
    ref = allantools.oadev(y, rate=10.0, data_type="freq", taus=np.array(ours.taus))
    np.testing.assert_allclose(ours.dev, ref[1], rtol=1e-9)


def test_tau_lists():
    n, fs = 100_000, 100.0
    octave = allan.tau_factors(n, fs, "octave")
    assert list(octave[:4]) == [1, 2, 4, 8] and octave[-1] == 16384 and octave[-1] <= n // 4
    log = allan.tau_factors(n, fs, "log")
    assert len(log) > len(octave) and np.all(np.diff(log) > 0) and log[-1] <= n // 4
    explicit = allan.tau_factors(n, fs, [0.01, 1, 10, 100, 1000])  # 1000 s > T/4 = 250 s
    assert list(explicit) == [1, 100, 1000, 10000]
    with pytest.raises(ValueError):
        allan.tau_factors(n, fs, "weekly")


def test_tau_max_is_a_quarter_of_the_record():
    y = np.random.default_rng(1).standard_normal(4000)
    res = allan.allan_deviation(y, 100.0, taus="log")
    assert max(res.taus) <= 4000 / 100.0 / 4


def test_edf_matches_greenhall_oracle_where_exact():
    for alpha in (2, 1, 0, -1, -2):
        for m in (1, 3, 16, 33):
            for modified in (False, True):
                ref = at_ci.edf_greenhall(alpha=alpha, d=2, m=m, N=5001, overlapping=True, modified=modified)
                assert edf_greenhall(alpha, m, 5001, modified=modified) == pytest.approx(ref, rel=1e-10)


def test_edf_above_100_terms_is_greenhalls_tabulated_form_and_exact_sum_is_close():
    # Default: the paper's algorithm as published (tables above J = 100 terms), as allantools runs it.
    for modified in (False, True):
        for alpha in (2, 1, 0, -1, -2):
            for m, n in ((64, 1001), (2000, 100_001), (100, 2000), (450, 2000)):  # r = M/S ≥ 3, r < 3
                ref = at_ci.edf_greenhall(alpha=alpha, d=2, m=m, N=n, overlapping=True, modified=modified)
                ours = edf_greenhall(alpha, m, n, modified=modified)
                assert ours == pytest.approx(ref, rel=1e-9), (alpha, m, n, modified)
                exact = edf_greenhall(alpha, m, n, modified=modified, exact=True)
                assert exact == pytest.approx(ours, rel=0.03)


def test_exact_edf_differs_from_tabulated_where_the_table_assumes_infinite_filter_factor():
    # PHASE.DAT's OADEV at m = 64 (white FM): the table's F = ∞ form versus the sum at F = m.
    tab = edf_greenhall(0, 64, 1001, modified=False)
    exact = edf_greenhall(0, 64, 1001, modified=False, exact=True)
    assert 0.005 < tab / exact - 1 < 0.03
    lo_t, hi_t = chi2_interval(np.array([1.0]), np.array([tab]), 0.683)
    lo_e, hi_e = chi2_interval(np.array([1.0]), np.array([exact]), 0.683)
    assert abs(hi_t[0] / hi_e[0] - 1) < 2e-3 and abs(lo_t[0] / lo_e[0] - 1) < 2e-3


def test_b1_expected_values():
    for n in (4, 9, 29):
        assert b1_expected(n, -1) == pytest.approx(1.0)  # white FM: N-sample = 2-sample variance
        assert b1_expected(n, -2) == pytest.approx((n + 1) / (1.5 * n))
        assert b1_expected(n, 1) == pytest.approx(n / 2)
        assert b1_expected(n, 1e-9) == pytest.approx(b1_expected(n, 0), rel=1e-6)  # μ = 0 is the limit


def _power_law(kind: str, n: int, rng: np.random.Generator) -> np.ndarray:
    """Rate samples of one power-law noise; flicker by shaping white noise's spectrum with 1/√f."""
    w = rng.standard_normal(n + 1)
    if kind.startswith("flicker"):
        spec = np.fft.rfft(w)
        f = np.fft.rfftfreq(n + 1)
        spec[1:] /= np.sqrt(f[1:])
        spec[0] = 0.0
        w = np.fft.irfft(spec, n + 1)
    return {"white_pm": np.diff(w), "flicker_pm": np.diff(w), "white_fm": w[:n], "rw_fm": np.cumsum(w[:n])}[kind]


@pytest.mark.parametrize(("kind", "accepted"), [("white_pm", {2}), ("flicker_pm", {1}), ("white_fm", {0}),
                                                ("rw_fm", {-1, -2})])
def test_b1_rn_identifies_few_averages(kind, accepted):
    # 20 τ-averages (m = 500): the lag-1 method is out, B1 and R(n) decide, right in ≥ 80 % of records.
    # With the drift removed first (as Stable32), random-walk FM mostly reads as flicker FM here.
    m, hits = 500, 0
    for seed in range(20):
        x = allan_sums.rate_to_phase(_power_law(kind, 10_000, np.random.default_rng(seed)))
        assert lag1_alpha(x, m) is None
        alphas, methods = identify_alphas(x, np.array([m]))
        assert methods == ["b1"]
        hits += int(alphas[0]) in accepted
    assert hits >= 16


def test_b1_ignores_a_frequency_drift():
    rng = np.random.default_rng(34)
    y = rng.standard_normal(10_000) + np.linspace(0.0, 3.0, 10_000)  # white FM plus a ramp
    assert b1_ratio(allan_sums.rate_to_phase(y), 500) == pytest.approx(1.0, abs=0.5)


def test_lag1_noise_identification():
    rng = np.random.default_rng(11)
    white = rng.standard_normal(50_000)
    x_white = allan_sums.rate_to_phase(white)
    assert lag1_alpha(x_white, 1) == 0
    x_walk = allan_sums.rate_to_phase(np.cumsum(white))
    assert lag1_alpha(x_walk, 4) == -2
    x_violet = allan_sums.rate_to_phase(np.diff(white))  # rate = derivative of white angle noise
    assert lag1_alpha(x_violet, 1) == 2


def test_confidence_intervals_bracket_and_shrink():
    rng = np.random.default_rng(5)
    short = allan.allan_deviation(rng.standard_normal(20_000), 100.0, taus=[0.1, 1.0, 10.0])
    long = allan.allan_deviation(rng.standard_normal(200_000), 100.0, taus=[0.1, 1.0, 10.0])
    for res in (short, long):
        for lo, dev, hi in zip(res.adev_lo, res.adev, res.adev_hi, strict=True):
            assert lo < dev < hi
        for lo, dev, hi in zip(res.mdev_lo, res.mdev, res.mdev_hi, strict=True):
            assert lo < dev < hi
    width_short = np.array(short.adev_hi) / np.array(short.adev_lo)
    width_long = np.array(long.adev_hi) / np.array(long.adev_lo)
    assert np.all(width_long < width_short)
    assert long.alpha == [0, 0, 0]


def test_chi2_interval_one_sigma():
    lo, hi = chi2_interval(np.array([1.0]), np.array([100.0]), 0.683)
    # σ̂/σ ≈ 1 ± 1/√(2·edf) for large edf
    assert lo[0] == pytest.approx(1 - 1 / np.sqrt(200), abs=0.01)
    assert hi[0] == pytest.approx(1 + 1 / np.sqrt(200), abs=0.01)


def test_pieces_are_pooled_without_bridging_gaps():
    rng = np.random.default_rng(2)
    a, b = rng.standard_normal(30_000), rng.standard_normal(30_000) + 1e3  # offset jump across the gap
    pooled = allan.allan_deviation([a, b], 100.0, taus=[0.01, 1.0])
    joined = allan.allan_deviation(np.concatenate([a, b]), 100.0, taus=[0.01, 1.0])
    assert pooled.n_pieces == 2
    assert pooled.adev[1] == pytest.approx(1.0 / np.sqrt(100), rel=0.1)  # white: σ(τ)=σ/√(τ fs)
    assert joined.adev[1] > 3 * pooled.adev[1]  # the jump would dominate if the gap were bridged


def test_scale_and_white_noise_level():
    # white rate noise of density N (unit·√s) at fs: σ_sample = N·√fs, ADEV(1 s) = N
    fs, density, scale = 100.0, 0.6, 2.0e5
    y = np.random.default_rng(9).standard_normal(400_000) * density * np.sqrt(fs) * scale
    res = allan.allan_deviation(y, fs, taus=[1.0], scale=scale, unit="deg/h")
    assert res.adev[0] == pytest.approx(density, rel=0.03)
    assert res.unit == "deg/h"


def test_too_short_is_refused():
    with pytest.raises(ValueError):
        allan.allan_deviation(np.ones(3), 100.0)


@pytest.mark.parametrize("taus", ["octave", "log"])
@pytest.mark.parametrize("chunk", [allan_sums.CHUNK, 1 << 12])
def test_oadev_sums_match_extended_precision_reference_under_strong_drift(taus, chunk):
    # Strong rate random walk: d_m ≫ v_m, so the three-term sums lose digits (ρ up to ~7000 here, some
    # τ above CANCELLATION_LIMIT → exact path, many between 300 and the limit → fast path).
    # chunk = 4096 sends every lag ≥ 4096 through the grouped long-lag pass (log τ: non-octave groups).
    rng = np.random.default_rng(12)
    n = 1 << 18
    y = rng.standard_normal(n) + 0.05 * np.cumsum(rng.standard_normal(n)) + 300.0
    x = allan_sums.rate_to_phase(y)
    ms = allan.tau_factors(n, 1.0, taus)
    xl = x.astype(np.longdouble)  # second differences in extended precision, squares summed by fsum
    ref = []
    for m in ms:
        v = xl[2 * m :] - 2 * xl[m:-m] + xl[: -2 * m]
        ref.append(math.fsum((v * v).astype(np.float64)))
    sums, counts = allan_sums.oadev_sums(x, ms, chunk=chunk)
    np.testing.assert_allclose(sums, ref, rtol=1e-10, atol=0)
    assert list(counts) == [n + 1 - 2 * int(m) for m in ms]

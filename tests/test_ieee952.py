"""The IEEE 952 fit on synthetic recordings of known angle random walk N and bias instability B.

The recordings are white rate noise N = 4e-6 rad/s·√s plus flicker rate noise of B = 2e-7 rad/s (the
ADEV floor 0.664·B = 1.33e-7 rad/s meets the white noise at τ = (N/0.664B)² ≈ 900 s), made by
tests/noise_synth.py, independent of the simulator. One 12 h recording determines B to about ±12 %
(standard deviation over 80 seeds at 10 Hz: 11.9 %, mean 0.994 B, 94 % of the 95 % intervals cover it),
so "within 10 %" is a property of a recording, not of every one: the coverage test below checks the
intervals over many.
"""

from __future__ import annotations

import numpy as np
import pytest

from analysis import allan
from analysis.ieee952 import fit_allan, fit_ieee952
from analysis.noise_types import identify_noise
from tests import noise_synth as ns

FS = 100.0
N_TRUE = 4e-6  # rad/s·√s
B_TRUE = 2e-7  # rad/s


def recording(hours: float, seed: int, fs: float = FS) -> allan.AllanResult:
    n = int(hours * 3600 * fs)
    rng = np.random.default_rng(seed)
    y = ns.white_rate(n, fs, N_TRUE, rng) + ns.flicker_rate(n, fs, B_TRUE, rng)
    return allan.allan_deviation(y, fs, unit="rad/s")


def covers(c, truth: float) -> bool:
    if c.kind == "estimate":
        return c.lower <= truth <= c.upper
    return truth <= c.upper


def test_twelve_hours_give_n_within_3_and_b_within_10_percent_inside_their_intervals():
    res = recording(12, seed=1)
    nt = identify_noise(res, "rotation_rate")
    fit = nt.fit
    n, b = fit.get("N"), fit.get("B")
    assert n.kind == "estimate" and abs(n.value / N_TRUE - 1) < 0.03 and covers(n, N_TRUE)
    assert b.kind == "estimate" and abs(b.value / B_TRUE - 1) < 0.10 and covers(b, B_TRUE)
    assert b.lower < b.value < b.upper and b.u > 0
    # where the flicker floor is seen: from well below the crossing (≈ 900 s) to T/4
    assert b.tau_range[0] < 900 < b.tau_range[1] <= 43200 / 4
    # the paper's read-off at the minimum stays available beside it (and is where white noise still adds)
    assert nt.bias_instability is None or nt.bias_instability > b.value
    # the other terms are not in this noise: bounds, never silently absent
    for term in ("Q", "K", "R"):
        assert fit.get(term).kind == "upper bound" and fit.get(term).upper > 0


def test_six_hours_give_b_or_a_bound_that_covers_it():
    res = recording(6, seed=2)
    fit = identify_noise(res, "rotation_rate").fit
    n, b = fit.get("N"), fit.get("B")
    assert abs(n.value / N_TRUE - 1) < 0.03 and covers(n, N_TRUE)
    assert covers(b, B_TRUE)
    assert b.tau_range[1] <= 21600 / 4


def test_a_recording_too_short_for_b_gives_an_upper_bound_that_holds():
    # 20 min: τ ≤ 300 s, where the floor is a seventh of the white noise's variance
    res = recording(1 / 3, seed=3)
    b = identify_noise(res, "rotation_rate").fit.get("B")
    assert b.kind == "upper bound" and b.value is None and b.u is None
    assert B_TRUE <= b.upper < 20 * B_TRUE  # it holds, and still says something
    assert b.tau_range[1] <= 1200 / 4


def test_the_intervals_cover_the_truth_over_independent_recordings():
    """16 seeds of 12 h at 10 Hz (the long τ that decide B are the same as at 100 Hz): the 95 %
    intervals of N and B (or B's bound) must cover the truth about 95 % of the time, and the estimates
    must scatter about the truth as their stated u says (not far less: an inflated u covers too)."""
    b_cover = n_cover = 0
    z = []
    for seed in range(100, 116):
        fit = fit_allan(recording(12, seed, fs=10.0))
        n, b = fit.get("N"), fit.get("B")
        n_cover += covers(n, N_TRUE)
        b_cover += covers(b, B_TRUE)
        if b.kind == "estimate":
            z.append((b.value - B_TRUE) / b.u)
    assert n_cover >= 14 and b_cover >= 14  # P(≤ 13 of 16) = 4 % at a true 95 %
    assert len(z) >= 12
    assert 0.3 < float(np.median(np.abs(z))) < 1.2  # 0.67 for honest normal errors


def test_weights_follow_the_model_not_the_observations():
    """Weighting each σ̂² by its own value gives low points more weight and biases a fit low; with the
    model's σ² the fit of pure white noise is unbiased over seeds."""
    ratios = []
    for seed in range(8):
        rng = np.random.default_rng(seed)
        res = allan.allan_deviation(ns.white_rate(1 << 17, FS, N_TRUE, rng), FS, unit="rad/s")
        fit = fit_ieee952(res.taus, res.adev, res.adev_edf)
        ratios.append(fit.get("N").value / N_TRUE)
    assert abs(float(np.mean(ratios)) - 1.0) < 0.005


def test_a_hump_the_model_cannot_reach_is_left_out_and_listed():
    """The FOGs' 0.95 Hz ramp-peak comb makes a hump at 0.1-10 s that no IEEE 952 term has: those τ
    are left out (and listed), and N comes from the rest."""
    rng = np.random.default_rng(7)
    n = int(3 * 3600 * FS)
    t = np.arange(n) / FS
    y = ns.white_rate(n, FS, N_TRUE, rng) + 1e-5 * np.sin(2 * np.pi * 0.95 * t)
    fit = fit_allan(allan.allan_deviation(y, FS, unit="rad/s"))
    # a sine's ADEV peaks at τ ≈ 0.37/f = 0.39 s
    assert 0.32 in fit.excluded_taus and all(0.05 < tau < 10 for tau in fit.excluded_taus)
    assert fit.get("N").value == pytest.approx(N_TRUE, rel=0.03)


def test_too_few_taus_give_no_fit():
    rng = np.random.default_rng(1)
    res = allan.allan_deviation(ns.white_rate(4000, FS, N_TRUE, rng), FS, taus=[0.01, 0.1, 1.0], unit="rad/s")
    assert fit_allan(res) is None
    assert identify_noise(res, "rotation_rate").fit is None

"""Noise-type identification and IEEE 952 coefficients on simulated gyro noise of known levels."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis import allan, noise_types
from tests import noise_synth as ns

FS = 100.0
N_ARW = 2.909e-6  # rad/s·√s = 0.01 deg/√h


def white_rate(n: int, density: float, rng: np.random.Generator) -> np.ndarray:
    """White rate noise of one-sided density: σ_sample = N·√fs gives ADEV(1 s) = N."""
    return rng.standard_normal(n) * density * math.sqrt(FS)


def flicker(n: int, rng: np.random.Generator) -> np.ndarray:
    """Unit-variance 1/f (pink) noise by shaping the spectrum of white noise with 1/√f."""
    f = np.fft.rfftfreq(n, 1.0 / FS)
    spec = np.fft.rfft(rng.standard_normal(n))
    spec[1:] /= np.sqrt(f[1:] / f[1])
    spec[0] = 0.0
    z = np.fft.irfft(spec, n)
    return z / z.std()


def analyse(y: np.ndarray, taus: str = "log") -> noise_types.NoiseTypes:
    res = allan.allan_deviation(y, FS, taus=taus, unit="rad/s")
    return noise_types.identify_noise(res, "rotation_rate")


def test_white_rate_noise_gives_arw_within_3_percent():
    rng = np.random.default_rng(21)
    nt = analyse(white_rate(1 << 19, N_ARW, rng))
    assert [s.noise_type for s in nt.sections] == ["angle random walk"]
    assert nt.arw == pytest.approx(N_ARW, rel=0.03)
    assert nt.bias_instability is None and nt.rrw is None
    arw_line = next(ln for ln in nt.human_lines() if ln.strip().startswith("angle random walk N:"))
    assert "0.01 deg/√h" in arw_line or "0.00999" in arw_line


def test_flicker_gives_flat_section_named_bias_instability():
    rng = np.random.default_rng(22)
    n = 1 << 19
    y = white_rate(n, N_ARW, rng) + 2.0 * N_ARW * flicker(n, rng)
    nt = analyse(y, "octave")
    names = [s.noise_type for s in nt.sections]
    assert names[0] == "angle random walk" and "bias instability" in names
    flat = next(s for s in nt.sections if s.noise_type == "bias instability")
    assert flat.rounded_slope == 0.0 and flat.psd_slope == -1
    assert nt.arw == pytest.approx(N_ARW, rel=0.03)
    assert nt.bias_instability == pytest.approx(nt.bias_instability_sigma_min / 0.664282, rel=1e-6)
    assert flat.tau_min <= nt.bias_instability_tau <= flat.tau_max
    assert any(line.strip().startswith("bias instability") and "deg/h" in line for line in nt.human_lines())


def test_rate_random_walk_section_and_coefficient():
    rng = np.random.default_rng(23)
    n = 1 << 18
    k = 3e-4  # rad/s/√s
    y = white_rate(n, 1e-3, rng) + np.cumsum(rng.standard_normal(n)) * k / math.sqrt(FS)
    nt = analyse(y)
    assert [s.noise_type for s in nt.sections][-1] == "rate random walk"
    assert nt.rrw == pytest.approx(k, rel=0.5)  # few degrees of freedom at τ ~ T/4
    assert nt.arw == pytest.approx(1e-3, rel=0.03)


def test_white_angle_noise_separated_by_modified_adev():
    rng = np.random.default_rng(24)
    n = 1 << 18
    theta = rng.standard_normal(n + 1) * 2e-4  # white angle noise, rad
    y = white_rate(n, 1e-3, rng) + np.diff(theta) * FS
    nt = analyse(y)
    first = nt.sections[0]
    assert first.rounded_slope == -1.0
    assert first.mdev_slope is not None and first.mdev_slope < -1.25
    assert first.noise_type == "white angle noise (quantization)" and first.psd_slope == 2
    assert nt.quantization is not None


def test_accelerometer_names_and_human_units():
    rng = np.random.default_rng(25)
    res = allan.allan_deviation(white_rate(1 << 17, 1e-4, rng), FS, unit="m/s^2")
    nt = noise_types.identify_noise(res, "acceleration")
    assert nt.sections[0].noise_type == "velocity random walk"
    assert any("velocity random walk N:" in ln and "m/s/√h" in ln for ln in nt.human_lines())


def test_counts_without_scale_are_reported_in_counts():
    rng = np.random.default_rng(26)
    res = allan.allan_deviation(white_rate(1 << 16, 5.0, rng), FS)
    nt = noise_types.identify_noise(res)
    assert nt.unit == "counts" and any("random walk N:" in ln and "counts·√s" in ln for ln in nt.human_lines())


def test_a_hump_from_a_periodic_artefact_is_no_bias_instability_floor():
    """White noise plus a 0.95 Hz ramp-peak-like tone: the ADEV flattens near 0.3 s, then falls again.
    That stretch is not where the curve bottoms out, so no bias instability is read there (it was,
    at about 0.75 deg/h for an IMU50 whose floor is far below, failing its certificate)."""
    rng = np.random.default_rng(5)
    n = 1 << 18
    t = np.arange(n) / FS
    tone = 2e-6 * (np.sin(2 * np.pi * 0.95 * t) + 0.35 * np.sin(2 * np.pi * 1.9 * t + 1.0))
    nt = analyse(white_rate(n, 1e-7, rng) + tone)
    assert any(s.rounded_slope == 0.0 for s in nt.sections)  # the hump is there and looks flat
    assert nt.bias_instability is None



# The noise-type table against IEEE Std 952 / IEEE Std 1139: each power-law noise alone, generated here
# (tests/noise_synth.py), must come out as one section whose ADEV and MDEV slopes and α are the
# standards'. The paper's Table 1 gives quantization the modified slope −1 (it is white angle noise:
# −3/2) and rate ramp α = −2 (rate random walk's; rate ramp is −3).
TABLE_CASES = [
    # (generator, level, name, α, ADEV slope, MDEV slope)
    (ns.white_angle, 2e-4, "white angle noise (quantization)", 2, -1.0, -1.5),
    (ns.flicker_angle, 2e-4, "flicker angle noise", 1, -1.0, -1.0),
    (ns.white_rate, 1e-3, "angle random walk", 0, -0.5, -0.5),
    (ns.flicker_rate, 1e-3, "bias instability", -1, 0.0, 0.0),
    (ns.rate_random_walk, 1e-3, "rate random walk", -2, 0.5, 0.5),
    (ns.random_run, 1e-3, "rate ramp", -3, 1.0, 1.0),
]


@pytest.mark.parametrize(("make", "level", "name", "alpha", "adev_slope", "mdev_slope"), TABLE_CASES,
                         ids=[c[2] for c in TABLE_CASES])
def test_each_noise_type_is_identified_from_its_adev_and_mdev_slopes(make, level, name, alpha, adev_slope,
                                                                    mdev_slope):
    rng = np.random.default_rng(31 + [c[2] for c in TABLE_CASES].index(name))
    n = 1 << 18
    y = make(n, FS, level, rng)
    # τ from 0.2 s: below that, flicker angle noise's log term (ADEV² ∝ (1.04 + 3 ln 2πf_hτ)/τ²) still
    # bends its slope towards −½
    taus = np.geomspace(0.2, n / FS / 4, 25)
    res = allan.allan_deviation(y, FS, taus=list(taus), unit="rad/s")
    nt = noise_types.identify_noise(res, "rotation_rate")
    assert len(nt.sections) == 1, [(s.noise_type, s.tau_min, s.tau_max) for s in nt.sections]
    (sec,) = nt.sections
    assert sec.rounded_slope == adev_slope and sec.rounded_mdev_slope == mdev_slope
    assert sec.noise_type == name and sec.psd_slope == alpha
    row = next(r for r in noise_types.NOISE_TABLE if r.names[0] == name)
    assert (row.alpha, row.adev_slope, row.mdev_slope) == (alpha, adev_slope, mdev_slope)


def test_without_a_modified_slope_a_minus_one_section_names_both_angle_noises():
    assert noise_types.classify(-1.0, None, "rotation_rate") == (
        "white angle noise (quantization) or flicker angle noise", None)
    assert noise_types.classify(-1.02, -1.45, "acceleration")[0] == "white velocity noise (quantization)"
    assert noise_types.classify(0.98, 1.0, "acceleration") == ("acceleration ramp", -3)

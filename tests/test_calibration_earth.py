"""Earth-rotation and gravity scale factors on synthetic quiet recordings made in the tests.

FOG noise 0.6 deg/h·√s gives a 60 s section mean a scatter of ≈ 0.7 % of Ω·sin φ, so 40 sections
give a standard error of ≈ 0.1 %; the tests require the truth within 4 standard errors.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis.calibration_earth import (
    EARTH_RATE,
    BiasLimits,
    common_spans,
    earth_rotation_scale_factors,
    gravity_scale_factor,
    section_points,
)
from analysis.io import AnalysisInputError, Piece

try:
    from tests import calib_synth as cs
except ImportError:  # tests/ on sys.path instead of the repository root
    import calib_synth as cs  # type: ignore[no-redef]

LAT = 48.1623  # Fürstenfeldbruck
SFS = {"HJX": 200_689.0, "HJY": 201_082.0, "HJZ": 200_499.0}  # paper Table 2, sensor 0083


def _rates(lat=LAT, heading_deg=30.0):
    phi, psi = math.radians(lat), math.radians(heading_deg)
    h = EARTH_RATE * math.cos(phi)
    return {"HJX": h * math.cos(psi), "HJY": -h * math.sin(psi), "HJZ": EARTH_RATE * math.sin(phi)}


def _pieces(data, fs, parts=None):
    out = {}
    for ch, d in data.items():
        ps = parts(d) if parts else [(0.0, d)]
        out[ch] = [Piece(channel=ch, start=cs.T0 + off, sampling_rate=fs, data=np.asarray(x, float)) for off, x in ps]
    return out


def _within(value, truth, std, n, rel):
    se = std / math.sqrt(n)
    assert abs(value - truth) < 4 * se, f"{value:.0f} vs {truth:.0f}: more than 4 standard errors ({se:.0f})"
    assert abs(value / truth - 1) < rel


def _truth_horizontal(rates):
    return math.hypot(SFS["HJX"] * rates["HJX"], SFS["HJY"] * rates["HJY"]) / math.hypot(rates["HJX"], rates["HJY"])


def _truth_total(rates):
    return math.sqrt(sum((SFS[c] * rates[c]) ** 2 for c in SFS)) / EARTH_RATE


@pytest.mark.parametrize("fs", [100.0, 200.0])
def test_vertical_horizontal_total(fs):
    rates = _rates()
    p = _pieces(cs.earth_counts(fs, 2410.0, rates, SFS, seed=31), fs)
    r = earth_rotation_scale_factors(p["HJX"], p["HJY"], p["HJZ"], LAT)
    assert r.section_points == section_points(60.0, fs) == int(60 * fs) + 1  # 6001 points at 100 Hz
    assert r.n_sections == int(2410 * fs) // r.section_points == 40
    _within(r.vertical.scale_factor, SFS["HJZ"], r.vertical.std, 40, 0.005)
    _within(r.horizontal.scale_factor, _truth_horizontal(rates), r.horizontal.std, 40, 0.005)
    _within(r.total.scale_factor, _truth_total(rates), r.total.std, 40, 0.005)
    assert 0.003 < r.vertical.std / r.vertical.scale_factor < 0.012  # ≈ 0.7 % per section
    assert len(r.vertical.values) == 40
    assert r.vertical.reference == pytest.approx(EARTH_RATE * math.sin(math.radians(LAT)))


def test_section_length_option_and_heading_independence():
    rates = _rates(heading_deg=-115.0)
    p = _pieces(cs.earth_counts(100.0, 1800.0, rates, SFS, seed=32), 100.0)
    r = earth_rotation_scale_factors(p["HJX"], p["HJY"], p["HJZ"], LAT, section_s=30.0)
    assert r.section_points == 3001 and r.n_sections == 59
    _within(r.horizontal.scale_factor, _truth_horizontal(rates), r.horizontal.std, 59, 0.005)


def test_sections_do_not_span_a_gap():
    fs = 100.0
    rates = _rates()
    # 20 min, a 1 s gap after 7.5 min on every channel: 7 + 12 sections, not 19 straddling it
    p = _pieces(cs.earth_counts(fs, 1200.0, rates, SFS, seed=33), fs,
                parts=lambda d: cs.drop_samples(d, fs, 450.0, 1.0))
    assert common_spans([p["HJX"], p["HJZ"]]) == [(cs.T0, cs.T0 + 450.0), (cs.T0 + 451.0, cs.T0 + 1200.0)]
    r = earth_rotation_scale_factors(p["HJX"], p["HJY"], p["HJZ"], LAT)
    assert r.n_sections == 450 * 100 // 6001 + 749 * 100 // 6001 == 19
    starts = np.array(r.figure.section_start) - cs.T0
    assert not np.any((starts < 450.0) & (starts + 60.01 > 450.0))


def test_known_bias_is_subtracted_and_bias_limits_enter_the_budget():
    rates = _rates()
    bias = {"HJX": 2.0, "HJY": -1.5, "HJZ": 3.0}  # counts: a few 1e-5 rad/s·SF, i.e. ~0.3 % of Ω sin φ
    p = _pieces(cs.earth_counts(100.0, 1810.0, rates, SFS, bias=bias, seed=34), 100.0)
    limits = BiasLimits(bias=0.05 * math.pi / 180 / 3600)
    r0 = earth_rotation_scale_factors(p["HJX"], p["HJY"], p["HJZ"], LAT, bias_limits=limits)
    r1 = earth_rotation_scale_factors(p["HJX"], p["HJY"], p["HJZ"], LAT, bias_counts=(2.0, -1.5, 3.0),
                                      bias_limits=limits)
    # the unknown bias shifts the vertical result by bias/(Ω sin φ): exactly what subtracting removes
    shift = 3.0 / (EARTH_RATE * math.sin(math.radians(LAT)))
    assert r0.vertical.scale_factor - r1.vertical.scale_factor == pytest.approx(shift, rel=1e-6)
    line = {c.name: c for c in r1.vertical.uncertainty.components}["gyro bias, turn-on (not separable)"]
    # ∂SF/∂b = SF/(Ω sin φ): a bias at its limit moves the result by that much
    assert line.sensitivity == pytest.approx(r1.vertical.scale_factor / (EARTH_RATE * math.sin(math.radians(LAT))))
    assert line.quoted == pytest.approx(limits.bias) and line.distribution == "rectangular"


def test_without_bias_limits_a_one_orientation_result_is_indicative():
    """A static recording cannot separate the bias: without limits to bound it, no U and no verdict."""
    p = _pieces(cs.earth_counts(100.0, 1210.0, _rates(), SFS, seed=39), 100.0)
    r = earth_rotation_scale_factors(p["HJX"], p["HJY"], p["HJZ"], LAT)
    for res in (r.vertical, r.horizontal, r.total):
        assert res.uncertainty is None and res.indicative == "indicative — bias not separated"
    assert r.notes[0].startswith("indicative — bias not separated")
    g = gravity_scale_factor([Piece(channel="HNZ", start=cs.T0, sampling_rate=100.0,
                                    data=cs.earth_counts(100.0, 300.0, {"HNZ": 9.8}, {"HNZ": 4e5}, seed=40)["HNZ"])],
                             9.8)
    assert g.uncertainty is None and g.indicative == "indicative — bias not separated"


def test_budget_components_and_levelling_sensitivity():
    rates = _rates()
    p = _pieces(cs.earth_counts(100.0, 1210.0, rates, SFS, seed=35), 100.0)
    r = earth_rotation_scale_factors(p["HJX"], p["HJY"], p["HJZ"], LAT, level_tol_deg=0.1,
                                     bias_limits=BiasLimits(bias=1e-7))
    phi = math.radians(LAT)
    v = {c.name: c for c in r.vertical.uncertainty.components}
    h = {c.name: c for c in r.horizontal.uncertainty.components}
    t = {c.name: c for c in r.total.uncertainty.components}
    delta_u = math.radians(0.1) / math.sqrt(3)
    assert v["levelling of the vertical axis"].relative == pytest.approx(delta_u / math.tan(phi), rel=1e-6)
    assert h["levelling of the vertical axis"].relative == pytest.approx(delta_u * math.tan(phi), rel=1e-6)
    assert "levelling of the vertical axis" not in t  # the total does not depend on orientation
    assert t["latitude φ"].contribution == 0.0
    a = v["scatter of the sections (Type A, batch means)"]
    assert a.dof in (r.n_sections - 1, 3)  # s/√n of 20 sections, or 4 batches of 5 where those scatter more
    for res in (r.vertical, r.horizontal, r.total):
        assert res.uncertainty.k >= 2.0
        assert res.uncertainty.expanded == pytest.approx(res.uncertainty.k * res.uncertainty.combined)


def test_nc_gyro_channel_is_an_error():
    rates = _rates()
    data = cs.earth_counts(100.0, 300.0, rates, SFS, seed=36)
    data["HJY"] = np.zeros_like(data["HJY"])
    p = _pieces(data, 100.0)
    with pytest.raises(AnalysisInputError, match=r"HJY.*'nc'"):
        earth_rotation_scale_factors(p["HJX"], p["HJY"], p["HJZ"], LAT)


def test_too_short_for_one_section():
    p = _pieces(cs.earth_counts(100.0, 50.0, _rates(), SFS, seed=37), 100.0)
    with pytest.raises(AnalysisInputError, match="no complete section of 6001 points"):
        earth_rotation_scale_factors(p["HJX"], p["HJY"], p["HJZ"], LAT)


# ------------------------------------------------------------------------------------------ gravity
@pytest.mark.parametrize("fs", [100.0, 200.0])
def test_gravity_scale_factor(fs):
    sf, g = 413_184.0, 9.80782
    sigma = sf * 2e-4 * math.sqrt(fs / 2)  # 20 µg/√Hz white noise
    data = cs.earth_counts(fs, 1210.0, {"HNZ": g}, {"HNZ": sf}, noise={"HNZ": sigma}, seed=38)
    r = gravity_scale_factor([Piece(channel="HNZ", start=cs.T0, sampling_rate=fs, data=data["HNZ"])], g,
                             bias_limits=BiasLimits(bias=1e-4))
    assert r.n_sections == 20
    _within(r.scale_factor, sf, r.std, r.n_sections, 1e-4)
    lines = {c.name: c for c in r.uncertainty.components}
    assert lines["local gravity g"].relative == pytest.approx(0.001 / g / math.sqrt(3), rel=1e-6)
    assert lines["levelling of the vertical axis (g·cos δ)"].relative < 2e-6  # second order
    assert r.uncertainty.rounded_expanded > 0


def test_gravity_upside_down_sensor_gives_positive_scale_factor():
    sf, g = 413_184.0, 9.80782
    data = cs.earth_counts(100.0, 610.0, {"HNZ": -g}, {"HNZ": sf}, noise={"HNZ": 200.0}, seed=39)
    r = gravity_scale_factor([Piece(channel="HNZ", start=cs.T0, sampling_rate=100.0, data=data["HNZ"])], g)
    assert r.scale_factor == pytest.approx(sf, rel=1e-4)


def test_gravity_nc_channel():
    with pytest.raises(AnalysisInputError, match=r"HNZ.*'nc'"):
        gravity_scale_factor([Piece(channel="HNZ", start=cs.T0, sampling_rate=100.0, data=np.zeros(70_000))])

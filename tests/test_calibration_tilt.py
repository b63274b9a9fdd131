"""Tilt-table analysis on synthetic FOG recordings made in the tests (not by drivers/sim).

Noise: angle random walk 0.6 deg/h·√s, i.e. σ ≈ 5.9 counts per sample at 100 Hz. With dwell times of
6–10 s each step height (165.5 count·s) scatters by ≈ 0.7 %, so the mean of 32 steps has a standard
error ≈ 0.12 %; the tests require the truth within 4 standard errors and within 0.3 % (the required accuracy).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis.calibration_tilt import tilt_scale_factor
from analysis.geometry import TiltGeometry, tilt_angle, tilt_angle_partials, tilt_angle_uncertainty
from analysis.io import AnalysisInputError, Piece, Segment
from analysis.motion import DetectionOptions
from analysis.selection import select_pieces

try:
    from tests import calib_synth as cs
except ImportError:  # tests/ on sys.path instead of the repository root
    import calib_synth as cs  # type: ignore[no-redef]

SF = 201_082.0  # paper Table 2, sensor 0083 HJY
THETA = TiltGeometry().angle()


def _pieces(counts, fs, parts=None, channel="HJY"):
    parts = parts if parts is not None else [(0.0, counts)]
    return [Piece(channel=channel, start=cs.T0 + off, sampling_rate=fs, data=np.asarray(d, float))
            for off, d in parts]


def _check_close(r, truth=SF, rel=0.003):
    se = r.std / math.sqrt(r.n_steps)
    err = r.scale_factor - truth
    assert abs(err) < 4 * se, f"error {err:.1f} > 4 standard errors ({se:.1f})"
    assert abs(err) / truth < rel


# ------------------------------------------------------------------------------------------ geometry
def test_paper_angles_from_geometry():
    assert TiltGeometry().angle() == pytest.approx(8.23e-4, abs=0.005e-4)
    assert TiltGeometry(lever=1.0).angle() == pytest.approx(2.47e-3, abs=0.005e-3)
    assert tilt_angle(1 / 3, 1.0, 405.0) == pytest.approx(math.asin(1 / 1215))


def test_angle_partials_and_uncertainty():
    a, h, L = 1 / 3, 1.0, 405.0
    da, dh, dl = tilt_angle_partials(a, h, L)
    eps = 1e-7
    assert da == pytest.approx((tilt_angle(a + eps, h, L) - tilt_angle(a - eps, h, L)) / (2 * eps), rel=1e-6)
    assert dh == pytest.approx((tilt_angle(a, h + eps, L) - tilt_angle(a, h - eps, L)) / (2 * eps), rel=1e-6)
    assert dl == pytest.approx((tilt_angle(a, h, L + eps) - tilt_angle(a, h, L - eps)) / (2 * eps), rel=1e-5)
    u = tilt_angle_uncertainty(a, h, L, 0.0, 0.0005 / math.sqrt(3), 0.5 / math.sqrt(3))
    assert u == pytest.approx(math.hypot(dh * 0.0005 / math.sqrt(3), dl * 0.5 / math.sqrt(3)), rel=1e-9)
    assert TiltGeometry().angle_uncertainty() == pytest.approx(u)
    with pytest.raises(ValueError, match="outside"):
        tilt_angle(1.0, 500.0, 405.0)


# ------------------------------------------------------------------------------------------ accuracy
@pytest.mark.parametrize("fs", [100.0, 200.0])
def test_exact_without_noise_despite_offset_and_drift(fs):
    mv = cs.plan_moves(12, np.random.default_rng(4), dwell_s=(3.0, 12.0), move_s=(0.5, 2.0))
    c = cs.tilt_counts(mv, fs, theta=THETA, offset_counts=310.0, drift_counts_per_h=200.0, arw=0.0,
                       quantise=False)
    r = tilt_scale_factor(_pieces(c, fs), with_figure=False)
    assert r.n_steps == 12 and r.n_rejected == 0
    assert r.scale_factor == pytest.approx(SF, rel=1e-6)


def test_noise_free_quantised_record():
    # no noise at all: the robust σ is zero and only the rounding to counts is left; detection must not
    # turn rounding flips into movements
    mv = cs.plan_moves(12, np.random.default_rng(12))
    c = cs.tilt_counts(mv, 100.0, theta=THETA, offset_counts=-4.9, arw=0.0)
    r = tilt_scale_factor(_pieces(c, 100.0), with_figure=False)
    assert r.n_steps == 12 and r.n_rejected == 0
    assert r.scale_factor == pytest.approx(SF, rel=5e-4)  # rounding error ≈ 0.03 count·s per step


def test_32_steps_with_bias_earth_rate_and_uneven_dwell():
    # offset = bias (300 counts) + earth rate on HJY (≈10 counts); integrated over a 10 s dwell it would
    # be 3100 count·s, 19 step heights: it must be removed, not averaged away
    mv = cs.plan_moves(32, np.random.default_rng(1), dwell_s=(6.0, 10.0), move_s=(0.5, 2.0))
    c = cs.tilt_counts(mv, 100.0, theta=THETA, offset_counts=310.0, drift_counts_per_h=30.0, seed=11)
    r = tilt_scale_factor(_pieces(c, 100.0))
    assert r.n_steps == 32 and r.n_rejected == 0
    _check_close(r)
    assert 0.004 < r.std / r.scale_factor < 0.012  # the scatter the noise predicts (≈ 0.7 %)
    signs = [s.sign for s in r.steps]
    assert signs == [1, -1] * 16
    for s, t0 in zip(r.steps, mv.t0, strict=True):
        assert np.sign(s.height) == s.sign  # signed heights kept
        assert s.scale_factor > 0
        assert s.motion_start - cs.T0 == pytest.approx(t0, abs=0.3)
        assert s.before.end <= s.motion_start - 0.5 + 1e-6 and s.after.start >= s.motion_end + 0.5 - 1e-6
    assert r.figure is not None and len(r.figure.traces[0].values) <= 4000


def test_200_hz_recording():
    mv = cs.plan_moves(32, np.random.default_rng(2), dwell_s=(5.0, 9.0))
    c = cs.tilt_counts(mv, 200.0, theta=THETA, seed=12)
    r = tilt_scale_factor(_pieces(c, 200.0), with_figure=False)
    assert r.n_steps == 32 and r.sampling_rates == [200.0]
    _check_close(r)
    # the guard is 0.5 s, i.e. 100 samples at 200 Hz
    s = r.steps[3]
    assert s.after.start - s.motion_end == pytest.approx(0.5, abs=1e-6)


def test_steps_not_alternating():
    signs = np.array([1, 1, -1, -1] * 6, dtype=float)
    mv = cs.plan_moves(24, np.random.default_rng(3), signs=signs)
    c = cs.tilt_counts(mv, 100.0, theta=THETA, seed=13)
    r = tilt_scale_factor(_pieces(c, 100.0), with_figure=False)
    assert [s.sign for s in r.steps] == list(signs.astype(int))
    assert r.n_steps == 24
    _check_close(r, rel=0.004)
    assert r.n_positive == 12 and r.n_negative == 12


def test_gap_inside_a_movement_drops_that_step_only():
    fs = 100.0
    mv = cs.plan_moves(16, np.random.default_rng(5))
    c = cs.tilt_counts(mv, fs, theta=THETA, seed=14)
    k = 7
    gap_at = mv.t0[k] + 0.4 * mv.dur[k]  # in the middle of movement 7
    parts = cs.drop_samples(c, fs, gap_at, 0.2)  # the movement goes on on both sides of the gap
    r = tilt_scale_factor(_pieces(c, fs, parts))
    assert r.n_steps == 15
    cut = [s for s in r.steps if not s.accepted]
    assert len(cut) == 2 and all("edge of a contiguous piece" in s.reason for s in cut)
    assert {s.piece for s in cut} == {0, 1}
    _check_close(r, rel=0.004)
    # integrating across the gap instead would have moved every later flat; the pieces are separate
    assert len(r.figure.traces) == 2


def test_gap_in_a_flat_keeps_all_steps():
    fs = 100.0
    mv = cs.plan_moves(16, np.random.default_rng(6), dwell_s=(8.0, 10.0))
    c = cs.tilt_counts(mv, fs, theta=THETA, seed=15)
    gap_at = mv.t0[4] + mv.dur[4] + 3.0  # 3 s into the dwell after movement 4
    r = tilt_scale_factor(_pieces(c, fs, cs.drop_samples(c, fs, gap_at, 0.37)), with_figure=False)
    assert r.n_steps == 16
    _check_close(r, rel=0.005)


def test_knock_is_rejected_not_averaged():
    fs = 100.0
    mv = cs.plan_moves(16, np.random.default_rng(7), dwell_s=(8.0, 10.0))
    c = cs.tilt_counts(mv, fs, theta=THETA, seed=16)
    c = cs.add_go_and_return(c, fs, mv.t0[5] + mv.dur[5] + 4.0, angle=2 * THETA)
    r = tilt_scale_factor(_pieces(c, fs), with_figure=False)
    assert r.n_steps == 16
    bad = [s for s in r.steps if not s.accepted]
    assert len(bad) == 1 and "outlier" in bad[0].reason
    _check_close(r, rel=0.005)


def test_two_positions_selected_by_segments():
    """16 steps in position 1 and 16 in position 2 (sensor turned: signs flip), handling in between."""
    fs = 100.0
    mv1 = cs.plan_moves(16, np.random.default_rng(8))
    mv2 = cs.plan_moves(16, np.random.default_rng(9))
    c1 = cs.tilt_counts(mv1, fs, theta=THETA, seed=17)
    c2 = -cs.tilt_counts(mv2, fs, theta=THETA, seed=18, offset_counts=-290.0)
    rng = np.random.default_rng(10)
    handling = np.round(310 + np.cumsum(rng.normal(0, 400, int(30 * fs))))  # the operator turns the sensor
    c = np.concatenate((c1, handling, c2))
    t1 = c1.size / fs
    t2 = t1 + handling.size / fs
    segs = [Segment(label="tilt/HJY/pos1", start=cs.T0, end=cs.T0 + t1),
            Segment(label="tilt/HJY/pos1/step03", start=cs.T0 + 20, end=cs.T0 + 30),
            Segment(label="tilt/HJY/pos2", start=cs.T0 + t2, end=cs.T0 + c.size / fs),
            Segment(label="tilt/HJX/pos1", start=cs.T0 + t1, end=cs.T0 + t2)]
    pieces = select_pieces(_pieces(c, fs), segs, "tilt/HJY/*")
    assert len(pieces) == 2
    r = tilt_scale_factor(pieces, with_figure=False)
    assert r.n_steps == 32 and r.n_rejected == 0
    _check_close(r)
    with pytest.raises(AnalysisInputError, match="no segment matches"):
        select_pieces(_pieces(c, fs), segs, "tilt/HJZ/*")


def test_paper_full_flat_mode_is_also_unbiased():
    mv = cs.plan_moves(16, np.random.default_rng(11))
    c = cs.tilt_counts(mv, 100.0, theta=THETA, arw=0.0, quantise=False)
    r = tilt_scale_factor(_pieces(c, 100.0), options=DetectionOptions(flat_mode="full"), with_figure=False)
    assert r.scale_factor == pytest.approx(SF, rel=1e-6)
    assert any("underestimates" in n for n in r.notes)


# ------------------------------------------------------------------------------------------ bad input
def test_nc_channel_is_an_error_not_a_number():
    with pytest.raises(AnalysisInputError, match=r"HJY.*'nc'"):
        tilt_scale_factor(_pieces(np.zeros(60_000), 100.0))


def test_noise_only_finds_no_steps():
    c = np.round(310 + np.random.default_rng(0).normal(0, 5.9, 60_000))
    with pytest.raises(AnalysisInputError, match="no table steps found"):
        tilt_scale_factor(_pieces(c, 100.0))


# ------------------------------------------------------------------------------------------ budget
def test_uncertainty_budget_of_a_32_step_calibration():
    mv = cs.plan_moves(32, np.random.default_rng(1), dwell_s=(6.0, 10.0), move_s=(0.5, 2.0))
    c = cs.tilt_counts(mv, 100.0, theta=THETA, seed=11)
    r = tilt_scale_factor(_pieces(c, 100.0), with_figure=False)
    b = r.uncertainty
    lines = {c.name: c for c in b.components}
    a = lines["repeatability of the steps (Type A)"]
    assert a.type == "A" and a.dof == 31
    assert a.standard_uncertainty == pytest.approx(r.std / math.sqrt(32))
    assert lines["table step h (gauge)"].relative == pytest.approx(0.0005 / math.sqrt(3), rel=1e-3)
    assert lines["bridge length L"].relative == pytest.approx(0.5 / 405 / math.sqrt(3), rel=1e-3)
    assert lines["time base (sampling rate)"].relative == pytest.approx(20e-6 / math.sqrt(3), rel=1e-6)
    flat = next(c for c in b.components if c.name.startswith("flat-section definition"))
    assert flat.relative < 5e-4
    rel = [c.relative for c in b.components]
    assert b.relative_combined == pytest.approx(math.sqrt(sum(x * x for x in rel)))
    assert b.expanded == pytest.approx(2 * b.combined) and b.k == 2.0
    assert b.rounded_expanded >= 0.95 * b.expanded
    assert len(f"{b.rounded_expanded:.0f}".rstrip("0")) <= 2  # two significant digits
    assert abs(b.rounded_value - r.scale_factor) <= 0.5 * 10 ** (-b.decimals) + 1e-9


def test_steps_of_two_set_ups_mixed_in_one_recording_are_refused():
    """The lever set-up (8.23e-4 rad per step) and the temperature set-up (bridge on the table, three times
    that) in one file: an outlier test alone keeps the larger group and divides it by the lever's angle
    (603300 ± 3400 for a truth of 201082, from the demo's HJY day files)."""
    rng = np.random.default_rng(5)
    lever = cs.tilt_counts(cs.plan_moves(8, rng), 100.0, theta=THETA, seed=21)
    table = cs.tilt_counts(cs.plan_moves(24, rng), 100.0, theta=math.asin(1.0 / 405.0), seed=22)
    pieces = _pieces(np.concatenate([lever, table]), 100.0)
    with pytest.raises(AnalysisInputError, match=r"the 32 movements fall into two sizes: 8 of about 16\d\.\d "
                                                  r"count·s and 24 of about 49\d\.\d count·s \(a factor 3\)"):
        tilt_scale_factor(pieces)
    # one set-up alone, however noisy its steps, is one set of steps
    r = tilt_scale_factor(_pieces(table, 100.0), angle_rad=math.asin(1.0 / 405.0))
    assert r.n_steps == 24

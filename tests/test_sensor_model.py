"""The simulated IMU50's sample stream: truth, exactness of integrals, noise levels, artefacts."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.signal import welch

from drivers.clock import ManualClock
from drivers.sim.sensor_model import NoiseParams, SensorModel
from drivers.sim.world import World
from rig.config import load_sensors
from rig.sim_rig import sensor_truth

FS = 100.0
T0 = 1_700_000_000.0
THETA_STEP = math.asin((1.0 / 3.0) * 1.0 / 405.0)  # one 1 mm step on the lever, 8.23e-4 rad


def make(serial: str = "0083", params: NoiseParams | None = None, seed: int = 1,
         drift: bool = True) -> tuple[World, SensorModel]:
    clock = ManualClock(start=T0)
    truth = sensor_truth(serial)
    if not drift:  # no bias drift: stated or drawn within the data sheet's limits
        truth = dataclasses.replace(truth, bias_drift={}, limits={k: v for k, v in truth.limits.items()
                                                                  if not k.endswith("_drift")})
    world = World(clock, truth)
    return world, SensorModel(truth, world, FS, seed, params=params, t0=T0)


def allan_at(x: np.ndarray, m: int) -> float:
    """Non-overlapping Allan deviation of rate samples at cluster size m."""
    y = x[: x.size // m * m].reshape(-1, m).mean(axis=1)
    return float(np.sqrt(0.5 * np.mean(np.diff(y) ** 2)))


def test_truth_is_the_inventory_of_the_papers_units():
    # the values below are the paper's (Table 2 HJY, Table 4 HNZ of unit 0083); HNY was never calibrated
    # (the units cannot lie on their sides), so its truth is the inventory's nominal factor
    inventory = load_sensors()
    assert len(inventory.sensors) == 20
    t = sensor_truth("0083")
    assert t.scale_factors["HJY"] == 201082 and t.scale_factors["HNZ"] == 413184
    assert t.scale_factors["HNY"] == inventory.nominal_accelerometer_scale_factor == 412000
    assert all(t.connected.values()) and t.noise_scale == {}
    dead = sensor_truth("0215")
    assert not dead.connected["HJY"] and not dead.connected["HNX"] and dead.connected["HNZ"]
    # 0025's HJX scatters ten times more than the others in Table 2 (STD 4,628 against ~300)
    assert sensor_truth("0025").noise_scale == {"HJX": 10.0}
    with pytest.raises(KeyError):
        sensor_truth("9999")


def test_a_noisier_channel_of_the_truth_gets_more_white_noise():
    clock = ManualClock(start=T0)
    quiet = sensor_truth("0083")
    noisy = dataclasses.replace(quiet, noise_scale={"HJX": 10.0})
    sigma = [SensorModel(t, World(clock, t), FS, 1, t0=T0).white_sigma(15.0) for t in (quiet, noisy)]
    assert sigma[1][0] == pytest.approx(10.0 * sigma[0][0]) and np.array_equal(sigma[1][1:], sigma[0][1:])


def test_dead_channels_output_zeros():
    _, model = make("0215")  # HJY and HNX 'nc' in Tables 2 and 4
    counts, temps = model.generate(2000)
    assert counts.dtype == np.int32 and counts.shape == (2000, 6)
    assert temps.dtype == np.float32 and temps.shape == (2000, 3)
    assert not counts[:, 1].any() and not counts[:, 3].any()
    for ch in (0, 2, 4, 5):
        assert np.count_nonzero(counts[:, ch]) > 1000


def test_white_noise_gives_the_configured_arw():
    no_artefacts = dataclasses.replace(
        NoiseParams(), comb_amplitude_rad_s=0.0, fog_bias_instability_deg_h=0.0,
        accel_bias_instability_ug=0.0, accel_rrw_ug_sqrt_s=0.0, fog_rrw_deg_h_sqrt_h=0.0,
        accel_low_frequency_ug=0.0,
    )
    _, model = make(params=no_artefacts, drift=False)  # a bias drifting by 0.1 mg/d moves 4000 s of HNY by 4 µg
    n = 400_000
    counts, _ = model.generate(n)
    sf = np.array([sensor_truth("0083").scale_factors[c] for c in ("HJX", "HJY", "HJZ", "HNX", "HNY", "HNZ")])
    rate = counts / sf
    params = NoiseParams()
    arw = params.fog_arw_rad_sqrt_s
    assert arw == pytest.approx(math.radians(params.fog_arw_deg_sqrt_h) / 60)  # deg/√h -> rad/√s
    # ARW is the scatter of 1 s averages (IEEE 952: σ(τ = 1 s) on the white-noise line); per-sample
    # scatter would also count the rounding to whole counts, which averages away
    one_second = rate.reshape(-1, int(FS), 6).mean(axis=1)  # 4000 averages: ±1.1 % on a std
    np.testing.assert_allclose(one_second[:, :3].std(axis=0), arw, rtol=0.04)
    accel = params.accel_noise_ug_sqrt_hz * 9.80665e-6 / math.sqrt(2.0)  # one-sided ASD over 1 s
    np.testing.assert_allclose(one_second[:, 3:].std(axis=0), accel, rtol=0.04)


def test_allan_deviation_at_one_second_is_the_arw_with_all_artefacts_on():
    _, model = make()
    counts, _ = model.generate(100_000)
    rate = counts[:, 1] / 201082.0
    assert allan_at(rate, int(FS)) == pytest.approx(NoiseParams().fog_arw_rad_sqrt_s, rel=0.1)


def test_level_quiet_sensor_reads_scale_factor_times_earth_rate_and_gravity():
    world, model = make(params=NoiseParams.quiet())
    n = 6000
    counts, _ = model.generate(n)
    truth = sensor_truth("0083")
    earth = world.earth_rate_sensor()
    for i, ch in enumerate(("HJX", "HJY", "HJZ")):
        # error-feedback quantisation: the sum never strays more than ½ count from the exact sum
        assert abs(counts[:, i].sum() - truth.scale_factors[ch] * earth[i] * n) <= 0.5
    assert abs(counts[:, 5].sum() - truth.scale_factors["HNZ"] * world.gravity * n) <= 0.5
    assert np.abs(counts[:, 3:5]).max() == 0


def test_tilt_step_integrates_to_scale_factor_times_angle_across_calls():
    world, model = make(params=NoiseParams.quiet())
    world.mount.axis = "Y"
    world.table_move_to(1.0, t=T0 + 2.0)  # 1 s raised-cosine move
    parts = [model.generate(n)[0] for n in (150, 77, 1, 300, 72)]  # 6 s, uneven calls
    counts = np.concatenate(parts)
    n = counts.shape[0]
    sf = sensor_truth("0083").scale_factors
    axis = world.tilt_axis_vector()
    earth = world.earth_rate_sensor()
    theta = float(world.tilt_rad(np.array([T0 + 10.0]))[0])
    assert theta == pytest.approx(THETA_STEP, rel=1e-12)
    for i, ch in enumerate(("HJX", "HJY", "HJZ")):
        integral = counts[:, i].sum() / FS  # counts·s
        expected = sf[ch] * (theta * axis[i] + earth[i] * n / FS)
        assert integral == pytest.approx(expected, abs=0.5 / FS)
    # gravity follows the tilt onto X, right-handed: a positive turn about Y lowers X, which reads −g·sin θ
    after = counts[-100:, 3].mean()
    assert after == pytest.approx(-sf["HNX"] * world.gravity * math.sin(theta), abs=1.0)


def test_vertical_step_double_integrates_to_scale_factor_times_displacement():
    world, model = make(params=NoiseParams.quiet())
    world.mount.setup = "vertical"
    world.table_move_to(1.0, t=T0 + 1.0)
    counts = np.concatenate([model.generate(n)[0] for n in (123, 250, 227)])
    sf = sensor_truth("0083").scale_factors["HNZ"]
    dyn = counts[:, 5].astype(np.float64) - sf * world.gravity  # remove the exact gravity part
    displacement = np.cumsum(np.cumsum(dyn) / FS) / FS  # counts·s²
    assert displacement[-1] == pytest.approx(sf * 1e-3, rel=1e-4)
    assert np.abs(counts[:, :3]).max() < 20  # no rotation in this setup (earth rate only)


def test_noise_grows_with_temperature_on_fogs_and_shrinks_on_mems(monkeypatch):
    # the slow MEMS noise (minutes to hours) would hide the white noise's change in 5 min of samples
    world, model = make(params=dataclasses.replace(NoiseParams(), comb_amplitude_rad_s=0.0, accel_low_frequency_ug=0.0))
    cold = model.white_sigma(15.0)
    hot = model.white_sigma(45.0)
    np.testing.assert_allclose(hot[:3] / cold[:3], 1 + 30 * 0.0025)
    np.testing.assert_allclose(hot[3:] / cold[3:], 1 - 30 * 0.003)
    c_cold, t_cold = model.generate(30_000)
    monkeypatch.setattr(world, "sensor_c", lambda t=None: 45.0)
    c_hot, t_hot = model.generate(30_000)
    ratio = c_hot.std(axis=0) / c_cold.std(axis=0)
    assert np.all(ratio[:3] > 1.04) and np.all(ratio[3:] < 0.94)
    assert t_cold.mean(axis=0) == pytest.approx([15.4, 15.2, 16.5], abs=0.05)  # FOG, accel, board
    assert t_hot[:, 0].mean() == pytest.approx(45.4, abs=0.05)


def test_ramp_peak_comb_at_095_hz_and_harmonics_on_the_fogs_only():
    _, model = make()
    counts, _ = model.generate(4 * 16384)
    f, p = welch(counts.astype(np.float64), fs=FS, nperseg=16384, noverlap=int(0.7 * 16384), axis=0)

    def peak(f0: float) -> np.ndarray:
        band = np.abs(f - f0) < 0.05
        near = (np.abs(f - f0) < 0.4) & ~band  # the local floor (the MEMS floor rises at low f)
        return p[band].max(axis=0) / np.median(p[near], axis=0)

    first, second = peak(0.95), peak(1.90)
    assert np.all(first[:3] > 4) and first[:3].max() > 10
    assert second[:3].max() > 3
    assert np.all(first[3:] < 3)  # none on the MEMS


def test_comb_state_carries_across_calls():
    comb_only = dataclasses.replace(NoiseParams.quiet(), comb_amplitude_rad_s=2e-6)
    _, one = make(params=comb_only)
    _, many = make(params=comb_only)
    whole = one.generate(1000)[0]
    pieces = np.concatenate([many.generate(n)[0] for n in (1, 99, 400, 250, 250)])
    np.testing.assert_array_equal(whole, pieces)


def test_the_tabulated_comb_is_the_harmonic_sum_at_any_rotation_phase():
    _, model = make()
    k0, n = 123_456, 20_000
    rng = np.random.default_rng(5)
    for rot in (np.array([0.1, 0.2, 0.3]), rng.uniform(0.0, 5.0, (n, 3))):  # at rest; turning, per sample
        wave = model._comb_wave(k0, n, rot)
        k = k0 + np.arange(n) + 0.5
        x = 2 * math.pi * (model._comb_phase0[None, :] + np.outer(k, model._comb_freq / model.fs) + rot)
        direct = np.zeros_like(x)
        for i, h in enumerate(model._comb_h):
            c = model._comb_coef[:, i]  # a_h e^{iψ_h}: a_h sin(h x + ψ_h)
            direct += np.abs(c)[None, :] * np.sin(h * x + np.angle(c)[None, :])
        assert np.abs(direct).max() > 1e-6  # the comb is there
        assert np.abs(wave - direct).max() < 1e-11  # rad/s; the white noise is ~1e-5 per sample


def test_noisy_channel_quirk_of_unit_0025():
    _, model = make("0025")
    counts, _ = model.generate(5000)
    assert counts[:, 0].std() > 5 * counts[:, 2].std()


def test_standing_on_its_side_the_step_and_gravity_go_to_hnx():
    # HNX is calibrated on the step table with the sensor on its side (paper, section 2.2); before,
    # the simulated displacement always went to HNZ, so a step-table run of HNX measured nothing
    world, model = make(params=NoiseParams.quiet())
    world.mount.setup, world.mount.axis = "vertical", "X"
    world.table_move_to(1.0, t=T0 + 1.0)
    counts = np.concatenate([model.generate(n)[0] for n in (123, 250, 227)])
    sf = sensor_truth("0083").scale_factors["HNX"]
    dyn = counts[:, 3].astype(np.float64) - sf * world.gravity
    displacement = np.cumsum(np.cumsum(dyn) / FS) / FS
    assert displacement[-1] == pytest.approx(sf * 1e-3, rel=1e-4)
    assert np.abs(counts[:, 5]).max() < 1e3  # HNZ lies horizontal: no g, no step


def test_the_gauss_markov_scan_is_the_recursion_for_fast_and_slow_processes_together():
    """One bank with a process that forgets in a few steps and one that remembers for thousands, drawn
    in one long call (a deployment's hour at 5 Hz): the scan gives the recursion x[k] = φ x[k-1] + e[k]
    to rounding, and nothing overflows (a piece as long as the slow process allows overflows φ^-k of
    the fast one)."""
    from drivers.sim.noise_blocks import GaussMarkovBank

    phi = [0.135, 0.9999]
    bank = GaussMarkovBank(phi, [True, False], np.ones((2, 3)), np.zeros((2, 3)))
    m = 20_000
    got = bank.draw(np.random.default_rng(3), m)
    e = np.random.default_rng(3).standard_normal((2, m, 3))
    want = np.zeros((2, m, 3))
    x = np.zeros((2, 3))
    for k in range(m):
        x = np.array(phi)[:, None] * x + e[:, k]
        want[:, k] = x
    assert np.isfinite(got).all()
    np.testing.assert_allclose(got[:3], want[0].T, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(got[3:], want[1].T, rtol=1e-9, atol=1e-7)

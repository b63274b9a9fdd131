"""One tilt-table step, recorded through the simulator, the socket and the driver.

The lever setup tilts sensor 0083 about Y by θ = arcsin((1/3)·1 mm/405 mm) = 8.23e-4 rad. The
integrated HJY counts (bias and earth rate removed with the quiet parts) must equal SF × θ within
the white-noise budget; HJX sees only noise, HJZ noise plus the misalignment leak, and the quiet
rates are the earth rate. The accelerometer sees gravity move onto X as a cross-check.
"""

from __future__ import annotations

import asyncio
import math
from dataclasses import dataclass

import numpy as np
import pytest

from drivers.clock import VirtualClock
from drivers.imu50 import IMU50
from drivers.sim.imu_sim import IMUSimulator
from drivers.sim.sensor_model import NoiseParams
from drivers.sim.world import World
from drivers.virtual_time import run_virtual
from rig.sim_rig import sensor_truth

FS = 100.0
SPEED = 100.0
QUIET_S = 12.0
MARGIN_S = 0.5
THETA = math.asin((1.0 / 3.0) * 1.0 / 405.0)
SF = sensor_truth("0083").scale_factors


@dataclass
class Recording:
    t: np.ndarray  # true end time of each sample interval
    counts: np.ndarray
    t_move: float
    duration: float
    world: World
    sim: IMUSimulator


async def record_one_step(sign: int) -> Recording:
    clock = VirtualClock()
    world = World(clock, sensor_truth("0083"))
    world.mount.setup = "tilt_lever"
    world.mount.axis = "Y"
    world.mount.sign = sign
    sim = IMUSimulator(world, clock=clock, sample_rate=FS)
    await sim.start()
    imu = IMU50("imu", sim.url, clock=clock, sample_rate=FS)
    await imu.connect()
    batches = []
    stop_after = [2**62]

    async def consume() -> None:
        async for b in imu.batches():
            batches.append(b)
            if int(b.counter[-1]) >= stop_after[0]:
                return

    task = asyncio.create_task(consume())
    try:
        await clock.sleep(QUIET_S)
        t_move = clock.now()  # the simulator has generated nothing later than now
        duration = world.table_move_to(1.0, t=t_move)
        t_end = t_move + duration + QUIET_S
        stop_after[0] = int(math.ceil((t_end - sim.t_power_up) * FS))
        await asyncio.wait_for(task, timeout=t_end - clock.now() + 30.0)  # simulated seconds, a safety net
    finally:
        task.cancel()
        await imu.close()
        await sim.stop()
    c = np.concatenate([b.counter for b in batches]).astype(np.int64)
    assert np.all(np.diff(c) == 1), "the step must be recorded without a lost frame"
    assert imu.stats.dropped == 0 and imu.stats.corrupted == 0
    counts = np.concatenate([b.counts for b in batches]).astype(np.float64)
    return Recording(np.asarray(sim.true_time(c)), counts, t_move, duration, world, sim)


@pytest.fixture(scope="module", params=[1, -1], ids=["pos1", "pos2"])
def step(request: pytest.FixtureRequest) -> Recording:
    # Module scope: record each position once (on its own virtual-time loop), analyse it in several tests.
    return run_virtual(record_one_step(request.param))


def integrate(rec: Recording) -> tuple[np.ndarray, np.ndarray, float, float]:
    """(step in counts·s per channel, quiet mean rate per channel, T_window, T_quiet)."""
    start = rec.t - 1.0 / FS  # each sample averages [start, t)
    t1 = rec.t_move + rec.duration
    before = (start >= rec.t_move - MARGIN_S - QUIET_S + 1.0) & (rec.t <= rec.t_move - MARGIN_S)
    after = (start >= t1 + MARGIN_S) & (rec.t <= t1 + MARGIN_S + QUIET_S - 1.0)
    window = (start >= rec.t_move - MARGIN_S) & (rec.t <= t1 + MARGIN_S)
    quiet = before | after
    rate = rec.counts[quiet].mean(axis=0)
    steps = (rec.counts[window] - rate).sum(axis=0) / FS
    return steps, rate, window.sum() / FS, quiet.sum() / FS


def white_budget(sf: float, t_window: float, t_quiet: float) -> float:
    """1σ of the integrated step from white rate noise: the window's own ARW plus the bias estimate."""
    n = NoiseParams().fog_arw_rad_sqrt_s
    return sf * n * math.sqrt(t_window + t_window**2 / t_quiet)


def comb_budget(rec: Recording) -> float:
    # the ramp-peak comb integrates to a bounded wiggle: at most its amplitude over 2πf, at each end
    amp = float(rec.sim.model._comb_amp.max()) * 1.3  # the harmonics add at most ~30 %
    return 2 * amp / (2 * math.pi * 0.95)


def test_tilted_axis_integrates_to_scale_factor_times_angle(step: Recording):
    steps, _, t_w, t_q = integrate(step)
    expected = step.world.mount.sign * SF["HJY"] * THETA  # 165.5 counts·s
    assert THETA == pytest.approx(8.23e-4, rel=1e-3)
    sigma = white_budget(SF["HJY"], t_w, t_q)
    tol = 4.5 * sigma + SF["HJY"] * comb_budget(step)
    print(f"\nHJY step {steps[1]:.3f} counts·s, expected {expected:.3f} ± {sigma:.3f} (1σ)")
    assert steps[1] == pytest.approx(expected, abs=tol)
    assert tol < 0.03 * abs(expected)  # the check is meaningful: within 3 %
    # the scale factor a calibration would report
    assert steps[1] / (step.world.mount.sign * THETA) == pytest.approx(SF["HJY"], rel=0.03)


def test_other_axes_see_only_noise_and_the_misalignment_leak(step: Recording):
    steps, _, t_w, t_q = integrate(step)
    axis = step.world.tilt_axis_vector()
    assert axis[0] == 0.0  # the leak goes to Z only
    leak_z = SF["HJZ"] * THETA * axis[2]
    assert abs(leak_z) <= SF["HJZ"] * THETA * 3e-3  # bounded: misalignment < 3 mrad
    for i, ch, expected in ((0, "HJX", 0.0), (2, "HJZ", leak_z)):
        tol = 4.5 * white_budget(SF[ch], t_w, t_q) + SF[ch] * comb_budget(step)
        assert steps[i] == pytest.approx(expected, abs=tol), ch
        assert abs(steps[i]) < 0.03 * abs(steps[1])


def test_quiet_rates_are_the_earth_rate(step: Recording):
    _, rate, _, t_q = integrate(step)
    earth = step.world.earth_rate_sensor() + step.sim.model.bias[:3]
    n = NoiseParams().fog_arw_rad_sqrt_s
    for i, ch in enumerate(("HJX", "HJY", "HJZ")):
        assert rate[i] / SF[ch] == pytest.approx(earth[i], abs=4 * n / math.sqrt(t_q) + 1e-7), ch


def test_accelerometer_sees_gravity_move_onto_x(step: Recording):
    t = step.t
    t1 = step.t_move + step.duration
    before = step.counts[(t > step.t_move - QUIET_S + 1) & (t < step.t_move - MARGIN_S)].mean(axis=0)
    after = step.counts[(t > t1 + MARGIN_S) & (t < t1 + QUIET_S - 1)].mean(axis=0)
    # right-handed: a positive turn about Y lowers X, which reads −g·sin θ (~3300 counts)
    expected = -step.world.mount.sign * SF["HNX"] * step.world.gravity * math.sin(THETA)
    assert after[3] - before[3] == pytest.approx(expected, rel=0.05)
    assert abs(after[4] - before[4]) < 0.05 * abs(expected)  # HNY unmoved

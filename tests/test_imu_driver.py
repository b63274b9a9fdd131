"""IMU50 driver against the IMU simulator, in process on virtual time."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from dataclasses import dataclass

import numpy as np
import pytest

from drivers.base import FrameBatch, InertialSensor, InstrumentLinkLost, InstrumentTimeout
from drivers.clock import VirtualClock
from drivers.imu50 import IMU50
from drivers.sim.imu_sim import IMUSimulator
from drivers.sim.world import World
from rig.sim_rig import sensor_truth

SPEED = 100.0
FS = 100.0


@dataclass
class Rig:
    clock: VirtualClock
    world: World
    sim: IMUSimulator
    imu: IMU50


@pytest.fixture
async def rig() -> AsyncIterator[Rig]:
    clock = VirtualClock()
    world = World(clock, sensor_truth("0083"))
    sim = IMUSimulator(world, clock=clock, sample_rate=FS)
    await sim.start()
    imu = IMU50("imu", sim.url, clock=clock, sample_rate=FS)
    yield Rig(clock, world, sim, imu)
    await imu.close()
    await sim.stop()


async def collect(imu: IMU50, clock: VirtualClock, seconds: float) -> list[FrameBatch]:
    """Batches for ``seconds`` of clock time."""
    out: list[FrameBatch] = []
    t_end = clock.now() + seconds
    async for b in imu.batches():
        out.append(b)
        if clock.now() >= t_end:
            break
    return out


def counters(batches: list[FrameBatch]) -> np.ndarray:
    return np.concatenate([b.counter for b in batches]).astype(np.int64)


async def test_frames_arrive_at_the_sample_rate_with_consistent_stamps(rig: Rig):
    assert isinstance(rig.imu, InertialSensor)
    await rig.imu.connect()
    batches = await collect(rig.imu, rig.clock, 20.0)
    c = counters(batches)
    assert np.all(np.diff(c) == 1)
    assert c.size >= 0.95 * 20.0 * FS
    ticks = np.concatenate([b.validity_ticks for b in batches]).astype(np.int64)
    np.testing.assert_array_equal(ticks, c * 100)  # 100 µs ticks at 100 Hz
    host = np.concatenate([b.host_time for b in batches])
    latency = host - rig.sim.true_time(c)
    # the simulated adapter: bursts every burst_s, each holding what was due a latency earlier
    assert latency.min() >= rig.sim.latency_s  # nothing arrives before it was sent and transmitted
    assert latency.max() <= rig.sim.burst_s + rig.sim.latency_s + rig.sim.jitter_s + 1.0 / FS
    # the rate: frames over the arrival span, to within how much the arrival delay varied
    spread = latency.max() - latency.min()
    assert abs((c.size - 1) - FS * (host[-1] - host[0])) <= FS * spread + 1
    s = rig.imu.stats
    assert (s.frames, s.corrupted, s.dropped, s.missing, s.reconnects) == (c.size, 0, 0, 0, 0)
    counts = np.concatenate([b.counts for b in batches])
    assert counts.dtype == np.int32 and counts.shape == (c.size, 6)
    # HNZ sees g, plus the unit's bias (0083 states 13.3 mg: the paper's Table 5)
    assert np.abs(counts[:, 5].mean() / 413184 - (rig.world.gravity + rig.sim.model.bias[5])) < 0.01


async def test_corrupted_bytes_are_counted_and_only_those_frames_are_lost(rig: Rig):
    rig.sim.faults.corrupt_every = 10  # one flipped byte, anywhere, in frames 9, 19, 29, ...
    await rig.imu.connect()
    batches = await collect(rig.imu, rig.clock, 15.0)
    c = counters(batches)
    span = np.arange(c[0], c[-1] + 1)
    lost = np.setdiff1d(span, c)
    np.testing.assert_array_equal(lost, span[span % 10 == 9])  # exactly the corrupted ones
    s = rig.imu.stats
    # the stream may have begun with a corrupted frame, just before the first good one: counted
    # as corrupted, but outside the span of good counters
    lead = s.corrupted - lost.size
    assert lead == 0 or (lead == 1 and (c[0] - 1) % 10 == 9)
    assert s.missing == lost.size and s.dropped == 0
    assert sum(b.corrupted for b in batches) == s.corrupted
    assert s.skipped_bytes == 65 * s.corrupted


async def test_reconnects_after_a_dropped_link_and_counts_the_gap_as_dropped(rig: Rig):
    await rig.imu.connect()
    seen: list[FrameBatch] = []
    resumed = asyncio.Event()
    outage_over = asyncio.Event()

    async def consume() -> None:
        async for b in rig.imu.batches():
            seen.append(b)
            if outage_over.is_set() and b.extra["dropped"] > 0:
                resumed.set()
            if resumed.is_set() and b.counter[-1] > seen_after_resume_target[0]:
                return

    seen_after_resume_target = [2**31]
    task = asyncio.create_task(consume())
    await rig.clock.sleep(3.0)
    rig.sim.faults.drop_link = True
    await rig.clock.sleep(2.0)
    rig.sim.faults.drop_link = False
    outage_over.set()
    await asyncio.wait_for(resumed.wait(), timeout=5.0)  # simulated seconds: reconnect backoff + a burst
    seen_after_resume_target[0] = rig.sim.frames_emitted + 200  # two more clock seconds of stream
    await asyncio.wait_for(task, timeout=5.0)

    c = counters(seen)
    assert np.all(np.diff(c) > 0)
    s = rig.imu.stats
    assert s.reconnects >= 1
    assert s.corrupted == 0
    assert s.dropped == s.missing == (c[-1] - c[0] + 1) - c.size
    assert s.dropped >= 2.0 * FS * 0.9  # at least the time the link was down
    assert rig.sim.connections >= 2


async def test_stalled_link_times_out_naming_instrument_and_url(rig: Rig):
    await rig.imu.connect()
    await collect(rig.imu, rig.clock, 1.0)
    rig.sim.faults.stall = True
    t0 = rig.clock.now()
    with pytest.raises(InstrumentTimeout) as err:
        async for _ in rig.imu.batches():
            pass
    assert "imu" in str(err.value) and rig.sim.url in str(err.value)
    assert err.value.url == rig.sim.url
    assert rig.clock.now() - t0 >= rig.imu.read_timeout
    # recovery: the stream continues, the stalled stretch counted as dropped (sent to nobody)
    rig.sim.faults.stall = False
    batches = await collect(rig.imu, rig.clock, 1.0)
    assert batches and rig.imu.stats.dropped > 0


async def test_connect_fails_cleanly(rig: Rig):
    rig.sim.faults.stall = True
    with pytest.raises(InstrumentTimeout, match="imu"):
        await rig.imu.connect()
    await rig.sim.stop()
    nobody = IMU50("imu2", rig.sim.url, clock=rig.clock)
    with pytest.raises(InstrumentLinkLost) as err:
        await nobody.connect()
    assert "imu2" in str(err.value) and rig.sim.url in str(err.value)


async def test_close_from_another_task_ends_the_stream(rig: Rig):
    await rig.imu.connect()
    got = 0

    async def consume() -> None:
        nonlocal got
        async for b in rig.imu.batches():
            got += len(b)

    task = asyncio.create_task(consume())
    await rig.clock.sleep(1.0)
    await rig.imu.close()
    t_close = asyncio.get_running_loop().time()
    await asyncio.wait_for(task, timeout=2.0)
    assert asyncio.get_running_loop().time() - t_close == 0.0  # woken at once, not after the read timeout
    assert got > 0 and not rig.imu.is_connected


async def test_send_jitter_keeps_every_frame(rig: Rig):
    rig.sim.faults.extra["jitter_s"] = 0.5
    rig.sim.faults.reply_delay_s = 0.2
    await rig.imu.connect()
    batches = await collect(rig.imu, rig.clock, 8.0)
    c = counters(batches)
    assert np.all(np.diff(c) == 1) and rig.imu.stats.dropped == 0
    latency = np.concatenate([b.host_time for b in batches]) - rig.sim.true_time(c)
    assert latency.min() >= 0.2 and latency.max() > 0.4


async def test_streams_with_nobody_listening_and_serves_several_clients(rig: Rig):
    await rig.clock.sleep(2.5)  # frames leave in 1 s bursts: by now those of 2 s have gone to nobody
    assert rig.sim.frames_emitted >= 1.5 * FS and rig.sim.frames_sent == 0
    second = IMU50("imu-b", rig.sim.url, clock=rig.clock)
    await rig.imu.connect()
    await second.connect()
    try:
        a = counters(await collect(rig.imu, rig.clock, 2.0))
        b = counters(await collect(second, rig.clock, 0.5))
        assert a[0] > 1.5 * FS  # the first frames were sent to nobody and lost
        assert np.intersect1d(a, b).size > 0  # both clients get the same stream
    finally:
        await second.close()

"""Recorded sample times against the simulator's true emission times, with 20 ms of arrival jitter.

The frames travel the real path (simulator, loopback socket, transport thread, driver); the jitter
is added to the host arrival times the driver reports, as a busy laptop would delay them. Bytes can
never arrive before they were sent, so the recorded times may lag the truth by the fastest delivery
the path ever achieved (its floor, about 0.5-1 ms in one process here, measured in the same run);
the 20 ms of jitter must add less than 1 ms on top of that.
"""

from __future__ import annotations

import asyncio

import numpy as np
import obspy

from drivers.clock import VirtualClock
from drivers.imu50 import IMU50
from drivers.sim.imu_sim import IMUSimulator
from drivers.sim.world import World
from rig.engine.recorder import Recorder
from rig.sim_rig import sensor_truth


def test_recorded_times_within_1ms_of_the_simulators_truth_under_20ms_jitter(tmp_path):
    async def go():
        # real time (speed 1): host arrival times carry only the real latency plus the injected jitter
        clock = VirtualClock()
        truth = sensor_truth("0083")
        world = World(clock, truth)
        sim = IMUSimulator(world, truth, clock, sample_rate=100.0)
        rng = np.random.default_rng(11)
        await sim.start()
        imu = IMU50("imu", sim.url, None, clock, sample_rate=100.0)
        await imu.connect()
        rec = Recorder(tmp_path, clock, station="I0083", chunk_s=5.0)
        first_counter = None
        floor = np.inf  # fastest delivery seen, before the jitter: true send time to reported arrival
        end = clock.now() + 8.0
        try:
            async for batch in imu.batches():
                if first_counter is None:
                    first_counter = int(batch.counter[0])
                floor = min(floor, float(batch.host_time[-1] - sim.true_time(int(batch.counter[-1]))))
                batch.host_time = batch.host_time + rng.uniform(0.0, 0.020)  # a late, jittery host
                rec.add(batch)
                if rec.due():
                    await rec.flush()
                if clock.now() > end:
                    break
            await rec.close()
        finally:
            await imu.close()
            await sim.stop()
        return sim, first_counter, floor

    sim, first, floor = asyncio.run(go())
    st = obspy.Stream()
    for f in sorted(tmp_path.rglob("*.HJZ.D.*")):
        st += obspy.read(str(f))
    st.merge()
    assert len(st) == 1 and st[0].stats.npts > 600
    n = st[0].stats.npts
    recorded = st[0].stats.starttime.timestamp + np.arange(n) / 100.0
    true = np.asarray(sim.true_time(np.arange(first, first + n)))
    lag = recorded - true
    assert 0.0 <= floor < 2e-3  # a sanity bound on the path itself
    assert np.all(lag >= floor - 1e-6)  # never earlier than physically possible
    assert np.max(lag) - floor < 1e-3, (np.max(lag), floor)

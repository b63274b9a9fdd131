"""Recorded sample times against the simulator's true emission times, with 20 ms of arrival jitter.

The frames travel the simulated rig's path (simulator, in-process socketpair, the same STDBIN codec
and IMU driver) on virtual time, one frame per delivery as a real 100 Hz link hands them over, each
late by the simulator's modelled latency (1 ms plus up to 2 ms, drawn from its seed, on its 0.5 ms
delivery grid). A busy laptop's 20 ms of jitter is added on top to the arrival times the driver
reports. Bytes can never arrive before they were sent, so the recorded times may lag the truth by the
fastest delivery the path achieved before the trace's start was fixed (its floor); the 20 ms of
jitter must add less than 1 ms on top (it adds 0.49 ms here, the same on every machine).

This ran on real time before: the floor was the host's own latency, and it failed on an idle machine
about one run in three (1.0-1.2 ms over the floor) when the deliveries whose jitter happened to be
small were themselves slow.
"""

from __future__ import annotations

import numpy as np
import obspy

from drivers.clock import VirtualClock
from drivers.imu50 import IMU50
from drivers.sim.imu_sim import IMUSimulator
from drivers.sim.world import World
from drivers.virtual_time import run_virtual
from rig.engine.recorder import Recorder
from rig.sim_rig import sensor_truth


def test_recorded_times_within_1ms_of_the_simulators_truth_under_20ms_jitter(tmp_path):
    async def go():
        # on virtual time: arrival times carry the modelled latency plus the injected jitter, nothing
        # of the host's own timing, so the test gives the same figures on any machine
        clock = VirtualClock()
        truth = sensor_truth("0083")
        world = World(clock, truth)
        # deliveries every 0.5 ms: each frame arrives on its own, as on a real 100 Hz link
        sim = IMUSimulator(world, truth, clock, sample_rate=100.0, burst_s=0.0005)
        rng = np.random.default_rng(11)
        await sim.start()
        imu = IMU50("imu", sim.url, None, clock, sample_rate=100.0)
        await imu.connect()
        rec = Recorder(tmp_path, clock, station="I0083", chunk_s=5.0)
        first_counter = None
        floor = np.inf  # fastest delivery seen, before the jitter: true send time to reported arrival
        # the first write fixes the trace's start, and later samples continue it (their distance to a
        # later, better fit goes into their timing quality): the fastest delivery that start can know
        # of is the one seen by then
        floor_at_start = np.inf
        end = clock.now() + 8.0
        try:
            async for batch in imu.batches():
                if first_counter is None:
                    first_counter = int(batch.counter[0])
                floor = min(floor, float(batch.host_time[-1] - sim.true_time(int(batch.counter[-1]))))
                batch.host_time = batch.host_time + rng.uniform(0.0, 0.020)  # a late, jittery host
                rec.add(batch)
                if rec.due():
                    if not np.isfinite(floor_at_start):
                        floor_at_start = floor
                    await rec.flush()
                if clock.now() > end:
                    break
            await rec.close()
        finally:
            await imu.close()
            await sim.stop()
        return sim, first_counter, floor, floor_at_start

    sim, first, floor, floor_at_start = run_virtual(go())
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
    assert np.isfinite(floor_at_start) and floor_at_start >= floor
    assert np.max(lag) - floor_at_start < 1e-3, (np.max(lag), floor_at_start, floor)

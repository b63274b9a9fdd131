"""The TUI's read-only watch of the simulated rig has a world of its own: a run made while it streams
(in the same process, from the same seed) gives the same samples, journal and results as one made
without it."""

from __future__ import annotations

import time

import numpy as np

from drivers.base import CHANNELS
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG
from rig.tui.rig_watch import RigWatch
from tests.test_sim_determinism import _journal, _results, _run, _samples


def test_a_run_beside_the_rig_watch_repeats_to_the_bit(tmp_path):
    alone = _run(tmp_path, "alone")
    watch = RigWatch(DEFAULT_SIM_RIG, DEFAULT_SENSORS, lambda: "0083", lambda: {"HNZ": 400_000.0}, seed=7)
    watch.start()
    try:
        deadline = time.monotonic() + 60
        while watch.live.frames == 0 and time.monotonic() < deadline:
            time.sleep(0.05)  # the watch runs on the wall clock: its first frames come within a second
        assert watch.live.frames > 0, watch.live.connected
        beside = _run(tmp_path, "beside")
        assert watch.active and watch.live.frames > 0
    finally:
        assert watch.stop()
    assert alone.status == beside.status == "completed", (alone.message, beside.message)
    a, b = _samples(alone.run_dir), _samples(beside.run_dir)
    for cha in CHANNELS:
        assert a[cha][0] == b[cha][0] and np.array_equal(a[cha][1], b[cha][1]), cha
    ja, jb = _journal(alone.run_dir), _journal(beside.run_dir)
    # the one difference: two in-process simulators at once are given distinct names (sim://imu-sim-2)
    ca, cb = (next(e for e in j if e["event"] == "connected").pop("instruments") for j in (ja, jb))
    assert set(ca) == set(cb) and ca != cb
    assert ja == jb
    assert _results(alone.run_dir) == _results(beside.run_dir)
    assert watch.live.connected == {name: "closed" for name in watch.live.connected}

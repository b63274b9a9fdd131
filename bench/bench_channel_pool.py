"""Six channels of a simulated day through the Allan deviation: one thread, two threads, two processes.

Why the engine analyses channels on worker processes (rig/engine/channel_pool.py) and not threads.

    .venv/bin/python bench/bench_channel_pool.py             # 6 channels x 8.64 M samples (a day at 100 Hz)
    .venv/bin/python bench/bench_channel_pool.py --hours 6
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from analysis.allan import allan_deviation
from rig.engine import channel_pool


def _channel(seed: int, n: int) -> np.ndarray:
    # integer counts like a gyro at rest: white noise of 30 counts around the earth rate's 14
    return np.rint(np.random.default_rng(seed).standard_normal(n) * 30 + 14)


def _allan_of(seed: int, n: int) -> float:
    return allan_deviation(_channel(seed, n), 100.0).adev[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hours", type=float, default=24.0)
    n = int(ap.parse_args().hours * 3600 * 100)
    jobs = [(seed, n) for seed in range(6)]
    channel_pool.map_channels(int, [(0,), (0,)])  # start the workers outside the timing
    timings = {}
    t = time.perf_counter()
    one = [_allan_of(*j) for j in jobs]
    timings["one thread"] = time.perf_counter() - t
    t = time.perf_counter()
    with ThreadPoolExecutor(2) as pool:
        two = list(pool.map(lambda j: _allan_of(*j), jobs))
    timings["two threads"] = time.perf_counter() - t
    t = time.perf_counter()
    procs = channel_pool.map_channels(_allan_of, jobs)
    timings["two processes"] = time.perf_counter() - t
    assert one == two == procs, "the results differ"
    for what, s in timings.items():
        print(f"{what:14s} {s:6.2f} s  ({timings['one thread'] / s:.2f}x)")


if __name__ == "__main__":
    main()

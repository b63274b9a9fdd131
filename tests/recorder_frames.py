"""IMU frame batches as a driver delivers them, for the recorder and repair tests."""

from __future__ import annotations

import numpy as np

from drivers.base import FrameBatch

FS = 100.0


def frames(counter0: int, n: int, t_power_up: float, rng, jitter: float = 0.0, per_batch: int = 10):
    """Batches as a driver would deliver them; host time = emission of the batch's last frame + delay."""
    out = []
    for b0 in range(0, n, per_batch):
        c = np.arange(counter0 + b0, counter0 + min(n, b0 + per_batch), dtype=np.int64)
        ticks = (c * 100).astype(np.uint32)  # 100 Hz -> 100 ticks of 100 µs per frame
        counts = np.stack([c * (k + 1) % 1000 - 500 for k in range(6)], axis=1).astype(np.int32)
        arrival = t_power_up + c[-1] / FS + rng.uniform(0.0, jitter)
        out.append(FrameBatch(counter=c.astype(np.uint32), validity_ticks=ticks, counts=counts,
                              temperatures=np.full((len(c), 3), 20.0, np.float32),
                              host_time=np.full(len(c), arrival)))
    return out

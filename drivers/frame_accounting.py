"""Dropped-frame accounting: the one rule that turns IMU frame counters into missing, corrupted-explained
and dropped frames. The IMU driver keeps one for its link; the recorder keeps the run's, from the batches
it records, and that count is the one the journal, the run summary and the TUI report."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class CounterTracker:
    """Turns frame counters into drop counts across batches (and reconnects).

    A forward jump of ``d`` means ``d - 1`` frames are missing. Some of those the decoder saw and
    rejected (``corrupted``); the rest never arrived: *dropped*. A backwards jump (or a repeat) means
    the unit restarted; it is counted as a reset, not as ~4 billion dropped frames.
    """

    last: int | None = None
    missing: int = 0
    dropped: int = 0
    resets: int = 0
    _credit: int = field(default=0, repr=False)

    def update(self, counter: np.ndarray, corrupted: int = 0) -> tuple[int, int]:
        """Account one batch; returns (missing, dropped) in it."""
        self._credit += corrupted
        if counter.size == 0:
            return 0, 0
        c = counter.astype(np.int64)
        prev = np.concatenate(([c[0] - 1 if self.last is None else self.last], c[:-1]))
        d = (c - prev) & 0xFFFFFFFF
        restart = (d == 0) | (d >= 2**31)
        self.resets += int(np.count_nonzero(restart))
        missing = int((d[~restart] - 1).sum())
        explained = min(missing, self._credit)
        dropped = missing - explained
        self._credit = 0  # corruption not matched by a gap in this batch was garbage, not frames
        self.last = int(c[-1])
        self.missing += missing
        self.dropped += dropped
        return missing, dropped

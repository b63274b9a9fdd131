"""Sample times from the IMU's own counter and validity time, fitted against host arrival times.

Laptop arrival times are poor (the paper kept 100 Hz because of them): bytes arrive late by a
random, always non-negative delay. The IMU's validity time (100 µs ticks since power-up) is
precise, so each frame's time is ``T0 + ticks * 1e-4`` and only the offset ``T0`` is estimated.
Because a delay can never be negative, the best estimate of ``T0`` is the lower envelope:
the minimum of ``arrival - ticks * 1e-4`` over all frames seen. That converges to the true offset
plus the smallest delay seen, whatever the jitter's distribution, where a mean would keep the
average delay as a bias.

How good the fit is shows in its residuals: each batch's own offset candidate minus the fitted
offset. :meth:`TimeBase.spread` estimates how far the minimum may still sit above the true floor
(the spacing of the lowest candidates: for delays from any distribution with a floor, the
smallest exceeds the floor by about one such spacing), and :func:`timing_quality` turns a
residual into the 0-100 timing quality of miniSEED blockette 1001.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel

TICK_S = 1e-4
_WRAP = 2**32
_LOWEST = 10  # candidates kept for the spread of the lower envelope
QUALITY_FULL_S = TICK_S  # a residual of one tick or less is timing quality 100
QUALITY_DB_PER_DECADE = 20  # quality lost per tenfold residual: 1 ms -> 80, 10 ms -> 60, 1 s -> 20
LOCKED_RESIDUAL_S = 1e-3  # "clock locked" (I/O and clock flags bit 5) up to a tenth of a 100 Hz sample


def timing_quality(residual_s: float) -> int:
    """Blockette 1001 timing quality (0-100) of samples whose times are known to ``residual_s``.

    100 at one tick (100 µs) or better, then 20 less per decade: 1 ms 80, 10 ms 60, 100 ms 40,
    1 s 20, 10 s or worse (or unknown: inf/NaN) 0.
    """
    if not np.isfinite(residual_s):
        return 0
    if residual_s <= QUALITY_FULL_S:
        return 100
    q = 100.0 - QUALITY_DB_PER_DECADE * np.log10(residual_s / QUALITY_FULL_S)
    return int(np.clip(np.round(q), 0, 100))


class Unwrapper:
    """Makes a wrapping uint32 counter monotonic (the validity time wraps after ~4.97 days)."""

    def __init__(self) -> None:
        self._last: int | None = None
        self._offset = 0

    def __call__(self, values: np.ndarray) -> np.ndarray:
        v = values.astype(np.int64)
        if v.size == 0:
            return v
        prev = self._last if self._last is not None else int(v[0])
        # a step down by more than half the range is a wrap, not a reordering
        steps = np.diff(np.concatenate(([prev], v)))
        wraps = np.cumsum(steps < -_WRAP // 2) * _WRAP
        out = v + self._offset + wraps
        self._offset += int(wraps[-1])
        self._last = int(v[-1])
        return out


class TimeBaseState(BaseModel):
    """What a :class:`TimeBase` knows, to be carried across a process's death (the recorder's tail file)."""

    offset: float | None = None
    lowest: list[float] = []
    observations: int = 0


class TimeBase:
    """Estimates the offset between device ticks and clock time from (ticks, arrival) pairs."""

    def __init__(self, state: TimeBaseState | None = None) -> None:
        state = state or TimeBaseState()
        self._offset: float | None = state.offset
        self._lowest = np.array(state.lowest, dtype=np.float64)
        self.observations = state.observations

    def state(self) -> TimeBaseState:
        """What the fit knows now; ``TimeBase(state)`` continues from it exactly."""
        return TimeBaseState(offset=self._offset, lowest=[float(x) for x in self._lowest],
                             observations=self.observations)

    def observe(self, ticks: np.ndarray, arrival: np.ndarray) -> float | None:
        """Add frames: their unwrapped ticks and host arrival times (clock seconds).

        Returns this batch's own offset candidate (None for no frames), whose excess over
        :attr:`offset` is the batch's residual.
        """
        if ticks.size == 0:
            return None
        candidate = float(np.min(np.asarray(arrival, dtype=np.float64) - ticks * TICK_S))
        self.observe_candidate(candidate, int(ticks.size))
        return candidate

    def observe_candidate(self, candidate: float, frames: int) -> None:
        """Add a batch of ``frames`` frames by its offset candidate (what :meth:`observe` found for it)."""
        self._offset = candidate if self._offset is None else min(self._offset, candidate)
        self._lowest = np.sort(np.append(self._lowest, candidate))[:_LOWEST]
        self.observations += frames

    @property
    def spread(self) -> float:
        """How far the fitted offset may still lie above the delays' floor (s); inf before two batches."""
        k = self._lowest.size
        if k < 2:
            return float("inf")
        return float(self._lowest[-1] - self._lowest[0]) / (k - 1)

    @property
    def ready(self) -> bool:
        """True once at least one frame has been seen."""
        return self._offset is not None

    @property
    def offset(self) -> float:
        """``T0``: clock time of tick zero."""
        if self._offset is None:
            raise RuntimeError("no frames observed yet")
        return self._offset

    def times(self, ticks: np.ndarray) -> np.ndarray:
        """Clock times of frames with these unwrapped ticks."""
        return self.offset + ticks * TICK_S

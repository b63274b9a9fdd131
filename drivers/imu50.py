"""IMU50 driver: STDBIN V3 frames from a serial port (or ``socket://`` in simulation) as ``FrameBatch``es.

The unit streams on its own; the driver only listens. Bytes arrive through ``SerialTransport``, are decoded in vectorised batches, and leave as ``FrameBatch``es stamped with the clock time
of their arrival. Frame counters tell dropped frames from corrupted ones; a lost link is reopened
with backoff and the stream continues, the outage showing up as dropped frames.
"""

from __future__ import annotations

from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass

import numpy as np

from drivers.base import FrameBatch, InstrumentLinkLost, InstrumentTimeout
from drivers.clock import Clock, RealClock
from drivers.frame_accounting import CounterTracker
from drivers.link import LinkStatus
from drivers.stdbin import DecodedFrames, StdbinDecoder
from drivers.transport import SerialSettings, SerialTransport, reconnect_with_backoff


@dataclass
class IMUStats:
    """Running totals since ``connect()``."""

    frames: int = 0  # frames delivered
    corrupted: int = 0  # frames received but rejected (checksum, damaged header, cut short)
    dropped: int = 0  # frames missing from the counter sequence that never arrived
    missing: int = 0  # all counter gaps (= corrupted + dropped when every corruption showed a gap)
    skipped_bytes: int = 0  # bytes that belonged to no valid frame
    reconnects: int = 0
    counter_resets: int = 0  # the counter went backwards: the unit restarted


class IMU50:
    """An iXblue IMU50 streaming raw counts and temperatures in STDBIN V3 frames.

    ``read_timeout`` (seconds of the event loop's time): ``batches()`` raises ``InstrumentTimeout``
    when no valid frame arrived for that long.
    ``decoder_factory`` makes the frame codec (``StdbinDecoder`` for raw counts; e.g.
    ``lambda: StdbinFloatDecoder(nominal)`` for a unit sending the standard float blocks).
    """

    def __init__(
        self,
        name: str,
        url: str,
        settings: SerialSettings | None = None,
        clock: Clock | None = None,
        sample_rate: float = 100.0,
        read_timeout: float = 2.0,
        *,
        decoder_factory: Callable[[], StdbinDecoder] = StdbinDecoder,
        reconnect_attempts: int = 6,
    ) -> None:
        self.name = name
        self.url = url
        self.settings = settings or SerialSettings()
        self.clock = clock or RealClock()
        self.sample_rate = float(sample_rate)
        self.read_timeout = float(read_timeout)
        self.reconnect_attempts = reconnect_attempts
        self._decoder_factory = decoder_factory
        self._decoder = decoder_factory()
        self._transport = SerialTransport(url, self.settings, name=name, clock=self.clock)
        self._tracker = CounterTracker()
        self._pending: list[FrameBatch] = []
        self._undelivered = 0  # corrupted frames not yet reported in a delivered batch
        self._closed = True
        self.stats = IMUStats()
        self.link = LinkStatus(name, url, self.clock)

    # ------------------------------------------------------------------ lifecycle
    @property
    def is_connected(self) -> bool:
        return not self._closed and self._transport.is_open

    async def connect(self) -> None:
        """Open the port and wait for the first valid frame (the unit is alive and speaks STDBIN)."""
        self._closed = False
        self.stats = IMUStats()
        self._tracker = CounterTracker()
        self._undelivered = 0
        self._decoder = self._decoder_factory()
        self._pending.clear()
        await self._transport.open()
        try:
            while not self._pending:
                batch = await self._next_batch()
                if len(batch):
                    self._pending.append(batch)
        except BaseException:
            await self.close()
            raise

    async def close(self) -> None:
        """Close the port; safe to call twice. A running ``batches()`` ends."""
        self._closed = True
        await self._transport.close()

    async def __aenter__(self) -> IMU50:
        await self.connect()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    # ------------------------------------------------------------------ streaming
    async def batches(self) -> AsyncIterator[FrameBatch]:
        """Decoded frames as they arrive; reconnects after a lost link, raises on a silent one.

        Raises ``InstrumentTimeout`` if no valid frame arrives within ``read_timeout``, and
        ``InstrumentLinkLost`` if reconnecting fails. Ends quietly after ``close()``.
        """
        if self._closed:
            raise InstrumentLinkLost(self.name, self.url, "not connected (call connect() first)")
        while self._pending:
            yield self._pending.pop(0)
        while not self._closed:
            try:
                batch = await self._next_batch()
            except (InstrumentLinkLost, InstrumentTimeout):
                if self._closed:  # close() from another task ends the stream, it is not a fault
                    return
                raise
            if len(batch):
                yield batch

    async def _next_batch(self) -> FrameBatch:
        """Read until at least one valid frame decodes (or the link is lost and re-established)."""
        timeout = self.read_timeout
        deadline = self.clock.monotonic() + timeout
        while True:
            remaining = deadline - self.clock.monotonic()
            if remaining <= 0:
                raise self._timeout(timeout)
            try:
                data = await self._transport.read_some(remaining)
            except InstrumentTimeout:
                raise self._timeout(timeout) from None
            except InstrumentLinkLost as exc:
                if self._closed:
                    raise
                self.link.lost(exc.detail)
                await self._reconnect()
                # a reconnect that worked restarts the wait: the unit had no chance to send yet
                deadline = self.clock.monotonic() + timeout
                continue
            arrived = self.clock.now()
            decoded = self._decoder.feed(data)
            batch = self._account(decoded, arrived)
            if len(batch):
                return batch

    async def _reconnect(self) -> None:
        # a partial frame cut by the outage: reported with the next frames, whose counter gap it explains
        lost = self._decoder.reset()
        self.stats.corrupted += lost
        self._undelivered += lost
        await reconnect_with_backoff(self._transport, attempts=self.reconnect_attempts, link=self.link)
        self.stats.reconnects += 1

    def _timeout(self, timeout: float) -> InstrumentTimeout:
        return InstrumentTimeout(self.name, self.url, f"no valid IMU frame within {timeout:g} s")

    def _account(self, d: DecodedFrames, arrived: float) -> FrameBatch:
        # Corruption seen without good frames (a damaged read, a frame cut by a reconnect) goes out with
        # the next delivered batch: whoever counts frames from the batches (the recorder) then has the
        # same corrupted frames, and so the same dropped ones, as this driver.
        self._undelivered += d.corrupted
        corrupted = self._undelivered if len(d) else 0
        self._undelivered -= corrupted
        missing, dropped = self._tracker.update(d.counter, corrupted)
        s = self.stats
        s.frames += len(d)
        s.corrupted += d.corrupted
        s.skipped_bytes += d.skipped_bytes
        s.missing = self._tracker.missing
        s.dropped = self._tracker.dropped
        s.counter_resets = self._tracker.resets
        return FrameBatch(
            counter=d.counter,
            validity_ticks=d.validity_ticks,
            counts=d.counts,
            temperatures=d.temperatures,
            host_time=np.full(len(d), arrived, dtype=np.float64),
            corrupted=corrupted,
            extra={
                "missing": float(missing),
                "dropped": float(dropped),
                "skipped_bytes": float(d.skipped_bytes),
            },
        )

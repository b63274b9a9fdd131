"""Gossen Metrawatt METRAHIT 2x multimeter with a temperature probe: the driver.

The byte format sits behind a :class:`MultimeterCodec`, so the driver does not care whether the
meter streams by itself (send mode, :class:`SendModeCodec`, the default) or has to be polled
(:class:`BD232Codec`); a third codec (the newer meters' ASCII protocol) can be added the same way.
The codecs live in :mod:`drivers.metrahit.send_mode` and :mod:`drivers.metrahit.bd232`.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
from collections.abc import Callable

from drivers.backoff import retry_with_backoff
from drivers.base import InstrumentError, InstrumentLinkLost, InstrumentTimeout, TemperatureReading
from drivers.clock import Clock, RealClock
from drivers.link import LinkStatus
from drivers.metrahit.bd232 import BD232Codec
from drivers.metrahit.reading import MeterReading, MultimeterCodec
from drivers.metrahit.send_mode import SendModeCodec
from drivers.transport import SerialSettings, SerialTransport

CODECS = {"send_mode": SendModeCodec, "bd232": BD232Codec}


def make_codec(codec: str | MultimeterCodec) -> MultimeterCodec:
    """A codec by name (``send_mode``, ``bd232``) or the codec itself."""
    if not isinstance(codec, str):
        return codec
    try:
        return CODECS[codec]()
    except KeyError:
        raise KeyError(f"unknown multimeter codec {codec!r}; known: {', '.join(CODECS)}") from None


class Metrahit:
    """A :class:`~drivers.base.Thermometer`: a METRAHIT with a temperature probe.

    A background task reads the port (or polls, for a polled codec) and keeps the latest
    temperature; :meth:`read_temperature` returns it if it is at most ``timeout`` clock seconds old,
    otherwise waits up to ``timeout`` for a new one. A lost link is reopened with backoff, for as
    long as the driver is connected.
    """

    def __init__(
        self,
        name: str,
        url: str,
        settings: SerialSettings | None = None,
        clock: Clock | None = None,
        codec: str | MultimeterCodec = "send_mode",
        timeout: float = 3.0,
        *,
        poll_interval: float = 1.0,
    ) -> None:
        self.name = name
        self.url = url
        self.codec = make_codec(codec)
        self.clock = clock or RealClock()
        self.timeout = timeout
        self.poll_interval = poll_interval
        self.latest: TemperatureReading | None = None
        self.last_reading: MeterReading | None = None  # of any function
        self.readings = 0
        self.reconnects = 0
        self.link_errors = 0
        self._transport = SerialTransport(url, settings or self.codec.settings, name=name, clock=self.clock)
        self._task: asyncio.Task[None] | None = None
        self._closing = False
        self._new = asyncio.Event()
        self.link = LinkStatus(name, url, self.clock)

    @property
    def corrupted(self) -> int:
        """Damaged messages skipped so far."""
        return self.codec.corrupted

    async def connect(self) -> None:
        """Open the port, start reading, and wait for the first temperature."""
        await self._transport.open()
        self._task = asyncio.create_task(self._run(), name=f"{self.name}-reader")
        try:
            await self.read_temperature()
        except BaseException:
            await self.close()  # leave nothing running behind a failed connect
            raise

    async def close(self) -> None:
        """Stop reading and close the port; safe to call twice."""
        task, self._task = self._task, None
        self._closing = True
        if task is not None:
            # Python 3.11's wait_for can swallow a cancel that lands as its inner wait completes
            # (the stream wakes it many times a second), so cancel until the task is really done.
            while not task.done():
                task.cancel()
                await asyncio.wait({task}, timeout=0.05)
            with contextlib.suppress(asyncio.CancelledError, Exception):
                task.result()
        await self._transport.close()
        self._closing = False

    async def read_temperature(self) -> TemperatureReading:
        """The latest reading if fresh, else the next one; ``InstrumentTimeout`` if none comes."""
        latest = self.latest
        if latest is not None and self.clock.now() - latest.ts <= self.timeout:
            return latest
        if self._task is None:
            raise InstrumentLinkLost(self.name, self.url, "not connected")
        loop = asyncio.get_running_loop()
        deadline = loop.time() + self.timeout
        while True:
            self._new.clear()
            latest = self.latest
            if latest is not None and self.clock.now() - latest.ts <= self.timeout:
                return latest
            if self._task.done():
                exc = self._task.exception()
                raise InstrumentError(self.name, self.url, f"reader stopped: {exc}")
            remaining = deadline - loop.time()
            if remaining <= 0:
                raise InstrumentTimeout(self.name, self.url, self._timeout_detail())
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(remaining):  # not wait_for: it can swallow a cancel on 3.11
                    await self._new.wait()

    def _timeout_detail(self) -> str:
        last = self.last_reading
        if last is not None and not last.is_temperature:
            return (
                f"no temperature within {self.timeout:g} s: the meter measures function 0x{last.function:02X}"
            )
        if last is not None and last.overload:
            return f"no temperature within {self.timeout:g} s: the meter shows overload (probe open?)"
        return f"no fresh temperature reading within {self.timeout:g} s"

    # ------------------------------------------------------------ background reading
    def _accept(self, readings: list[MeterReading]) -> None:
        now = self.clock.now()
        for r in readings:
            self.last_reading = r
            if r.is_temperature and r.value is not None and math.isfinite(r.value):
                self.latest = TemperatureReading(now, r.value)
                self.readings += 1
                self._new.set()

    async def _run(self) -> None:
        hello = getattr(self.codec, "hello", None)
        need_hello = hello is not None
        while not self._closing:
            try:
                if not self._transport.is_open:
                    await self._reopen()
                    need_hello = hello is not None
                if need_hello and hello is not None:
                    # wakes a polled meter and reports its model; answered or not, go on polling
                    with contextlib.suppress(InstrumentTimeout):
                        await self._ask(hello(), lambda _: getattr(self.codec, "model", None) is not None)
                    need_hello = False
                request = self.codec.request()
                if request is None:
                    data = await self._transport.read_some(self.timeout)
                    self._accept(self.codec.feed(data))
                else:
                    await self._ask(request, bool)
                    await self.clock.sleep(self.poll_interval)
            except InstrumentTimeout:
                continue  # silence is reported by read_temperature, not here
            except InstrumentLinkLost as exc:
                self.link_errors += 1
                self.link.lost(exc.detail)
                await self._transport.close()

    async def _ask(self, request: bytes, done: Callable[[list[MeterReading]], bool]) -> None:
        """Send ``request`` and feed replies to the codec until ``done(readings)`` or the timeout."""
        self._transport.discard_input()
        await self._transport.write(request)
        loop = asyncio.get_running_loop()
        deadline = loop.time() + self.timeout
        while True:
            readings = self.codec.feed(await self._transport.read_some(max(deadline - loop.time(), 1e-6)))
            self._accept(readings)
            if done(readings):
                return

    async def _reopen(self) -> None:
        # Keep trying for as long as the driver is connected; back off up to 5 s (clock).
        await retry_with_backoff(self._transport.open, self.clock, attempts=None, link=self.link)
        self.codec.reset()
        self.reconnects += 1

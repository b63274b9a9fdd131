"""Byte transports opened from a URL, for asyncio drivers.

pyserial opens every kind of port we use (``/dev/ttyUSB0``, ``socket://``, ``rfc2217://``, a pty
path, ``spy://``) but blocks; a reader thread per port moves incoming bytes into the event loop, and
writes run in a worker thread, so nothing blocks the loop. An in-process simulator's port
(``sim://NAME``, :mod:`drivers.inproc`) never blocks, so it is read with ``add_reader`` and written
inline: no thread, so nothing moves behind the back of a virtual-time loop. Timeouts run on the
event loop's time: real seconds on a real rig, simulated seconds on a virtual-time loop.
"""

from __future__ import annotations

import asyncio
import threading
from dataclasses import dataclass

import serial

from drivers.backoff import retry_with_backoff
from drivers.base import InstrumentLinkLost, InstrumentTimeout
from drivers.clock import Clock, RealClock
from drivers.inproc import SCHEME as INPROC_SCHEME
from drivers.link import LinkStatus

if "drivers.urlhandler" not in serial.protocol_handler_packages:
    # pyserial looks up ``sim://`` as ``drivers.urlhandler.protocol_sim`` (so pymodbus' serial
    # client, which opens its port through pyserial too, reaches in-process simulators as well)
    serial.protocol_handler_packages.append("drivers.urlhandler")


@dataclass(frozen=True)
class SerialSettings:
    """Line settings; ignored by ``socket://`` but kept so the same config drives a real port."""

    baudrate: int = 115200
    bytesize: int = 8
    parity: str = "N"
    stopbits: float = 1
    dtr: bool | None = None
    rts: bool | None = None


class SerialTransport:
    """An open byte stream to one instrument, with async reads and writes."""

    def __init__(
        self,
        url: str,
        settings: SerialSettings | None = None,
        *,
        name: str = "instrument",
        clock: Clock | None = None,
        read_chunk: int = 65536,
        max_buffer: int = 32 << 20,
    ) -> None:
        self.url = url
        self.max_buffer = max_buffer
        self.overflowed = 0  # bytes dropped because nobody read them in time
        self.settings = settings or SerialSettings()
        self.name = name
        self.clock = clock or RealClock()
        self._read_chunk = read_chunk
        self._port: serial.SerialBase | None = None
        self._thread: threading.Thread | None = None
        self._buffer = bytearray()
        self._data_event = asyncio.Event()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._error: BaseException | None = None
        self._stop = threading.Event()

    @property
    def is_open(self) -> bool:
        """True while the port is open and its reader has not failed."""
        return self._port is not None and self._error is None

    @property
    def in_process(self) -> bool:
        """True for an in-process simulator's port (read on the loop, no thread)."""
        return self.url.startswith(INPROC_SCHEME)

    async def open(self) -> None:
        """Open the port (in a worker thread: opening a socket can block)."""
        await self.close()
        self._loop = asyncio.get_running_loop()
        self._error = None
        self._stop.clear()
        self._buffer.clear()
        try:
            if self.in_process:
                port = self._open_port()
            else:
                port = await asyncio.to_thread(self._open_port)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise InstrumentLinkLost(self.name, self.url, f"cannot open: {exc}") from exc
        self._port = port
        if self.in_process:
            port.timeout = 0
            self._loop.add_reader(port.fileno(), self._on_readable)
            return
        self._thread = threading.Thread(target=self._reader, name=f"{self.name}-reader", daemon=True)
        self._thread.start()

    def _on_readable(self) -> None:
        port = self._port
        if port is None:
            return
        try:
            data = port.read(self._read_chunk)
        except serial.SerialException as exc:
            assert self._loop is not None
            self._loop.remove_reader(port.fileno())
            self._fail(exc)
            return
        if data:
            self._feed(data)

    def _open_port(self) -> serial.SerialBase:
        s = self.settings
        port = serial.serial_for_url(self.url, do_not_open=True)
        port.baudrate = s.baudrate
        port.bytesize = s.bytesize
        port.parity = s.parity
        port.stopbits = s.stopbits
        port.timeout = 0.05
        port.write_timeout = 5.0
        if s.dtr is not None:
            port.dtr = s.dtr
        if s.rts is not None:
            port.rts = s.rts
        port.open()
        return port

    def _reader(self) -> None:
        port = self._port
        assert port is not None and self._loop is not None
        while not self._stop.is_set():
            try:
                data = port.read(max(1, min(self._read_chunk, port.in_waiting or 1)))
            except Exception as exc:  # pyserial raises SerialException, OSError, TypeError on close
                if not self._stop.is_set():
                    self._loop.call_soon_threadsafe(self._fail, exc)
                return
            if data:
                if self.url.startswith("socket://"):
                    data += self._drain_socket(port)
                self._loop.call_soon_threadsafe(self._feed, data)
            elif self.url.startswith("socket://") and not self._socket_alive(port):
                if not self._stop.is_set():
                    self._loop.call_soon_threadsafe(self._fail, ConnectionError("connection closed by peer"))
                return

    def _drain_socket(self, port: serial.SerialBase) -> bytes:
        # pyserial's socket:// in_waiting is only 0 or 1 (a select poll), so the read above got a
        # single byte; take what the kernel already holds, without blocking, or a streaming
        # instrument (the IMU, 6.5 kB/s and more) cannot be kept up with.
        sock = getattr(port, "_socket", None)
        if sock is None:
            return b""
        import socket

        try:
            return sock.recv(self._read_chunk, socket.MSG_DONTWAIT)
        except OSError:  # nothing more (BlockingIOError) or a failure the next read() reports
            return b""

    @staticmethod
    def _socket_alive(port: serial.SerialBase) -> bool:
        # pyserial's socket:// read returns b"" both on timeout and after the peer closed; a
        # zero-byte non-blocking recv tells them apart.
        sock = getattr(port, "_socket", None)
        if sock is None:
            return False
        try:
            import socket

            peek = sock.recv(1, socket.MSG_PEEK | socket.MSG_DONTWAIT)
        except BlockingIOError:
            return True
        except OSError:
            return False
        return bool(peek)

    def _feed(self, data: bytes) -> None:
        self._buffer.extend(data)
        excess = len(self._buffer) - self.max_buffer
        if excess > 0:
            # a streaming instrument nobody reads (a stuck consumer) must not eat the machine's
            # memory: the oldest bytes go, and the decoder sees the cut as a gap
            del self._buffer[:excess]
            self.overflowed += excess
        self._data_event.set()

    def _fail(self, exc: BaseException) -> None:
        self._error = exc
        self._data_event.set()

    def _raise_if_failed(self) -> None:
        if self._error is not None:
            raise InstrumentLinkLost(self.name, self.url, f"link lost: {self._error}")
        if self._port is None:
            raise InstrumentLinkLost(self.name, self.url, "not connected")

    async def _wait_data(self, deadline_real: float, what: str) -> None:
        loop = asyncio.get_running_loop()
        remaining = deadline_real - loop.time()
        if remaining <= 0:
            raise InstrumentTimeout(self.name, self.url, f"timeout waiting for {what}")
        self._data_event.clear()
        try:
            # asyncio.timeout, not wait_for: on 3.11 wait_for can swallow a cancel that arrives as the
            # inner wait completes, and this wait completes many times a second on a streaming link
            async with asyncio.timeout(remaining):
                await self._data_event.wait()
        except TimeoutError:
            raise InstrumentTimeout(self.name, self.url, f"timeout waiting for {what}") from None

    async def read_some(self, timeout: float) -> bytes:
        """Whatever bytes are available, waiting up to ``timeout`` clock seconds for the first."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        while not self._buffer:
            self._raise_if_failed()
            await self._wait_data(deadline, "data")
        data = bytes(self._buffer)
        self._buffer.clear()
        return data

    async def read_until(self, terminator: bytes, timeout: float) -> bytes:
        """One message ending in ``terminator`` (included), within ``timeout`` clock seconds."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        while True:
            idx = self._buffer.find(terminator)
            if idx >= 0:
                end = idx + len(terminator)
                msg = bytes(self._buffer[:end])
                del self._buffer[:end]
                return msg
            self._raise_if_failed()
            await self._wait_data(deadline, f"a reply ending in {terminator!r}")

    def discard_input(self) -> None:
        """Drop bytes received so far (before a new exchange)."""
        self._buffer.clear()

    async def write(self, data: bytes) -> None:
        """Send ``data`` (in a worker thread; inline to an in-process simulator)."""
        self._raise_if_failed()
        port = self._port
        assert port is not None
        try:
            if self.in_process:
                view = memoryview(data)
                while view:
                    sent = port.write(view)
                    view = view[sent:]
                    if view:
                        await asyncio.sleep(0)  # the simulator is on this loop: let it read
            else:
                await asyncio.to_thread(port.write, data)
        except (serial.SerialException, OSError) as exc:
            self._error = exc
            raise InstrumentLinkLost(self.name, self.url, f"write failed: {exc}") from exc

    def _close_port(self, port: serial.SerialBase) -> None:
        sock = getattr(port, "_socket", None) if self.url.startswith("socket://") else None
        if sock is not None:
            # pyserial's socket:// close() sleeps 0.3 s of real time "to give the server time";
            # at simulation speed 100 that is a 30 s outage per reconnect. Close it ourselves.
            import socket

            try:
                sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            sock.close()
            port._socket = None
            port.is_open = False
        port.close()

    async def close(self) -> None:
        """Stop the reader and close the port; safe to call twice."""
        self._stop.set()
        port, self._port = self._port, None
        self._data_event.set()  # a reader waiting in another task wakes and sees "not connected"
        if port is not None and self.in_process:
            if port.is_open and self._loop is not None:
                self._loop.remove_reader(port.fileno())
            port.close()
        elif port is not None:
            await asyncio.to_thread(self._close_port, port)
        thread, self._thread = self._thread, None
        if thread is not None:
            await asyncio.to_thread(thread.join, 1.0)


async def reconnect_with_backoff(
    transport: SerialTransport,
    *,
    attempts: int = 6,
    first_delay: float = 0.2,
    max_delay: float = 5.0,
    link: LinkStatus | None = None,
) -> None:
    """Reopen ``transport``, waiting first_delay, 2x, 4x ... (clock seconds) between tries; ``link``
    (the driver's) is told when it works again."""
    try:
        await retry_with_backoff(transport.open, transport.clock, attempts=attempts, first_delay=first_delay,
                                 max_delay=max_delay, link=link)
    except InstrumentLinkLost as exc:
        raise InstrumentLinkLost(transport.name, transport.url,
                                 f"gave up reconnecting after {attempts} tries: {exc}") from None

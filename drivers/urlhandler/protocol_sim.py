"""pyserial port for ``sim://NAME``: an in-process simulator (see :mod:`drivers.inproc`).

pyserial finds URL handlers as ``protocol_<scheme>`` modules in the packages listed in
``serial.protocol_handler_packages``; :mod:`drivers.transport` adds this package there. The port is
a non-blocking Unix socket with a ``fileno()``, so asyncio (our transport, pymodbus' serial
transport) reads it with ``add_reader`` and no thread. Line settings are accepted and ignored, as
by pyserial's ``socket://`` handler.
"""

from __future__ import annotations

import fcntl
import select
import socket
import struct
import termios

from serial.serialutil import PortNotOpenError, SerialBase, SerialException

from drivers import inproc


class Serial(SerialBase):
    """A serial port whose far end is a simulator in this process."""

    is_open: bool  # set by SerialBase.__init__; declared for the type checker, pyserial has no stubs

    def open(self) -> None:
        if self._port is None:
            raise SerialException("Port must be configured before it can be used.")
        if self.is_open:
            raise SerialException("Port is already open.")
        try:
            self._socket: socket.socket | None = inproc.connect(self.portstr or "")
        except OSError as exc:
            raise SerialException(f"could not open port {self.portstr}: {exc}") from None
        self.is_open = True

    def _reconfigure_port(self) -> None:
        """Line settings mean nothing on an in-process link."""

    def close(self) -> None:
        sock, self._socket = getattr(self, "_socket", None), None
        if sock is not None:
            sock.close()
        self.is_open = False

    def _sock(self) -> socket.socket:
        sock = getattr(self, "_socket", None)
        if not self.is_open or sock is None:
            raise PortNotOpenError()
        return sock

    def fileno(self) -> int:
        return self._sock().fileno()

    @property
    def in_waiting(self) -> int:
        buf = fcntl.ioctl(self._sock().fileno(), termios.FIONREAD, b"\0\0\0\0")
        return int(struct.unpack("i", buf)[0])

    def read(self, size: int = 1) -> bytes:
        sock = self._sock()
        if self._timeout is not None and self._timeout > 0:
            select.select([sock], [], [], self._timeout)
        try:
            data = sock.recv(size)
        except (BlockingIOError, InterruptedError):
            return b""
        except OSError as exc:
            raise SerialException(f"read failed: {exc}") from None
        if not data:
            raise SerialException("connection closed by the simulator")
        return data

    def write(self, data: bytes) -> int:
        sock = self._sock()
        try:
            return sock.send(bytes(data))
        except (BlockingIOError, InterruptedError):
            return 0
        except OSError as exc:
            raise SerialException(f"write failed: {exc}") from None

    def reset_input_buffer(self) -> None:
        sock = self._sock()
        while True:
            try:
                if not sock.recv(65536):
                    return
            except OSError:
                return

    def reset_output_buffer(self) -> None:
        """Nothing is buffered on our side."""

    def _update_break_state(self) -> None:
        """No break condition on an in-process link."""

    def _update_rts_state(self) -> None:
        """Modem lines are accepted and ignored."""

    def _update_dtr_state(self) -> None:
        """Modem lines are accepted and ignored."""

    @property
    def cts(self) -> bool:
        return True

    @property
    def dsr(self) -> bool:
        return True

    @property
    def ri(self) -> bool:
        return False

    @property
    def cd(self) -> bool:
        return True

"""Step-table driver speaking the Zaber ASCII subset, positions in micrometres.

Every command carries a message id (0..99) so that a reply that arrives late, after a timeout, is
recognised as stale and skipped instead of being taken for the answer to the next command. Replies
are parsed into :class:`ZaberReply`; ``RJ`` becomes :class:`InstrumentRejected` with the reason.
Commands that are safe to repeat (queries, ``home``, ``stop``, ``move abs``) are repeated after a
timeout, a garbled reply or a lost link; ``move rel`` is not, because a repeat would move twice.
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass

from drivers.base import InstrumentError, InstrumentLinkLost, InstrumentRejected, InstrumentTimeout
from drivers.clock import Clock, RealClock
from drivers.link import LinkStatus
from drivers.transport import SerialSettings, SerialTransport, reconnect_with_backoff

DEFAULT_SETTINGS = SerialSettings(baudrate=115200, bytesize=8, parity="N", stopbits=1)


@dataclass(frozen=True)
class ZaberReply:
    """One ``@`` reply line."""

    device: int
    axis: int
    message_id: int | None
    flag: str  # "OK" or "RJ"
    status: str  # "BUSY" or "IDLE"
    warning: str  # "--" or the highest-priority warning code, e.g. "WR"
    data: str

    @property
    def ok(self) -> bool:
        return self.flag == "OK"

    @property
    def busy(self) -> bool:
        return self.status == "BUSY"


def checksum(body: bytes) -> int:
    """Zaber's ``:CC``: two's complement of the byte sum of what sits between marker and ``:``."""
    return (-sum(body)) & 0xFF


def format_command(
    device: int, axis: int, command: str, message_id: int | None = None, with_checksum: bool = False
) -> bytes:
    """``/1 1 [id] command[:CC]\\n``."""
    parts = [str(device), str(axis)]
    if message_id is not None:
        parts.append(str(message_id))
    if command:
        parts.append(command)
    body = " ".join(parts)
    if with_checksum:
        body += f":{checksum(body.encode('ascii')):02X}"
    return f"/{body}\n".encode("ascii")


def parse_reply(line: bytes) -> ZaberReply:
    """Parse one reply line (with or without ``\\r\\n``); ``ValueError`` if it is not a valid reply."""
    try:
        text = line.decode("ascii").strip("\r\n")
    except UnicodeDecodeError as exc:
        raise ValueError(f"non-ASCII bytes in reply {line!r}") from exc
    if not text.startswith("@"):
        raise ValueError(f"not a reply: {text!r}")
    body = text[1:]
    if ":" in body:
        body, cc = body.rsplit(":", 1)
        if len(cc) != 2 or (sum(body.encode("ascii")) + int(cc, 16)) & 0xFF:
            raise ValueError(f"bad checksum in reply {text!r}")
    tokens = body.split(" ")
    if len(tokens) >= 7 and tokens[2].isdigit():
        msg_id: int | None = int(tokens[2])
        del tokens[2]
    else:
        msg_id = None
    if len(tokens) < 6:
        raise ValueError(f"short reply {text!r}")
    dev, axis, flag, status, warning = tokens[:5]
    data = " ".join(tokens[5:])
    if not (dev.isdigit() and axis.isdigit()) or flag not in ("OK", "RJ") or status not in ("BUSY", "IDLE"):
        raise ValueError(f"malformed reply {text!r}")
    if warning != "--" and not (len(warning) == 2 and warning.isalpha() and warning.isupper()):
        raise ValueError(f"malformed warning flag in reply {text!r}")
    return ZaberReply(int(dev), int(axis), msg_id, flag, status, warning, data)


class _Garbled(Exception):
    """A reply line arrived but could not be parsed."""


class ZaberTable:
    """A :class:`~drivers.base.StepTable` behind a Zaber-ASCII controller."""

    def __init__(
        self,
        name: str,
        url: str,
        settings: SerialSettings | None = None,
        clock: Clock | None = None,
        device: int = 1,
        axis: int = 1,
        timeout: float = 2.0,
        *,
        use_checksum: bool = False,
        retries: int = 1,
        poll_interval: float = 0.1,
        home_timeout: float = 120.0,
        reconnect_attempts: int = 6,
    ) -> None:
        self.name = name
        self.url = url
        self.clock = clock or RealClock()
        self.device = device
        self.axis = axis
        self.timeout = timeout
        self.use_checksum = use_checksum
        self.retries = retries
        self.poll_interval = poll_interval
        self.home_timeout = home_timeout
        self.reconnect_attempts = reconnect_attempts
        self.corrupted = 0  # garbled reply lines seen
        self.reconnects = 0
        self.last_reply: ZaberReply | None = None
        self._transport = SerialTransport(url, settings or DEFAULT_SETTINGS, name=name, clock=self.clock)
        self._lock = asyncio.Lock()
        self._msg_id = 0
        self._connected = False
        self.link = LinkStatus(name, url, self.clock)

    # ------------------------------------------------------------ Instrument
    async def connect(self) -> None:
        """Open the port and check the controller answers."""
        await self._transport.open()
        self._connected = True
        try:
            await self.command("get pos")
        except BaseException:
            await self.close()  # leave nothing open behind a failed connect
            raise

    async def close(self) -> None:
        """Close the port; safe to call twice."""
        self._connected = False
        await self._transport.close()

    # ------------------------------------------------------------ StepTable
    async def home(self) -> None:
        """Move to the reference position and wait until idle."""
        await self.command("home")
        await self.wait_idle(self.home_timeout)

    async def move_relative(self, micrometres: int) -> None:
        """Start a relative move; ``InstrumentRejected`` (BADDATA) beyond the travel limits."""
        await self.command(f"move rel {int(micrometres)}")

    async def move_absolute(self, micrometres: int) -> None:
        """Start an absolute move; ``InstrumentRejected`` (BADDATA) beyond the travel limits."""
        await self.command(f"move abs {int(micrometres)}")

    async def wait_idle(self, timeout: float) -> None:
        """Poll (every ``poll_interval`` clock seconds) until IDLE, at most ``timeout`` clock seconds."""
        deadline = self.clock.monotonic() + timeout
        while True:
            reply = await self.command("")
            if not reply.busy:
                return
            if self.clock.monotonic() >= deadline:
                raise InstrumentTimeout(self.name, self.url, f"still BUSY after {timeout:g} s")
            await self.clock.sleep(self.poll_interval)

    async def position(self) -> int:
        """Current position, micrometres."""
        reply = await self.command("get pos")
        try:
            return int(reply.data.split()[0])
        except (ValueError, IndexError):
            raise InstrumentError(self.name, self.url, f"bad position data {reply.data!r}") from None

    async def is_busy(self) -> bool:
        """True while the table moves."""
        return (await self.command("")).busy

    async def stop(self) -> None:
        """Stop any motion now."""
        await self.command("stop")

    # ------------------------------------------------------------ extras
    async def warnings(self, clear: bool = False) -> list[str]:
        """Active warning codes (``WR`` not homed, ``NI`` move interrupted, ...)."""
        reply = await self.command("warnings clear" if clear else "warnings")
        codes = reply.data.split()
        return codes[1:] if codes else []

    async def limits(self) -> tuple[int, int]:
        """Travel limits (min, max), micrometres."""
        lo = await self.command("get limit.min")
        hi = await self.command("get limit.max")
        return int(lo.data), int(hi.data)

    async def command(self, text: str, *, repeatable: bool | None = None) -> ZaberReply:
        """Send one command (``""`` just asks for status) and return its reply.

        ``repeatable`` says whether the command may be sent again after a timeout, a garbled reply
        or a lost link; by default everything but ``move rel`` is.
        """
        if repeatable is None:
            repeatable = not text.startswith("move rel")
        async with self._lock:
            last: InstrumentError | None = None
            for _ in range(1 + max(0, self.retries)):
                sent = False
                try:
                    await self._ensure_open()
                    msg_id = self._next_id()
                    self._transport.discard_input()
                    await self._transport.write(
                        format_command(self.device, self.axis, text, msg_id, self.use_checksum)
                    )
                    sent = True
                    reply = await self._read_reply(msg_id, wait_out_garbage=not repeatable)
                except InstrumentLinkLost as exc:
                    self._connected = False
                    self.link.lost(exc.detail)
                    last = exc
                    if sent and not repeatable:
                        raise InstrumentLinkLost(
                            self.name,
                            self.url,
                            f"link lost after sending {text!r}; not repeated (it would act twice)",
                        ) from exc
                    continue
                except InstrumentTimeout as exc:
                    last = InstrumentTimeout(
                        self.name, self.url, f"no reply to {text or 'status'!r}: {exc.detail}"
                    )
                    if not repeatable:
                        raise last from exc
                    continue
                except _Garbled as exc:
                    last = InstrumentError(
                        self.name, self.url, f"garbled reply to {text or 'status'!r}: {exc}"
                    )
                    if not repeatable:
                        raise last from exc
                    continue
                self.last_reply = reply
                if not reply.ok:
                    raise InstrumentRejected(self.name, self.url, f"{text!r} rejected: {reply.data}")
                return reply
            assert last is not None
            raise last

    # ------------------------------------------------------------ internals
    def _next_id(self) -> int:
        self._msg_id = (self._msg_id + 1) % 100
        return self._msg_id

    async def _ensure_open(self) -> None:
        if self._connected and self._transport.is_open:
            return
        await reconnect_with_backoff(self._transport, attempts=self.reconnect_attempts, link=self.link)
        self.reconnects += 1
        self._connected = True

    async def _read_reply(self, msg_id: int, *, wait_out_garbage: bool) -> ZaberReply:
        """Read lines until the reply with ``msg_id``; skip info/alert lines and stale replies.

        A garbled line is reported at once when the command can be repeated (faster than waiting);
        otherwise reading goes on, in case the garbage was a stale line and our reply still comes.
        """
        deadline = self.clock.monotonic() + self.timeout
        garbled: str | None = None
        while True:
            remaining = deadline - self.clock.monotonic()
            try:
                line = await self._transport.read_until(b"\r\n", max(remaining, 1e-6))
            except InstrumentTimeout:
                if garbled is not None:
                    raise _Garbled(garbled) from None
                raise
            if line[:1] in (b"#", b"!"):
                continue  # info and alert lines are not replies
            try:
                reply = parse_reply(line)
            except ValueError as exc:
                self.corrupted += 1
                if not wait_out_garbage:
                    raise _Garbled(str(exc)) from None
                garbled = str(exc)
                continue
            if reply.device != self.device or reply.axis not in (0, self.axis):
                continue
            if reply.message_id is not None and reply.message_id != msg_id:
                continue  # a late reply to an earlier command
            return reply

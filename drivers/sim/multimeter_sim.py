"""Simulator of the METRAHIT 2x with its temperature probe in the chamber.

In send mode (the default) it streams a 13-byte message every ``interval_s`` clock seconds to every
connected client, unasked, as the real meter does; in BD232 mode it answers func 3 (status) and
func 8 (one measurement) requests. The temperature is the world's probe reading (chamber + probe
offset + noise). Corruption flips a message-ID bit, which is what a bit error in send mode does to
the framing (the payload nibbles carry no checksum).
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Literal

from drivers.clock import Clock
from drivers.metrahit.bd232 import decode_bd232_wire, encode_bd232_reply
from drivers.metrahit.reading import FUNC_TEMPERATURE
from drivers.metrahit.send_mode import SEND_INTERVALS_S, encode_send_mode
from drivers.sim.loopback import LoopbackServer
from drivers.sim.world import FaultPlan, World

if TYPE_CHECKING:
    from drivers.sim.rig_sim import SimSlot

MODEL_29S_SEND = 0x0E  # model code in send mode
MODEL_29S_BIDI = 14  # model code in BD232 func 3 replies
_MAX_CLIENT_BUFFER = 64 * 1024


def interval_code(seconds: float) -> int:
    """The send-interval code closest to ``seconds``."""
    return min(SEND_INTERVALS_S, key=lambda c: abs(SEND_INTERVALS_S[c] - seconds))


class MultimeterSimulator(LoopbackServer):
    """METRAHIT on ``socket://127.0.0.1:PORT``, measuring the world's probe temperature."""

    kind = "multimeter-sim"

    def __init__(
        self,
        world: World,
        clock: Clock | None = None,
        *,
        mode: Literal["send_mode", "bd232"] = "send_mode",
        interval_s: float = 1.0,
        address: int = 15,
        host: str = "127.0.0.1",
        port: int = 0,
        faults: FaultPlan | None = None,
        in_process: bool | None = None,
    ) -> None:
        super().__init__(clock or world.clock, host=host, port=port, faults=faults, in_process=in_process)
        self.world = world
        self.mode = mode
        self.interval_code = interval_code(interval_s)
        self.interval_s = SEND_INTERVALS_S[self.interval_code]
        self.address = address
        self.messages_sent = 0
        self.function = FUNC_TEMPERATURE  # tests may turn the rotary switch
        self.overload = False  # tests may open the probe
        self._clients: set[asyncio.StreamWriter] = set()
        self._stream: asyncio.Task[None] | None = None

    async def on_start(self) -> None:
        if self.mode == "send_mode":
            self._stream = asyncio.create_task(self._stream_forever(), name="multimeter-stream")

    async def on_stop(self) -> None:
        await self.cancel_task(self._stream)
        self._stream = None

    def _reading_c(self) -> float | None:
        return None if self.overload else self.world.probe_c()

    # ------------------------------------------------------------ send mode
    async def handle(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        if self.mode == "bd232":
            await self._serve_bd232(reader, writer)
            return
        self._clients.add(writer)
        try:
            while await reader.read(1024):
                pass  # a send-mode meter ignores what it is sent
        finally:
            self._clients.discard(writer)

    async def _stream_forever(self) -> None:
        next_t = self.clock.now()
        while True:
            await self.clock.sleep_until(next_t)
            # messages are made even with nobody listening: the meter does not know
            msg = encode_send_mode(
                self._reading_c(),
                model=MODEL_29S_SEND,
                interval_code=self.interval_code,
                function=self.function,
            )
            if not self.stalled() and self._clients:
                await self.reply_delay()
                msg = self.maybe_corrupt(msg, mask=0x20)
                for writer in list(self._clients):
                    # a client that does not read loses messages, as it would on a serial line
                    if writer.transport.get_write_buffer_size() > _MAX_CLIENT_BUFFER:
                        continue
                    with contextlib.suppress(ConnectionError, RuntimeError):
                        writer.write(msg)
                self.messages_sent += 1
            # a late loop does not make the meter burst: schedule from now if behind
            next_t = max(next_t + self.interval_s, self.clock.now())

    # ------------------------------------------------------------ BD232
    async def _serve_bd232(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        while True:
            wire = await reader.readexactly(42)
            logical = decode_bd232_wire(wire)
            address = logical[0] >> 2
            if address != self.address:
                continue
            func = logical[3]
            if (64 - sum(logical[:13])) & 0x3F != logical[13]:
                reply = self._error_reply(2, func)  # bad checksum
            elif func == 3:
                payload = [0, 1, 2, 10, FUNC_TEMPERATURE, 0, 0, 30, MODEL_29S_BIDI]  # b4..b12
                reply = encode_bd232_reply(self.address, 3, payload)
            elif func == 8:
                reply = encode_bd232_reply(self.address, 8, self._measurement_payload())
            else:
                reply = self._error_reply(5, func)  # parameter out of range
            await self.reply_delay()
            if self.stalled():
                continue
            writer.write(self.maybe_corrupt(reply, mask=0x01))
            await writer.drain()
            self.messages_sent += 1

    def _error_reply(self, code: int, func: int) -> bytes:
        # b1 == 0 marks an error reply; we put the code in b2 and keep the checksum rule
        logical = [self.address, 0x00, code, func & 0x3F] + [0] * 9
        return bytes(logical + [(64 - sum(logical)) & 0x3F])

    def _measurement_payload(self) -> list[int]:
        c = self._reading_c()
        if c is None:
            digits, sign = [10] * 6, 0
        else:
            count = int(round(abs(c) * 100))
            digits, sign = [(count // 10**k) % 10 for k in range(6)], (0x08 if c < 0 else 0)
        # b4 (unused), b5 function, b6 range with bit 4 = new data, b7..b12 digits LS first
        return [0, self.function, 0x10 | sign, *digits]


def simulate(world: World, slot: SimSlot, options: Mapping[str, Any]) -> MultimeterSimulator:
    """The METRAHIT of a simulated rig (``options``: ``mode``, ``interval_s``)."""
    return MultimeterSimulator(world, slot.clock, host=slot.host, port=slot.port, in_process=slot.in_process,
                               **options)

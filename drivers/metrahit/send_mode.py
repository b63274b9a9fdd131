"""METRAHIT 2x send mode: the meter streams 13-byte messages by itself.

4 payload bits per byte (``byte & 0x0F``), the message ID in ``byte & 0x30`` (0x00 starts a message,
0x30 continues it). There is no checksum, so a damaged message is recognised by its structure (ID
bits, digit range, known codes) and skipped; decoding resynchronises on the next start byte.
"""

from __future__ import annotations

from drivers.metrahit.reading import (
    FUNC_TEMPERATURE,
    OVERLOAD_DIGIT,
    MeterReading,
    digits_value,
    temperature_value,
)
from drivers.transport import SerialSettings

# Send-mode interval codes (byte 12). Codes 0..7 and 0xD are documented; 8..0xC fill the gap
# [unverified].
SEND_INTERVALS_S: dict[int, float] = {
    0x0: 0.05, 0x1: 0.1, 0x2: 0.2, 0x3: 0.5, 0x4: 1.0, 0x5: 2.0, 0x6: 5.0, 0x7: 10.0,
    0x8: 20.0, 0x9: 30.0, 0xA: 60.0, 0xB: 120.0, 0xC: 300.0, 0xD: 600.0,
}  # fmt: skip


SEND_MODE_LENGTH = 13
_ID_MASK = 0x30
_ID_INF = 0x00
_ID_DATA = 0x30


def encode_send_mode(
    celsius: float | None, *, model: int = 0x0E, interval_code: int = 0x4, function: int = FUNC_TEMPERATURE
) -> bytes:
    """One 13-byte send-mode message (what a 2x sends); ``None`` encodes an overload."""
    if celsius is None:
        digits = [OVERLOAD_DIGIT] * 6
        sign = 0
    else:
        count = int(round(abs(celsius) * 100.0))
        if count > 999_999:
            raise ValueError(f"{celsius} °C does not fit six digits")
        digits = [(count // 10**k) % 10 for k in range(6)]
        sign = 0x08 if celsius < 0 else 0
    # b1 ctmv low nibble, b2/b3 special chars, b4 range/sign, b5..b10 digits, b11 ctmv high, b12 interval
    nibbles = [function & 0x0F, 0, 0, sign, *digits, (function >> 4) & 0x0F, interval_code & 0x0F]
    return bytes([_ID_INF | (model & 0x0F)] + [_ID_DATA | n for n in nibbles])


class SendModeCodec:
    """METRAHIT 2x send mode: the meter streams 13-byte messages, 9600 6N1, DTR/RTS high."""

    name = "send_mode"

    def __init__(self) -> None:
        self.settings = SerialSettings(baudrate=9600, bytesize=6, parity="N", stopbits=1, dtr=True, rts=True)
        self.corrupted = 0
        self.messages = 0
        self._buf = bytearray()

    def request(self) -> bytes | None:
        return None

    def reset(self) -> None:
        self._buf.clear()

    def feed(self, data: bytes) -> list[MeterReading]:
        buf = self._buf
        buf.extend(data)
        out: list[MeterReading] = []
        while True:
            start = next((i for i, b in enumerate(buf) if b & _ID_MASK == _ID_INF), None)
            if start is None:
                if buf:
                    self.corrupted += 1  # continuation bytes without a start: a damaged message
                buf.clear()
                return out
            if start:
                self.corrupted += 1
                del buf[:start]
            if len(buf) < SEND_MODE_LENGTH:
                return out
            msg = bytes(buf[:SEND_MODE_LENGTH])
            broken = next((j for j in range(1, SEND_MODE_LENGTH) if msg[j] & _ID_MASK != _ID_DATA), None)
            if broken is not None:
                # resync where the structure broke (it may be the next message's start byte)
                self.corrupted += 1
                del buf[:broken]
                continue
            del buf[:SEND_MODE_LENGTH]
            try:
                out.append(self.decode(msg))
                self.messages += 1
            except ValueError:
                self.corrupted += 1
        # not reached

    @staticmethod
    def decode(msg: bytes) -> MeterReading:
        """One well-framed 13-byte message; ``ValueError`` if its content is impossible."""
        n = [b & 0x0F for b in msg]
        function = n[1] | (n[11] << 4)
        interval = SEND_INTERVALS_S.get(n[12])
        if interval is None:
            raise ValueError(f"unknown send interval code {n[12]}")
        count, overload = digits_value(n[5:11])
        value = temperature_value(count, n[4]) if function == FUNC_TEMPERATURE else count
        return MeterReading(function, value, overload, model=n[0], interval_s=interval)

"""METRAHIT 2x bidirectional (BD232) mode: the meter answers polls; requests are spread over three
wire bytes per logical byte, replies carry a 6-bit checksum."""

from __future__ import annotations

from drivers.metrahit.reading import FUNC_TEMPERATURE, MeterReading, digits_value, temperature_value
from drivers.transport import SerialSettings

BD232_REPLY_LENGTH = 14


def bd232_checksum(logical: list[int]) -> int:
    """``(64 - sum) & 0x3F`` over the first 13 logical bytes."""
    return (64 - sum(logical[:13])) & 0x3F


def encode_bd232_request(address: int, func: int, params: tuple[int, ...] = ()) -> bytes:
    """A 14-logical-byte request, each logical byte sent as 3 wire bytes (42 in all)."""
    logical = [((address << 2) | 3) & 0x3F, 0x2B, 0x3F, func & 0x3F, *[p & 0x3F for p in params]]
    logical += [0] * (13 - len(logical))
    logical.append(bd232_checksum(logical))
    wire = bytearray()
    for b in logical:
        for k in range(3):  # bits 2k and 2k+1 become the low and high nibble of one wire byte
            wire.append((0x0F if b >> (2 * k) & 1 else 0) | (0xF0 if b >> (2 * k + 1) & 1 else 0))
    return bytes(wire)


def decode_bd232_wire(wire: bytes) -> list[int]:
    """Undo :func:`encode_bd232_request` (what the meter does with a request)."""
    if len(wire) % 3:
        raise ValueError("BD232 wire length must be a multiple of 3")
    out = []
    for i in range(0, len(wire), 3):
        b = 0
        for k in range(3):
            w = wire[i + k]
            b |= (1 if w & 0x0F else 0) << (2 * k) | (1 if w & 0xF0 else 0) << (2 * k + 1)
        out.append(b)
    return out


def encode_bd232_reply(address: int, cmd: int, payload: list[int]) -> bytes:
    """A 14-byte reply ``[addr, 0x27, 0x3F, cmd, payload(9), chk]`` (plain bytes, 6 bits used)."""
    logical = [address & 0x3F, 0x27, 0x3F, cmd & 0x3F, *[p & 0x3F for p in payload]]
    logical += [0] * (13 - len(logical))
    logical.append(bd232_checksum(logical))
    return bytes(logical)


class BD232Codec:
    """METRAHIT 2x bidirectional (BD232) mode: func 8 polls one measurement, 9600 8N1, DTR/RTS high.

    Replies are 14 bytes with a checksum in byte 13 (same rule as requests); func 8 carries the
    function in b5, range in b6 (bit 4 new data, bit 3 negative [our assumption, as in send mode]),
    and six digits, least significant first, in b7..b12. Func 3 replies carry the model in b12.
    """

    name = "bd232"

    def __init__(self, address: int = 15) -> None:
        self.address = address
        self.settings = SerialSettings(baudrate=9600, bytesize=8, parity="N", stopbits=1, dtr=True, rts=True)
        self.corrupted = 0
        self.errors = 0  # error replies (b1 == 0)
        self.model: int | None = None
        self._buf = bytearray()

    def request(self) -> bytes | None:
        return encode_bd232_request(self.address, 8)

    def hello(self) -> bytes:
        """Func 3 (firmware and status): wakes the meter and reports its model."""
        return encode_bd232_request(self.address, 3)

    def reset(self) -> None:
        self._buf.clear()

    def feed(self, data: bytes) -> list[MeterReading]:
        self._buf.extend(b & 0x3F for b in data)
        buf = self._buf
        out: list[MeterReading] = []
        while len(buf) >= BD232_REPLY_LENGTH:
            msg = list(buf[:BD232_REPLY_LENGTH])
            plausible = msg[1] in (0x27, 0x00) and msg[0] == self.address
            if not plausible or bd232_checksum(msg) != msg[13]:
                self.corrupted += 1
                del buf[:1]  # slide one byte and try again: replies carry no start marker
                continue
            del buf[:BD232_REPLY_LENGTH]
            if msg[1] == 0x00:
                self.errors += 1
                continue
            if msg[3] == 3:
                self.model = msg[12]
            elif msg[3] == 8:
                try:
                    count, overload = digits_value(msg[7:13])
                except ValueError:
                    self.corrupted += 1
                    continue
                function = msg[5]
                value = temperature_value(count, msg[6]) if function == FUNC_TEMPERATURE else count
                out.append(MeterReading(function, value, overload, model=self.model))
        return out

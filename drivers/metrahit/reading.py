"""What a METRAHIT codec hands the driver: one decoded measurement, and the codec interface.

Shared by the send-mode and BD232 codecs: the six BCD digits and the range/sign nibble they both carry.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from drivers.transport import SerialSettings

FUNC_TEMPERATURE = 0x12  # ctmv "10010 Temperature" (2x)
OVERLOAD_DIGIT = 10


@dataclass(frozen=True)
class MeterReading:
    """One decoded measurement. ``value`` is in °C for temperature, None on overload."""

    function: int  # ctmv / function code (0x12 temperature)
    value: float | None
    overload: bool = False
    model: int | None = None
    interval_s: float | None = None

    @property
    def is_temperature(self) -> bool:
        return self.function == FUNC_TEMPERATURE


@runtime_checkable
class MultimeterCodec(Protocol):
    """Bytes in, readings out; plus what to send to get a reading, if the meter needs asking."""

    name: str
    settings: SerialSettings  # the line settings this mode needs
    corrupted: int  # damaged messages skipped so far

    def request(self) -> bytes | None:
        """Bytes that ask for one reading, or None if the meter streams by itself."""
        ...

    def feed(self, data: bytes) -> list[MeterReading]:
        """Decode whatever complete messages ``data`` (appended to earlier bytes) contains."""
        ...

    def reset(self) -> None:
        """Forget partial input (after a reconnect)."""
        ...


def digits_value(digits: list[int]) -> tuple[float | None, bool]:
    """Six digits, least significant first, to an integer; overload if any is 10."""
    if any(d == OVERLOAD_DIGIT for d in digits):
        return None, True
    if any(d > 9 for d in digits):
        raise ValueError(f"invalid BCD digits {digits}")
    return float(sum(d * 10**k for k, d in enumerate(digits))), False


def temperature_value(count: float | None, range_sign: int) -> float | None:
    """Digits x 10^-2, sign from bit 3, range 4 meaning °F (converted to °C)."""
    if count is None:
        return None
    value = count / 100.0
    if range_sign & 0x08:
        value = -value
    if range_sign & 0x07 == 4:
        value = (value - 32.0) * 5.0 / 9.0
    return value

"""Instrument families as ``typing.Protocol``s, and the errors every driver raises.

Concrete drivers implement one real protocol each and open their transport from a URL, so the same
driver runs against the real device and the simulator. Errors always name the instrument and its URL.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:  # the arrays are only annotated here: the channel list and the errors stay numpy-free
    import numpy as np

CHANNELS: tuple[str, ...] = ("HJX", "HJY", "HJZ", "HNX", "HNY", "HNZ")
GYRO_CHANNELS: tuple[str, ...] = CHANNELS[:3]
ACCEL_CHANNELS: tuple[str, ...] = CHANNELS[3:]


class InstrumentError(Exception):
    """A failure talking to an instrument; the message names the instrument and its URL."""

    def __init__(self, instrument: str, url: str, message: str) -> None:
        self.instrument = instrument
        self.url = url
        self.detail = message
        super().__init__(f"{instrument} ({url}): {message}")


class InstrumentTimeout(InstrumentError):
    """No (complete) answer within the exchange's timeout."""


class InstrumentLinkLost(InstrumentError):
    """The link dropped and could not be re-established."""


class InstrumentRejected(InstrumentError):
    """The instrument answered, but refused the command (RJ, Modbus exception, ...)."""


@runtime_checkable
class Instrument(Protocol):
    """What every instrument has."""

    name: str
    url: str

    async def connect(self) -> None:
        """Open the transport and check the instrument answers."""
        ...

    async def close(self) -> None:
        """Close the transport; safe to call twice."""
        ...


@runtime_checkable
class StepTable(Instrument, Protocol):
    """The step/tilt table; positions in micrometres."""

    async def home(self) -> None:
        """Move to the reference position and wait until idle."""
        ...

    async def move_relative(self, micrometres: int) -> None:
        """Start a relative move (returns once accepted; see ``wait_idle``)."""
        ...

    async def move_absolute(self, micrometres: int) -> None:
        """Start an absolute move (returns once accepted)."""
        ...

    async def wait_idle(self, timeout: float) -> None:
        """Wait (clock seconds) until the table reports IDLE."""
        ...

    async def position(self) -> int:
        """Current position in micrometres."""
        ...

    async def is_busy(self) -> bool:
        """True while moving."""
        ...

    async def stop(self) -> None:
        """Stop any motion now."""
        ...


@runtime_checkable
class TemperatureController(Instrument, Protocol):
    """The chamber temperature controller; temperatures in °C."""

    async def read_process_value(self) -> float:
        """The controller's own probe reading (PV)."""
        ...

    async def read_setpoint(self) -> float:
        """The target setpoint."""
        ...

    async def set_setpoint(self, celsius: float) -> None:
        """Write the target setpoint."""
        ...

    async def read_output(self) -> float:
        """Heater output, percent."""
        ...

    async def run(self) -> None:
        """Start regulating (heater enabled)."""
        ...

    async def heater_off(self) -> None:
        """Safe state: stop regulating, output 0 %."""
        ...


@dataclass(frozen=True)
class TemperatureReading:
    """One thermometer reading: clock time (UNIX s) and °C."""

    ts: float
    celsius: float


@runtime_checkable
class Thermometer(Instrument, Protocol):
    """The reference thermometer (multimeter with a temperature probe)."""

    async def read_temperature(self) -> TemperatureReading:
        """The latest reading (waits for the first one after connecting)."""
        ...


@dataclass
class FrameBatch:
    """A batch of decoded IMU frames, all arrays of the same length ``n``.

    ``host_time`` is the clock time at which the batch's bytes arrived (one value per frame,
    the batch's arrival time); timestamps are fitted from ``counter``/``validity_ticks`` by the
    recorder, not taken from host time.
    """

    counter: np.ndarray  # uint32
    validity_ticks: np.ndarray  # uint32, 100 µs ticks since power-up
    counts: np.ndarray  # int32, shape (n, 6): HJX HJY HJZ HNX HNY HNZ
    temperatures: np.ndarray  # float32, shape (n, 3): FOG, accelerometer, board (°C)
    host_time: np.ndarray  # float64, clock seconds
    corrupted: int = 0  # frames rejected (checksum/size) while decoding this batch
    extra: dict[str, float] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.counter.shape[0])


@runtime_checkable
class InertialSensor(Instrument, Protocol):
    """The IMU: a stream of frames."""

    sample_rate: float

    def batches(self) -> AsyncIterator[FrameBatch]:
        """Decoded frames as they arrive, in batches; reconnects on a lost link."""
        ...

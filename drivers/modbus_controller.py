"""Temperature-controller driver over Modbus (pymodbus), with the register map taken from a profile.

The URL picks the framing: a serial path or ``socket://host:port`` speaks Modbus RTU (CRC-checked;
in simulation RTU runs over TCP), ``tcp://host:port`` speaks Modbus TCP. pymodbus retries a request
``retries`` times itself; this driver turns what is left into our errors (naming instrument and
URL), and reconnects with backoff on the injected clock. After a timeout the link is reopened:
RTU has no transaction id, so a late reply would otherwise be taken for the next request's answer.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Awaitable, Callable
from typing import Any
from urllib.parse import urlsplit

from pymodbus.client import AsyncModbusSerialClient, AsyncModbusTcpClient
from pymodbus.constants import ExcCodes
from pymodbus.exceptions import ConnectionException, ModbusException, ModbusIOException
from pymodbus.framer import FramerType

from drivers.backoff import retry_with_backoff
from drivers.base import InstrumentError, InstrumentLinkLost, InstrumentRejected, InstrumentTimeout
from drivers.clock import Clock, RealClock
from drivers.link import LinkStatus
from drivers.register_maps import ControllerProfile, RegisterSpec, load_profile
from drivers.transport import SerialSettings

log = logging.getLogger(__name__)

ModbusClient = AsyncModbusSerialClient | AsyncModbusTcpClient


def _exception_name(code: int) -> str:
    try:
        return ExcCodes(code).name
    except ValueError:
        return "UNKNOWN"


class ModbusTemperatureController:
    """A :class:`~drivers.base.TemperatureController` speaking Modbus with a register-map profile."""

    def __init__(
        self,
        name: str,
        url: str,
        settings: SerialSettings | None = None,
        clock: Clock | None = None,
        profile: str | ControllerProfile = "eurotherm3200",
        device_id: int = 1,
        timeout: float = 1.0,
        retries: int = 2,
        *,
        reconnect_attempts: int = 6,
        first_reconnect_delay: float = 0.2,
    ) -> None:
        self.name = name
        self.url = url
        self.profile = load_profile(profile)
        self.settings = settings or self.profile.serial
        self.clock = clock or RealClock()
        self.device_id = device_id
        self.timeout = timeout
        self.retries = retries
        self.reconnect_attempts = reconnect_attempts
        self.first_reconnect_delay = first_reconnect_delay
        self.reconnects = 0
        self.timeouts = 0
        self._client: ModbusClient | None = None
        self._writes_enabled = False
        self._lock = asyncio.Lock()
        self.link = LinkStatus(name, url, self.clock)

    # ------------------------------------------------------------ Instrument
    async def connect(self) -> None:
        """Open the link and read the PV once to check the controller answers."""
        async with self._lock:
            await self._open()
        try:
            await self.read_process_value()
        except BaseException:
            await self.close()  # leave nothing open behind a failed connect
            raise

    async def close(self) -> None:
        """Close the link; safe to call twice."""
        client, self._client = self._client, None
        if client is not None:
            client.close()

    # ------------------------------------------------------------ TemperatureController
    async def read_process_value(self) -> float:
        """The controller's own probe reading (°C)."""
        return await self.read_role("pv")

    async def read_setpoint(self) -> float:
        """Target setpoint (°C)."""
        return await self.read_role("setpoint")

    async def set_setpoint(self, celsius: float) -> None:
        """Write the target setpoint (°C)."""
        await self.write_role("setpoint", celsius)

    async def read_output(self) -> float:
        """Heater output (%)."""
        return await self.read_role("output")

    async def run(self) -> None:
        """Start regulating."""
        await self.write_raw(self.profile.reg("run").address, self.profile.run_value)

    async def heater_off(self) -> None:
        """Safe state: stop regulating (the controller then drives 0 % output)."""
        await self.write_raw(self.profile.reg("run").address, self.profile.stop_value)

    # ------------------------------------------------------------ extras
    async def read_working_setpoint(self) -> float:
        """The setpoint in force after ramping (°C); the target where the profile has none."""
        role = "working_setpoint" if self.profile.has("working_setpoint") else "setpoint"
        return await self.read_role(role)

    async def set_setpoint_rate(self, kelvin_per_minute: float) -> None:
        """Setpoint rate limit (0 = off)."""
        await self.write_role("sp_rate", kelvin_per_minute)

    async def set_alarm(self, number: int, celsius: float) -> None:
        """Alarm ``number`` (1 high, 2 low) threshold; 0 disables it."""
        await self.write_role(f"alarm{number}", celsius)

    async def read_alarm_status(self) -> int:
        """Bit 0: alarm 1 active, bit 1: alarm 2 active."""
        return int(await self.read_role("alarm_status"))

    async def is_running(self) -> bool:
        """True while regulating (from the run register, or the status word where it is write-only)."""
        p = self.profile
        run = p.reg("run")
        if run.readable:
            return int(await self.read_role("run")) in p.running_values
        if p.status_stop_bit is not None and p.has("status"):
            return not (int(await self.read_role("status")) >> p.status_stop_bit) & 1
        raise InstrumentError(self.name, self.url, f"profile {p.name} cannot read the run state")

    async def read_role(self, role: str) -> float:
        """Read the register behind ``role`` and scale it."""
        spec = self._spec(role)
        raw = await self.read_raw(spec.address, function=spec.function)
        return spec.decode(raw)

    async def write_role(self, role: str, value: float) -> None:
        """Scale ``value`` and write it to the register behind ``role`` (which must be writable)."""
        spec = self._spec(role)
        if not spec.writable:
            raise ValueError(f"{self.profile.name}: {role!r} (register {spec.address}) is read-only")
        try:
            raw = spec.encode(value)
        except ValueError as exc:
            raise InstrumentRejected(self.name, self.url, f"{role}: {exc}") from None
        await self.write_raw(spec.address, raw)

    async def read_raw(self, address: int, *, function: int = 3, count: int = 1) -> int:
        """One raw register (FC03 holding or FC04 input); the first of ``count``."""
        regs = await self.read_registers(address, function=function, count=count)
        return regs[0]

    async def read_registers(self, address: int, *, function: int = 3, count: int = 1) -> list[int]:
        """``count`` raw registers from ``address``."""

        async def call(c: ModbusClient) -> Any:
            if function == 4:
                return await c.read_input_registers(address, count=count, device_id=self.device_id)
            return await c.read_holding_registers(address, count=count, device_id=self.device_id)

        rr = await self._exchange(f"read FC{function:02d} register {address}", call)
        return list(rr.registers)

    async def write_raw(self, address: int, value: int) -> None:
        """Write one raw register (FC06), whatever the profile says (for diagnostics and tests)."""

        async def call(c: ModbusClient) -> Any:
            await self._enable_writes(c)
            return await c.write_register(address, int(value) & 0xFFFF, device_id=self.device_id)

        await self._exchange(f"write register {address} = {value}", call)

    # ------------------------------------------------------------ internals
    def _spec(self, role: str) -> RegisterSpec:
        try:
            return self.profile.reg(role)
        except KeyError as exc:
            raise InstrumentError(self.name, self.url, str(exc.args[0])) from None

    def _make_client(self) -> ModbusClient:
        timeout = self.timeout  # loop seconds: simulated on a virtual-time loop, as pymodbus' own
        # reconnect_delay=0: pymodbus must not reconnect on its own; we do, on the injected clock
        if self.url.startswith("tcp://"):
            parts = urlsplit(self.url)
            return AsyncModbusTcpClient(
                parts.hostname or "127.0.0.1",
                port=parts.port or 502,
                framer=FramerType.SOCKET,
                timeout=timeout,
                retries=self.retries,
                reconnect_delay=0,
            )
        s = self.settings
        if s.stopbits not in (1, 2):
            # Modbus RTU frames have one or two stop bits; pyserial's 1.5 has no place here
            raise ValueError(f"{self.name}: Modbus RTU needs 1 or 2 stop bits, not {s.stopbits}")
        return AsyncModbusSerialClient(
            self.url,
            framer=FramerType.RTU,
            baudrate=s.baudrate,
            bytesize=s.bytesize,
            parity=s.parity,
            stopbits=int(s.stopbits),
            timeout=timeout,
            retries=self.retries,
            reconnect_delay=0,
        )

    async def _open(self) -> ModbusClient:
        """Connect, retrying with backoff (clock seconds); ``InstrumentLinkLost`` if it never works."""
        await self.close()

        async def attempt() -> ModbusClient:
            client = self._make_client()
            try:
                ok = await client.connect()
            except (ModbusException, OSError) as exc:  # pymodbus mostly returns False instead
                log.debug("%s: connect failed: %s", self.name, exc)
                ok = False
            if not ok:
                client.close()
                raise InstrumentLinkLost(self.name, self.url, "connect failed")
            return client

        try:
            client = await retry_with_backoff(attempt, self.clock, attempts=self.reconnect_attempts,
                                              first_delay=self.first_reconnect_delay, link=self.link)
        except InstrumentLinkLost:
            raise InstrumentLinkLost(self.name, self.url,
                                     f"cannot connect after {self.reconnect_attempts} tries") from None
        self._client = client
        self._writes_enabled = False
        return client

    async def _enable_writes(self, c: ModbusClient) -> None:
        enable = self.profile.write_enable
        if enable is None or self._writes_enabled:
            return
        rr = await c.write_register(enable[0], enable[1], device_id=self.device_id)
        if rr.isError():
            raise InstrumentRejected(self.name, self.url, "controller refused 'communications writing ON'")
        self._writes_enabled = True

    async def _exchange(self, what: str, call: Callable[[ModbusClient], Awaitable[Any]]) -> Any:
        """Run one request; one more try after a lost link (register reads/writes are idempotent)."""
        async with self._lock:
            last: InstrumentError | None = None
            for _ in range(2):
                try:
                    client = self._client
                    if client is None or not client.connected:
                        if client is not None:
                            self.reconnects += 1
                        client = await self._open()
                    rr = await call(client)
                except asyncio.CancelledError:
                    # RTU replies carry no transaction id: a reply still on its way would answer the
                    # next request, so the link is dropped and reopened by whoever asks next
                    await self.close()
                    raise
                except ConnectionException as exc:
                    last = InstrumentLinkLost(self.name, self.url, f"{what}: link lost: {exc}")
                    self.link.lost(last.detail)
                    await self.close()
                    self.reconnects += 1
                    continue
                except ModbusIOException as exc:
                    if client is None or not client.connected:
                        # the link died while we waited: that is a lost link, not a silent device
                        last = InstrumentLinkLost(
                            self.name, self.url, f"{what}: link lost while waiting: {exc}"
                        )
                        self.link.lost(last.detail)
                        await self.close()
                        self.reconnects += 1
                        continue
                    self.timeouts += 1
                    await self.close()  # flush: a late reply must not answer the next request
                    raise InstrumentTimeout(self.name, self.url, f"{what}: no valid reply ({exc})") from None
                except ModbusException as exc:
                    raise InstrumentError(self.name, self.url, f"{what}: {exc}") from None
                if rr.isError():
                    code = int(getattr(rr, "exception_code", 0))
                    raise InstrumentRejected(
                        self.name, self.url, f"{what}: Modbus exception {code} ({_exception_name(code)})"
                    )
                return rr
            assert last is not None
            raise last

"""Simulator of the chamber's Modbus temperature controller (register map from a profile).

A pymodbus ``ModbusTcpServer`` with RTU framing (so CRCs are exercised) serves one ``SimDevice``
whose register callback reads and writes the shared :class:`World`'s controller: the PV is live and
read-only (writing it gives exception 2), the setpoint and run/stop registers drive the world's PID.
That server listens on an internal loopback port; the public ``url`` is a :class:`LoopbackServer`
relay in front of it, which is where link faults (drop, stall, corruption, slow replies) are
injected, byte for byte, without touching pymodbus internals. Modbus exceptions on demand come from
the callback. A second listener with Modbus TCP framing (``tcp_url``) serves standard tools such as
``mbpoll -m tcp``; it has no link faults. Both listeners behave on the line as the profile's device:
a request to another device id gets no reply at all (an RS-485 device that is not addressed stays
silent), id 0 is a broadcast executed without reply, and only the profile's function codes are served
(the Eurotherm 3200: FC3 and FC4 reading one table, FC6, FC16, FC8 loopback; others exception 1).
"""

from __future__ import annotations

import asyncio
import contextlib
import socket
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, cast

from pymodbus.constants import ExcCodes
from pymodbus.exceptions import NoSuchIdException
from pymodbus.framer import FramerType
from pymodbus.pdu import ExceptionResponse, ModbusPDU
from pymodbus.server import ModbusTcpServer
from pymodbus.simulator import DataType, SimData, SimDevice

from drivers.clock import Clock
from drivers.register_maps import ControllerProfile, RegisterSpec, load_profile
from drivers.sim.loopback import LoopbackServer
from drivers.sim.world import FaultPlan, World

if TYPE_CHECKING:
    from drivers.sim.rig_sim import SimSlot

_WRITE_CODES = (5, 6, 15, 16, 22, 23)
SP_LIMITS_C = (-50.0, 200.0)  # what our simulated controller accepts as setpoint
_LOOPBACK = 8  # diagnostics; sub-function 0 returns the query data


class _Unanswered:
    """Stands in for a request to another device id: the server finds no such device and, with
    ``ignore_missing_devices``, sends nothing (on RS-485 a device that is not addressed stays silent)."""

    def __init__(self, pdu: ModbusPDU) -> None:
        self.function_code = pdu.function_code
        self.dev_id = pdu.dev_id
        self.transaction_id = pdu.transaction_id

    async def datastore_update(self, context: object, device_id: int) -> ModbusPDU:
        raise NoSuchIdException(str(device_id))


class _Refused(_Unanswered):
    """Stands in for a request the controller does not serve: answered with a Modbus exception."""

    def __init__(self, pdu: ModbusPDU, code: ExcCodes) -> None:
        super().__init__(pdu)
        self.code = code

    async def datastore_update(self, context: object, device_id: int) -> ModbusPDU:
        return ExceptionResponse(self.function_code, self.code)


class ControllerSimulator(LoopbackServer):
    """Modbus RTU (over TCP) temperature controller on ``socket://127.0.0.1:PORT``."""

    kind = "controller-sim"

    def __init__(
        self,
        world: World,
        clock: Clock | None = None,
        *,
        profile: str | ControllerProfile = "eurotherm3200",
        device_id: int = 1,
        host: str = "127.0.0.1",
        port: int = 0,
        faults: FaultPlan | None = None,
        modbus_tcp: bool = True,
        in_process: bool | None = None,
    ) -> None:
        super().__init__(clock or world.clock, host=host, port=port, faults=faults, in_process=in_process)
        self.world = world
        self.profile = load_profile(profile)
        self.device_id = device_id
        self.modbus_tcp = modbus_tcp
        self.target_sp_c = world.controller.setpoint_c
        self.sp_rate_k_min = 0.0
        self.alarm_c = {"alarm1": 0.0, "alarm2": 0.0}
        self.auto_manual = 0
        self.writes_enabled = self.profile.write_enable is None
        self.requests = 0
        self._by_address: dict[int, tuple[str, RegisterSpec]] = {
            spec.address: (role, spec) for role, spec in self.profile.registers.items()
        }
        self._rtu: ModbusTcpServer | None = None
        self._tcp: ModbusTcpServer | None = None
        self._inner_port = 0
        self.tcp_port = 0
        self._ramp: asyncio.Task[None] | None = None

    @property
    def tcp_url(self) -> str:
        """Modbus TCP (MBAP framing) URL of the same device, for standard Modbus/TCP tools."""
        return f"tcp://{self.host}:{self.tcp_port}"

    # ------------------------------------------------------------ lifecycle
    def _device(self) -> SimDevice:
        blocks = [
            SimData(spec.address, values=0, datatype=DataType.REGISTERS, readonly=not spec.writable)
            for spec in self.profile.registers.values()
        ]
        return SimDevice(self.device_id, simdata=blocks, action=self._action)

    def _screen(self, sending: bool, pdu: ModbusPDU) -> ModbusPDU:
        """pymodbus ``trace_pdu`` hook: what the controller does with a request before any register.

        Another device id: no reply at all (pymodbus would answer exception 4 and log a traceback);
        id 0 is the Modbus broadcast, executed without a reply. A function code the profile does not
        list: exception 1; a loopback with a sub-function other than 0: exception 3 (Modbus
        application protocol, FC 08 state diagram).
        """
        if sending:
            return pdu
        if pdu.dev_id not in (0, self.device_id):
            return _Unanswered(pdu)  # type: ignore[return-value]
        codes = self.profile.function_codes
        if codes is not None and pdu.function_code not in codes:
            return _Refused(pdu, ExcCodes.ILLEGAL_FUNCTION)  # type: ignore[return-value]
        if pdu.function_code == _LOOPBACK and getattr(pdu, "sub_function_code", 0) != 0:
            return _Refused(pdu, ExcCodes.ILLEGAL_VALUE)  # type: ignore[return-value]
        return pdu

    def _modbus_server(self, address: tuple[str, int], framer: FramerType) -> ModbusTcpServer:
        return ModbusTcpServer(self._device(), address=address, framer=framer, trace_pdu=self._screen,
                               ignore_missing_devices=True, broadcast_enable=True)

    async def on_start(self) -> None:
        self._rtu = self._modbus_server(("127.0.0.1", 0), FramerType.RTU)
        await self._rtu.serve_forever(background=True)
        self._inner_port = _listening_port(self._rtu)
        if self.modbus_tcp:
            self._tcp = self._modbus_server((self.host, 0), FramerType.SOCKET)
            await self._tcp.serve_forever(background=True)
            self.tcp_port = _listening_port(self._tcp)

    async def on_stop(self) -> None:
        await self.cancel_task(self._ramp)
        self._ramp = None
        for srv in (self._rtu, self._tcp):
            if srv is not None:
                with contextlib.suppress(TimeoutError):
                    async with asyncio.timeout(2.0):
                        await srv.shutdown()
        self._rtu = self._tcp = None

    # ------------------------------------------------------------ the relay (where link faults live)
    async def _upstream(self) -> tuple[asyncio.StreamReader, asyncio.StreamWriter]:
        """A connection to the pymodbus server behind the relay."""
        if not self.in_process:
            return await asyncio.open_connection("127.0.0.1", self._inner_port)
        # in process, over a socketpair: no TCP bytes in flight when virtual time jumps; the
        # server's accept callback (pymodbus' own ``handle_new_connection``) serves our end
        ours, theirs = socket.socketpair()
        assert self._rtu is not None
        await asyncio.get_running_loop().connect_accepted_socket(self._rtu.handle_new_connection, theirs)
        return await asyncio.open_connection(sock=ours)

    def live(self, now: float) -> dict[str, Any]:
        """The working setpoint, output and run state, as the rig panel shows them (no bus traffic)."""
        c = self.world.controller
        return {"setpoint_c": c.setpoint_c, "output_pct": c.output_pct, "running": c.running}

    async def handle(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        up_reader, up_writer = await self._upstream()

        async def requests() -> None:
            while data := await reader.read(4096):
                up_writer.write(data)
                await up_writer.drain()

        async def replies() -> None:
            while data := await up_reader.read(4096):
                await self.reply_delay()
                if self.stalled():
                    continue
                writer.write(self.maybe_corrupt(data))
                await writer.drain()

        tasks = [asyncio.create_task(requests()), asyncio.create_task(replies())]
        try:
            await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for t in tasks:
                t.cancel()
            for t in tasks:
                with contextlib.suppress(asyncio.CancelledError, ConnectionError):
                    await t
            up_writer.close()

    # ------------------------------------------------------------ register semantics
    def value_of(self, role: str) -> float:
        """Current engineering value behind a role (what a read returns)."""
        w = self.world
        c = w.controller
        pv = w.controller_pv_c()
        if role == "pv":
            return pv
        if role == "setpoint":
            return self.target_sp_c
        if role == "working_setpoint":
            return c.setpoint_c
        if role in ("output", "working_output"):
            return c.output_pct
        if role == "error":
            return pv - c.setpoint_c
        if role == "run":
            return self.profile.run_value if c.running else self.profile.stop_value
        if role == "sp_rate":
            return self.sp_rate_k_min
        if role in self.alarm_c:
            return self.alarm_c[role]
        if role == "alarm_status":
            return float(self._alarm_bits(pv))
        if role == "auto_manual":
            return float(self.auto_manual)
        if role == "status":
            bit = self.profile.status_stop_bit
            return float((1 << bit) if bit is not None and not c.running else 0)
        return 0.0

    def _alarm_bits(self, pv: float) -> int:
        # alarm 1 = absolute high, alarm 2 = absolute low; a threshold of 0 means disabled
        bits = 0
        if self.alarm_c["alarm1"] and pv >= self.alarm_c["alarm1"]:
            bits |= 1
        if self.alarm_c["alarm2"] and pv <= self.alarm_c["alarm2"]:
            bits |= 2
        return bits

    async def _action(
        self,
        function_code: int,
        start_address: int,
        address: int,
        count: int,
        registers: list[int],
        set_values: list[int] | list[bool] | None,
    ) -> ExcCodes | None:
        self.requests += 1
        if self.faults.modbus_exception:
            return ExcCodes(self.faults.modbus_exception)
        entries = [self._by_address.get(a) for a in range(address, address + count)]
        if set_values is None or function_code not in _WRITE_CODES:
            for a, entry in zip(range(address, address + count), entries, strict=True):
                if entry is None:
                    continue
                role, spec = entry
                # a register answers reads only to its own function code (both 3 and 4 where the
                # profile says so); command registers are write-only (pymodbus also calls this with
                # the write's code and no values: let it)
                fc_ok = spec.function == function_code or (self.profile.fc4_reads_holding and function_code == 4)
                if function_code in (3, 4) and (not spec.readable or not fc_ok):
                    return ExcCodes.ILLEGAL_ADDRESS
                try:
                    registers[a - start_address] = spec.encode(self.value_of(role))
                except ValueError:  # the value does not fit the register: a failure, quietly
                    return ExcCodes.DEVICE_FAILURE
            return None
        for entry, raw in zip(entries, set_values, strict=False):
            if entry is None:
                return ExcCodes.ILLEGAL_ADDRESS
            if (exc := self._write(entry[0], entry[1], int(raw))) is not None:
                return exc
        return None

    def _write(self, role: str, spec: RegisterSpec, raw: int) -> ExcCodes | None:
        p = self.profile
        if p.write_enable is not None and (spec.address, raw) == p.write_enable:
            self.writes_enabled = True
            return None
        if not self.writes_enabled:
            return ExcCodes.ILLEGAL_VALUE  # [unverified] what an Omron answers before "writing ON"
        value = spec.decode(raw)
        if role == "setpoint":
            if not SP_LIMITS_C[0] <= value <= SP_LIMITS_C[1]:
                return ExcCodes.ILLEGAL_VALUE
            self.target_sp_c = value
            self._apply_setpoint()
        elif role == "run":
            if raw not in (p.run_value, p.stop_value, *p.running_values):
                return ExcCodes.ILLEGAL_VALUE
            self.world.set_controller(running=raw in p.running_values)
        elif role == "sp_rate":
            if value < 0:
                return ExcCodes.ILLEGAL_VALUE
            self.sp_rate_k_min = value
            self._apply_setpoint()
        elif role in self.alarm_c:
            self.alarm_c[role] = value
        elif role == "auto_manual":
            if raw != 0:
                return ExcCodes.ILLEGAL_VALUE  # manual mode is not simulated
            self.auto_manual = 0
        else:
            return ExcCodes.ILLEGAL_ADDRESS
        return None

    # ------------------------------------------------------------ setpoint ramp
    def _apply_setpoint(self) -> None:
        if self.sp_rate_k_min <= 0:
            self.world.set_controller(setpoint_c=self.target_sp_c)
            return
        if self._ramp is None or self._ramp.done():
            self._ramp = asyncio.create_task(self._run_ramp(), name="controller-sp-ramp")

    async def _run_ramp(self) -> None:
        # The working setpoint walks toward the target at the rate limit; steps of at least 1 s
        # clock and 20 ms real keep a fast clock from flooding the loop.
        step = max(1.0, 0.02 * getattr(self.clock, "speed", 1.0))
        while self.sp_rate_k_min > 0:
            wsp = self.world.controller.setpoint_c
            gap = self.target_sp_c - wsp
            if gap == 0:
                return
            delta = self.sp_rate_k_min / 60.0 * step
            self.world.set_controller(
                setpoint_c=self.target_sp_c if abs(gap) <= delta else wsp + delta * (1 if gap > 0 else -1)
            )
            await self.clock.sleep(step)
        self.world.set_controller(setpoint_c=self.target_sp_c)


def _listening_port(server: ModbusTcpServer) -> int:
    """The port a started server listens on: pymodbus types its listener as a transport, but a
    listening server holds an asyncio.Server there."""
    listener = cast(asyncio.Server, server.transport)
    return int(listener.sockets[0].getsockname()[1])


def simulate(world: World, slot: SimSlot, options: Mapping[str, Any]) -> ControllerSimulator:
    """The temperature controller of a simulated rig (``options``: ``profile``, ``device_id``)."""
    return ControllerSimulator(world, slot.clock, host=slot.host, port=slot.port, in_process=slot.in_process,
                               **options)

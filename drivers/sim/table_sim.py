"""Simulator of the step table's controller adaptor, speaking the Zaber ASCII subset.

Wire: commands ``/<dev> <axis> [<id>] <command> [args][:CC]\\n``, replies
``@<dd> <a> [<id>] <OK|RJ> <BUSY|IDLE> <warn|--> <data>\\r\\n``. Units are micrometres. Motion and
limits come from the shared :class:`World`, so the IMU simulator sees the same tilt. A command that
carried a checksum gets a reply with one; a command whose checksum is wrong is dropped unanswered
(its address might have been damaged too) [our choice; unverified against Zaber firmware].
It identifies itself as a Zaber X-LSM025A (``IDENTITY``), answering every setting that Zaber's
``zaber-motion`` library reads to identify a device (tests/test_table_zaber_motion.py).
"""

from __future__ import annotations

import asyncio
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from drivers.clock import Clock
from drivers.sim.loopback import LoopbackServer
from drivers.sim.world import FaultPlan, World

if TYPE_CHECKING:
    from drivers.sim.rig_sim import SimSlot

# What the simulator says it is, to whoever asks (zaber-motion's ``identify()`` reads all of these, in
# this order, with the axis settings on axis 1): a Zaber X-LSM025A integrated linear stage (25.4 mm
# travel, 0.047625 µm microstep) on firmware 7. Positions and limits stay the adaptor's micrometres and
# the world's travel, so the driver and the rig see no change.
IDENTITY: dict[str, str] = {
    "deviceid": "50030",  # X-LSM025A [a lab's public note of what the stage reads back; not Zaber's table]
    "system.serial": "123456",  # one unit's serial number (made up: any unit has its own)
    "version": "7.38",  # firmware 7 [a release number of that line; unverified for this product]
    "version.build": "17364",  # [made up: one build of it]
    "device.hw.modified": "0",  # not a customised unit
    "system.axiscount": "1",  # integrated stage: one axis, no peripheral
    "resolution": "64",  # microsteps per full step, the X-LSM default (axis setting)
    "comm.packet.size.max": "80",  # ASCII line length limit [FW7 default as we recall it; unverified]
    "comm.command.packets.max": "5",  # packets per command with "\\" continuation [as we recall; unverified]
    "comm.word.size.max": "20",  # characters per word [as we recall; unverified]
    "get.settings.max": "8",  # settings per "get a b c" [as we recall; unverified]
}
# ``peripheralid`` is rejected (BADCOMMAND) as on an integrated stage, which has no peripheral to name:
# zaber-motion then treats axis 1 as part of the device and goes on to its device-database lookup.


def zaber_checksum(body: bytes) -> int:
    """Two's complement of the byte sum of ``body`` (what sits between the marker and ``:``)."""
    return (-sum(body)) & 0xFF


class TableSimulator(LoopbackServer):
    """A Zaber-ASCII table on ``socket://127.0.0.1:PORT``, moving the world's table."""

    kind = "table-sim"

    def __init__(
        self,
        world: World,
        clock: Clock | None = None,
        *,
        device: int = 1,
        axis: int = 1,
        host: str = "127.0.0.1",
        port: int = 0,
        faults: FaultPlan | None = None,
        in_process: bool | None = None,
    ) -> None:
        super().__init__(clock or world.clock, host=host, port=port, faults=faults, in_process=in_process)
        self.world = world
        self.device = device
        self.axis = axis
        self.interrupted = False  # NI warning: the last move was cut short
        self.commands: list[str] = []  # every accepted command line, for tests

    def live(self, now: float) -> dict[str, Any]:
        """Where the table is and whether it moves, as the rig panel shows it (no bus traffic)."""
        return {"position_um": int(self.world.table_position_um(now)), "busy": bool(self.world.table_busy(now))}

    async def handle(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        while True:
            line = await reader.readline()
            if not line:
                return
            reply = self.execute(line)
            if reply is None:
                continue
            await self.reply_delay()
            if self.stalled():
                continue  # a stalled link swallows the reply
            writer.write(self.maybe_corrupt(reply, protect_tail=2))
            await writer.drain()

    # ------------------------------------------------------------ protocol
    def execute(self, raw: bytes) -> bytes | None:
        """One command line in, one reply line out (``None``: not for us, or bad checksum)."""
        text = raw.decode("ascii", errors="replace").strip("\r\n ")
        if not text.startswith("/"):
            return None
        body = text[1:]
        checksummed = False
        if ":" in body:
            body, cc = body.rsplit(":", 1)
            try:
                if (sum(body.encode("ascii", "replace")) + int(cc, 16)) & 0xFF:
                    return None
            except ValueError:
                return None
            checksummed = True
        tokens = body.split()
        device, axis, msg_id, words = self._address(tokens)
        if device not in (0, self.device) or axis not in (0, self.axis):
            return None
        self.commands.append(" ".join(words))
        flag, data = self._run(words)
        return self._format(axis, msg_id, flag, data, checksummed)

    @staticmethod
    def _address(tokens: list[str]) -> tuple[int, int, str | None, list[str]]:
        # "/", "/1", "/1 1", "/1 1 12 get pos": leading numbers are device, axis, message id
        nums: list[str] = []
        while tokens and tokens[0].isdigit() and len(nums) < 3:
            nums.append(tokens.pop(0))
        device = int(nums[0]) if nums else 0
        axis = int(nums[1]) if len(nums) > 1 else 0
        msg_id = nums[2] if len(nums) > 2 else None
        return device, axis, msg_id, tokens

    def _run(self, words: list[str]) -> tuple[str, str]:
        w = self.world
        if not words:
            return "OK", "0"
        cmd, args = words[0], words[1:]
        if cmd == "home" and not args:
            self._note_interrupt()
            w.table_home()
            return "OK", "0"
        if cmd == "move" and len(args) == 2 and args[0] in ("rel", "abs"):
            try:
                amount = int(args[1])
            except ValueError:
                return "RJ", "BADDATA"
            # relative to where the table is now (a move in progress is cut there)
            target_um = amount if args[0] == "abs" else w.table_position_um() + amount
            try:
                self._note_interrupt()
                w.table_move_to(target_um / 1000.0)
            except ValueError:
                return "RJ", "BADDATA"
            return "OK", "0"
        if cmd == "stop" and not args:
            self._note_interrupt()
            w.table_stop()
            return "OK", "0"
        if cmd == "get" and len(args) == 1:
            lo, hi = w.table_travel_mm
            values = {
                "pos": str(w.table_position_um()),
                "limit.max": str(int(round(hi * 1000))),
                "limit.min": str(int(round(lo * 1000))),
                **IDENTITY,
            }
            if args[0] not in values:
                return "RJ", "BADCOMMAND"
            return "OK", values[args[0]]
        if cmd == "warnings":
            codes = self._warnings()
            if args == ["clear"]:
                self.interrupted = False
            elif args:
                return "RJ", "BADCOMMAND"
            return "OK", " ".join([f"{len(codes):02d}", *codes])
        if cmd == "tools" and args[:1] == ["echo"]:
            return "OK", " ".join(args[1:]) or "0"
        return "RJ", "BADCOMMAND"

    def _note_interrupt(self) -> None:
        if self.world.table_busy():
            self.interrupted = True

    def _warnings(self) -> list[str]:
        codes = []
        if not self.world.table_homed:
            codes.append("WR")
        if self.interrupted:
            codes.append("NI")
        return codes

    def _format(self, axis: int, msg_id: str | None, flag: str, data: str, checksummed: bool) -> bytes:
        status = "BUSY" if self.world.table_busy() else "IDLE"
        warnings = self._warnings()
        warn = warnings[0] if warnings else "--"
        parts = [f"{self.device:02d}", str(axis)]
        if msg_id is not None:
            parts.append(msg_id)
        parts += [flag, status, warn, data]
        body = " ".join(parts)
        if checksummed:
            body += f":{zaber_checksum(body.encode('ascii')):02X}"
        return f"@{body}\r\n".encode("ascii")


def simulate(world: World, slot: SimSlot, options: Mapping[str, Any]) -> TableSimulator:
    """The step table of a simulated rig (``options``: ``device``, ``axis``)."""
    return TableSimulator(world, slot.clock, host=slot.host, port=slot.port, in_process=slot.in_process, **options)

"""ZaberTable driver against TableSimulator over real loopback sockets."""

from __future__ import annotations

import pytest

from drivers.base import InstrumentError, InstrumentLinkLost, InstrumentRejected, InstrumentTimeout, StepTable
from drivers.clock import VirtualClock
from drivers.sim.table_sim import TableSimulator
from drivers.sim.world import SensorTruth, World
from drivers.zaber_table import ZaberTable, format_command, parse_reply


def _truth() -> SensorTruth:
    chans = ("HJX", "HJY", "HJZ", "HNX", "HNY", "HNZ")
    return SensorTruth("0083", dict.fromkeys(chans, 200000.0), dict.fromkeys(chans, True))


async def _rig(**table_kw):
    clock = VirtualClock(start=1_700_000_000.0)
    world = World(clock, _truth())
    sim = TableSimulator(world)
    await sim.start()
    table = ZaberTable("table", sim.url, None, clock, **table_kw)
    await table.connect()
    return clock, world, sim, table


async def _until(clock: VirtualClock, cond, limit: float = 50.0) -> None:
    """Wait (simulated time) until ``cond()`` holds."""
    t_end = clock.monotonic() + limit
    while not cond():
        assert clock.monotonic() < t_end, "condition not reached"
        await clock.sleep(0.05)


def test_wire_format_and_parsing():
    assert format_command(1, 0, "move rel 1000", with_checksum=True).startswith(b"/1 0 move rel 1000:")
    # a worked example: "/1 move rel 1000:B4" (checksum over what sits between / and :)
    from drivers.zaber_table import checksum

    assert checksum(b"1 move rel 1000") == 0xB4
    r = parse_reply(b"@01 1 OK BUSY -- 0\r\n")
    assert (r.device, r.axis, r.message_id, r.flag, r.status, r.warning, r.data) == (
        1,
        1,
        None,
        "OK",
        "BUSY",
        "--",
        "0",
    )
    r = parse_reply(b"@01 1 12 RJ IDLE WR BADDATA\r\n")
    assert r.message_id == 12 and not r.ok and r.warning == "WR" and r.data == "BADDATA"
    r = parse_reply(b"@01 1 07 OK IDLE -- 02 WR NI")
    assert r.message_id == 7 and r.data == "02 WR NI"
    for bad in (
        b"@01 1 OK",
        b"#01 1 info",
        b"@01 1 OK BU\xd3Y -- 0\r\n",
        b"@01 1 XX IDLE -- 0",
        b"@01 1 OK IDLE -- 0:00",
    ):
        with pytest.raises(ValueError):
            parse_reply(bad)


async def test_home_move_position_and_busy():
    clock, world, sim, table = await _rig()
    try:
        assert isinstance(table, StepTable)
        assert await table.position() == 0
        assert await table.warnings() == ["WR"]  # not homed yet
        await table.home()
        assert await table.warnings() == []
        await table.move_relative(1000)
        assert await table.is_busy()
        await table.wait_idle(10.0)
        assert await table.position() == 1000 == world.table_position_um()
        await table.move_absolute(-2000)
        await table.wait_idle(10.0)
        assert await table.position() == -2000
        assert await table.limits() == (-10000, 10000)
        # stop mid-move: the table stays where it was, with the NI warning
        await table.move_relative(5000)
        await clock.sleep(1.0)
        await table.stop()
        assert not await table.is_busy()
        pos = await table.position()
        assert -2000 < pos < 3000
        assert await table.warnings(clear=True) == ["NI"]
        assert await table.warnings() == []
        assert sim.commands.count("move rel 1000") == 1
    finally:
        await table.close()
        await sim.stop()


async def test_rejections_name_instrument_and_url():
    _, world, sim, table = await _rig()
    try:
        with pytest.raises(InstrumentRejected) as exc:
            await table.move_absolute(20_000)  # beyond +10 mm travel
        assert "BADDATA" in str(exc.value) and "table" in str(exc.value) and sim.url in str(exc.value)
        await table.home()
        with pytest.raises(InstrumentRejected, match="BADDATA"):
            await table.move_relative(-10_001)
        with pytest.raises(InstrumentRejected, match="BADCOMMAND"):
            await table.command("fly away")
        assert world.table_position_um() == 0
    finally:
        await table.close()
        await sim.stop()


async def test_checksummed_exchange():
    _, _, sim, table = await _rig(use_checksum=True)
    try:
        await table.move_absolute(3000)
        await table.wait_idle(10.0)
        assert await table.position() == 3000
        assert table.last_reply is not None and table.last_reply.ok
    finally:
        await table.close()
        await sim.stop()


async def test_stall_times_out_then_recovers_skipping_stale_reply():
    # Speed 20: the 2 s (clock) timeout lasts 0.1 s real, above the driver's real-time floor.
    _, _, sim, table = await _rig(timeout=2.0)
    try:
        sim.faults.stall = True
        with pytest.raises(InstrumentTimeout) as exc:
            await table.position()
        assert "table" in str(exc.value) and sim.url in str(exc.value)
        sim.faults.stall = False
        # a reply slower than the timeout arrives late; the next command must not take it for its own
        sim.faults.reply_delay_s = 3.0
        with pytest.raises(InstrumentTimeout):
            await table.command("get limit.max", repeatable=False)
        sim.faults.reply_delay_s = 0.0
        assert await table.position() == 0
    finally:
        await table.close()
        await sim.stop()


async def test_slow_replies_within_timeout():
    _, _, sim, table = await _rig(timeout=6.0)
    try:
        sim.faults.reply_delay_s = 1.0  # 50 ms real, the timeout lasts 300 ms real
        await table.move_absolute(1000)
        assert await table.position() >= 0
    finally:
        await table.close()
        await sim.stop()


async def test_reconnect_after_link_drop():
    clock, _, sim, table = await _rig(reconnect_attempts=3)
    try:
        sim.faults.drop_link = True
        await _until(clock, lambda: sim.client_count == 0 and sim.drops == 1)
        with pytest.raises(InstrumentLinkLost) as exc:  # refused while the fault lasts
            await table.position()
        assert sim.url in str(exc.value)
        # drop again while a command is waiting to reconnect: it succeeds once the link is back
        task = __import__("asyncio").create_task(table.position())
        await clock.sleep(0.3)
        sim.faults.drop_link = False
        assert await task == 0
        assert table.reconnects >= 1 and sim.connections_accepted >= 2
    finally:
        await table.close()
        await sim.stop()


async def test_corrupted_replies_skipped():
    _, world, sim, table = await _rig()
    try:
        await table.home()
        sim.faults.corrupt_every = 2
        for _ in range(10):
            assert await table.position() == 0
        assert table.corrupted >= 4
        # a garbled reply to a relative move is reported, never repeated (it would move twice)
        sim.faults.corrupt_every = 1
        with pytest.raises(InstrumentError, match="garbled"):
            await table.move_relative(1000)
        sim.faults.corrupt_every = 0
        await table.wait_idle(10.0)
        assert await table.position() == 1000 == world.table_position_um()
        assert sim.commands.count("move rel 1000") == 1
    finally:
        await table.close()
        await sim.stop()

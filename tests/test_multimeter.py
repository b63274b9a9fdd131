"""METRAHIT codecs, the Metrahit driver against MultimeterSimulator, and the heat-up test."""

from __future__ import annotations

import random

import pytest

from drivers.base import InstrumentTimeout, Thermometer
from drivers.clock import VirtualClock
from drivers.metrahit import BD232Codec, Metrahit, MultimeterCodec, SendModeCodec
from drivers.metrahit.bd232 import decode_bd232_wire, encode_bd232_reply, encode_bd232_request
from drivers.metrahit.send_mode import encode_send_mode
from drivers.modbus_controller import ModbusTemperatureController
from drivers.sim.controller_sim import ControllerSimulator
from drivers.sim.multimeter_sim import MultimeterSimulator
from drivers.sim.world import SensorTruth, World

EXAMPLE = bytes.fromhex("0E 32 30 30 30 35 34 33 32 30 30 31 34")  # 23.45 °C in send mode (digits LSB first)


def _truth() -> SensorTruth:
    chans = ("HJX", "HJY", "HJZ", "HNX", "HNY", "HNZ")
    return SensorTruth("0083", dict.fromkeys(chans, 200000.0), dict.fromkeys(chans, True))


def _world() -> tuple[VirtualClock, World]:
    clock = VirtualClock(start=1_700_000_000.0)
    return clock, World(clock, _truth())


async def _rig(*, mode: str = "send_mode", interval_s: float = 1.0, **kw):
    clock, world = _world()
    sim = MultimeterSimulator(world, mode=mode, interval_s=interval_s)
    await sim.start()
    meter = Metrahit("multimeter", sim.url, None, clock, codec=mode, **kw)
    await meter.connect()
    return clock, world, sim, meter


# ------------------------------------------------------------------ codecs
def test_send_mode_example_and_encoding():
    codec = SendModeCodec()
    assert isinstance(codec, MultimeterCodec) and codec.request() is None
    (r,) = codec.feed(EXAMPLE)
    assert r.is_temperature and r.value == pytest.approx(23.45) and r.model == 0x0E and r.interval_s == 1.0
    assert encode_send_mode(23.45) == EXAMPLE
    (neg,) = codec.feed(encode_send_mode(-7.5))
    assert neg.value == pytest.approx(-7.5)
    fahrenheit = bytearray(EXAMPLE)
    fahrenheit[4] = 0x30 | 4  # range 4: °F
    (f,) = codec.feed(bytes(fahrenheit))
    assert f.value == pytest.approx((23.45 - 32) * 5 / 9)
    (ol,) = codec.feed(encode_send_mode(None))
    assert ol.overload and ol.value is None
    assert codec.corrupted == 0


def test_send_mode_resync_and_garbage():
    codec = SendModeCodec()
    # a tail of a message, a message split across feeds, a message broken by a lost byte
    assert codec.feed(EXAMPLE[6:] + EXAMPLE[:5]) == []
    assert [r.value for r in codec.feed(EXAMPLE[5:])] == [pytest.approx(23.45)]
    broken = EXAMPLE[:7] + EXAMPLE[8:]  # 12 bytes: the next start byte arrives too early
    out = codec.feed(broken + encode_send_mode(30.0))
    assert [r.value for r in out] == [pytest.approx(30.0)]
    bad_digit = bytearray(EXAMPLE)
    bad_digit[6] = 0x3C  # BCD 12: impossible
    assert codec.feed(bytes(bad_digit)) == []
    assert codec.corrupted >= 3
    rng = random.Random(1)
    noise = bytes(rng.randrange(64) for _ in range(5000))
    codec.feed(noise)  # must not raise
    assert [r.value for r in codec.feed(EXAMPLE * 2)][-1] == pytest.approx(23.45)


def test_bd232_encoding_and_replies():
    wire = encode_bd232_request(15, 3)
    assert len(wire) == 42 and wire[:6] == bytes.fromhex("ff ff ff ff f0 f0")
    assert decode_bd232_wire(wire) == [0x3F, 0x2B, 0x3F, 3, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x14]
    codec = BD232Codec()
    reply = encode_bd232_reply(15, 8, [0, 0x12, 0x10, 5, 4, 3, 2, 0, 0])
    (r,) = codec.feed(b"\x11\x22" + reply)  # leading junk is slid over
    assert r.is_temperature and r.value == pytest.approx(23.45)
    damaged = bytearray(reply)
    damaged[8] ^= 0x01
    assert codec.feed(bytes(damaged)) == [] and codec.corrupted >= 2


# ------------------------------------------------------------------ driver against the simulator
async def test_stream_readings_follow_the_world():
    clock, world, sim, meter = await _rig()
    try:
        assert isinstance(meter, Thermometer)
        r1 = await meter.read_temperature()
        assert r1.celsius == pytest.approx(world.chamber_c() + world.probe_offset_c, abs=0.15)
        assert abs(r1.ts - clock.now()) < 5.0
        await clock.sleep(5.0)
        r2 = await meter.read_temperature()
        assert r2.ts > r1.ts and meter.readings >= 4 and meter.corrupted == 0
    finally:
        await meter.close()
        await sim.stop()


async def test_stall_times_out_and_names_instrument():
    _, _, sim, meter = await _rig(timeout=3.0)  # 3 s clock = 0.15 s real
    try:
        sim.faults.stall = True
        with pytest.raises(InstrumentTimeout) as exc:
            for _ in range(3):  # the last message is fresh for up to 3 s
                await meter.read_temperature()
                await meter.clock.sleep(2.0)
        assert "multimeter" in str(exc.value) and sim.url in str(exc.value)
        sim.faults.stall = False
        assert (await meter.read_temperature()).celsius > 10.0
        sim.function = 0x01  # rotary switch away from temperature
        with pytest.raises(InstrumentTimeout, match="function 0x01"):
            await meter.clock.sleep(4.0)
            await meter.read_temperature()
    finally:
        await meter.close()
        await sim.stop()


async def test_reconnect_after_link_drop():
    clock, _, sim, meter = await _rig()
    try:
        sim.faults.drop_link = True
        await clock.sleep(3.0)
        assert sim.client_count == 0
        sim.faults.drop_link = False
        before = meter.readings
        t_end = clock.monotonic() + 120.0  # backoff, plus pyserial's socket close (0.3 s real)
        while meter.reconnects < 1 or meter.readings <= before:
            assert clock.monotonic() < t_end, "no readings after the link came back"
            await clock.sleep(0.5)
        assert (await meter.read_temperature()).celsius > 10.0
    finally:
        await meter.close()
        await sim.stop()


async def test_corrupted_messages_skipped_and_slow_stream():
    clock, world, sim, meter = await _rig()
    try:
        sim.faults.corrupt_every = 3
        seen = []
        for _ in range(12):
            await clock.sleep(1.0)
            seen.append((await meter.read_temperature()).celsius)
        assert meter.corrupted >= 3
        assert all(abs(c - (world.chamber_c() + world.probe_offset_c)) < 0.2 for c in seen)
        sim.faults.corrupt_every = 0
        sim.faults.reply_delay_s = 0.5
        await clock.sleep(3.0)
        assert (await meter.read_temperature()).celsius > 10.0
    finally:
        await meter.close()
        await sim.stop()


async def test_bd232_polled_mode():
    clock, world, sim, meter = await _rig(mode="bd232", poll_interval=1.0)
    try:
        r = await meter.read_temperature()
        assert r.celsius == pytest.approx(world.chamber_c() + world.probe_offset_c, abs=0.15)
        assert meter.codec.model == 14  # from the func 3 hello
        sim.faults.corrupt_every = 2
        await clock.sleep(10.0)
        assert (await meter.read_temperature()).celsius > 10.0 and meter.corrupted >= 1
    finally:
        await meter.close()
        await sim.stop()


# ------------------------------------------------------------------ heat-up: the probe follows with a lag
async def test_heat_chamber_to_45_multimeter_follows_with_lag():
    clock, world = _world()
    ctl_sim = ControllerSimulator(world)
    dmm_sim = MultimeterSimulator(world, interval_s=10.0)
    await ctl_sim.start()
    await dmm_sim.start()
    ctl = ModbusTemperatureController("temperature", ctl_sim.url, None, clock)
    meter = Metrahit("multimeter", dmm_sim.url, None, clock, timeout=30.0)
    await ctl.connect()
    await meter.connect()
    try:
        start = (await meter.read_temperature()).celsius
        assert start == pytest.approx(15.0 + world.probe_offset_c, abs=0.2)
        await ctl.set_setpoint(45.0)
        await ctl.run()
        t0 = clock.now()
        samples: list[tuple[float, float, float]] = []  # (elapsed s, PV, probe)
        while clock.now() - t0 < 5400.0:
            await clock.sleep(300.0)
            pv = await ctl.read_process_value()
            probe = (await meter.read_temperature()).celsius
            samples.append((clock.now() - t0, pv, probe))
        probes = [p for _, _, p in samples]
        # rises toward 45, never ahead of the controller's own probe, which sits nearer the lamps
        assert all(b > a - 0.15 for a, b in zip(probes, probes[1:], strict=False))
        assert all(probe < pv + 0.1 for _, pv, probe in samples)
        assert samples[0][2] < 42.0  # after 5 min the chamber is still well short of 45
        assert abs(samples[-1][2] - 45.0) < 1.0 and abs(samples[-1][1] - 45.0) < 0.3
        t90 = next(t for t, _, p in samples if p >= start + 0.9 * (45.0 - start))
        assert 300.0 <= t90 <= 1800.0
        print(
            f"heat-up: probe t90 ≈ {t90:.0f} s; after {samples[-1][0]:.0f} s PV {samples[-1][1]:.2f} °C, "
            f"probe {samples[-1][2]:.2f} °C; corrupted {meter.corrupted}"
        )
    finally:
        await meter.close()
        await ctl.close()
        await dmm_sim.stop()
        await ctl_sim.stop()

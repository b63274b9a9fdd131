"""STDBIN V3 codec: layout, round trip, resync, corruption accounting, streaming, counter gaps."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from drivers.frame_accounting import CounterTracker
from drivers.stdbin import (
    FRAME_SIZE,
    StdbinDecoder,
    StdbinFloatDecoder,
    encode_float_frames,
    encode_frames,
    sniff_layout,
)


def make(n: int, first: int = 0, seed: int = 0) -> tuple[bytes, dict[str, np.ndarray]]:
    rng = np.random.default_rng(seed)
    counter = np.arange(first, first + n)
    truth = {
        "counter": counter.astype(np.uint32),
        "validity": (counter * 100).astype(np.uint32),
        "counts": rng.integers(-(2**31), 2**31 - 1, (n, 6)).astype(np.int32),
        "temps": rng.normal(20.0, 3.0, (n, 3)).astype(np.float32),
    }
    return encode_frames(truth["counter"], truth["validity"], truth["counts"], truth["temps"]), truth


def test_frame_layout_matches_the_reference_byte_for_byte():
    data = encode_frames(
        np.array([7]),
        np.array([1234]),
        np.arange(1, 7, dtype=np.int32)[None, :] * -3,
        np.array([[20.5, 21.0, 25.25]], np.float32),
    )
    assert len(data) == FRAME_SIZE
    # Built independently with struct, field by field as in the module's frame layout.
    body = b"IX" + struct.pack(">BIIIHII", 3, 1 << 25, 1 << 31, 0, 65, 1234, 7)
    body += struct.pack(">3f", 20.5, 21.0, 25.25) + struct.pack(">6i", -3, -6, -9, -12, -15, -18)
    assert len(body) == 61
    assert data == body + struct.pack(">I", sum(body) & 0xFFFFFFFF)


def test_round_trip_and_wrapping_counters():
    data, truth = make(1000, first=2**32 - 500)
    out = StdbinDecoder().feed(data)
    assert len(out) == 1000 and out.corrupted == 0 and out.skipped_bytes == 0
    np.testing.assert_array_equal(out.counter, (np.arange(1000) + 2**32 - 500) % 2**32)
    np.testing.assert_array_equal(out.counts, truth["counts"])
    np.testing.assert_array_equal(out.temperatures, truth["temps"])
    np.testing.assert_array_equal(out.validity_ticks, truth["validity"])
    assert (
        out.counts.dtype == np.int32
        and out.counter.dtype == np.uint32
        and out.temperatures.dtype == np.float32
    )


def test_resync_after_garbage():
    data, truth = make(50)
    rng = np.random.default_rng(3)
    garbage = rng.integers(0, 256, 333).astype(np.uint8).tobytes() + b"IX\x03IXIX" + b"IX"
    stream = garbage + data[: 20 * FRAME_SIZE] + b"\x00IX\x03" * 7 + data[20 * FRAME_SIZE :]
    dec = StdbinDecoder()
    out = dec.feed(stream)
    np.testing.assert_array_equal(out.counter, truth["counter"])
    np.testing.assert_array_equal(out.counts, truth["counts"])
    assert out.skipped_bytes == len(garbage) + 28
    assert dec.pending_bytes == 0


def test_corrupted_frame_is_counted_and_skipped_without_losing_neighbours():
    data, truth = make(300)
    buf = bytearray(data)
    bad = [0, 17, 18, 150, 299]
    positions = [0, 30, 64, 1, 15]  # sync byte, data, checksum, sync 'X', size field
    for k, off in zip(bad, positions, strict=True):
        buf[k * FRAME_SIZE + off] ^= 0x21
    dec = StdbinDecoder()
    out = dec.feed(bytes(buf))
    dec.feed(make(1, first=300)[0])  # the gap after the last frame closes with the next good frame
    good = np.setdiff1d(np.arange(300), bad)
    np.testing.assert_array_equal(out.counter, good)
    np.testing.assert_array_equal(out.counts, truth["counts"][good])
    assert dec.stats.corrupted == len(bad)
    assert dec.stats.skipped_bytes == len(bad) * FRAME_SIZE


def test_frames_split_across_feeds_at_every_offset():
    data, truth = make(40)
    for chunk in (1, 7, 64, 65, 66, 1000):
        dec = StdbinDecoder()
        parts = [dec.feed(data[i : i + chunk]) for i in range(0, len(data), chunk)]
        counters = np.concatenate([p.counter for p in parts])
        counts = np.concatenate([p.counts for p in parts])
        np.testing.assert_array_equal(counters, truth["counter"], err_msg=f"chunk {chunk}")
        np.testing.assert_array_equal(counts, truth["counts"])
        assert dec.stats.corrupted == 0 and dec.stats.skipped_bytes == 0


def test_random_damage_fuzz_recovers_every_intact_frame():
    rng = np.random.default_rng(11)
    data, truth = make(5000, seed=5)
    buf = bytearray(data)
    bad = np.sort(rng.choice(5000, 200, replace=False))
    for k in bad:
        buf[int(k) * FRAME_SIZE + int(rng.integers(0, FRAME_SIZE))] ^= int(rng.integers(1, 256))
    dec = StdbinDecoder()
    cuts = np.sort(rng.choice(len(buf), 300, replace=False))
    parts = [dec.feed(bytes(buf[a:b])) for a, b in zip(np.r_[0, cuts], np.r_[cuts, len(buf)], strict=True)]
    counters = np.concatenate([p.counter for p in parts])
    np.testing.assert_array_equal(counters, np.setdiff1d(np.arange(5000), bad))
    expected_corrupt = len(bad) - (1 if bad[-1] == 4999 else 0)  # a trailing gap is still open
    assert dec.stats.corrupted == expected_corrupt
    assert sum(p.corrupted for p in parts) == expected_corrupt


def test_large_feed_spanning_internal_blocks():
    data, truth = make(20_000)
    buf = bytearray(data)
    buf[5000 * FRAME_SIZE + 40] ^= 1  # near the first internal block edge (2**18 bytes ≈ frame 4033)
    buf[4033 * FRAME_SIZE + 3] ^= 1
    out = StdbinDecoder().feed(bytes(buf))
    np.testing.assert_array_equal(out.counter, np.setdiff1d(np.arange(20_000), [4033, 5000]))
    assert out.corrupted == 2


def test_reset_discards_a_partial_frame():
    data, _ = make(3)
    dec = StdbinDecoder()
    assert len(dec.feed(data[:100])) == 1
    assert dec.pending_bytes == 35
    dec.reset()
    out = dec.feed(data[2 * FRAME_SIZE :])
    np.testing.assert_array_equal(out.counter, [2])
    assert dec.stats.skipped_bytes == 35


def test_float_blocks_decoder_converts_with_nominal_factors():
    n = 20
    rate = np.tile(np.array([[0.01, -0.02, 0.5]], np.float32), (n, 1))  # deg/s
    acc = np.tile(np.array([[0.1, -0.2, 9.81]], np.float32), (n, 1))  # m/s²
    temps = np.full((n, 3), 21.0, np.float32)
    data = encode_float_frames(np.arange(n), np.arange(n) * 100, rate, acc, temps)
    nominal = {"HJX": 2e5, "HJY": 2e5, "HJZ": 2e5, "HNX": 4e5, "HNY": 4e5, "HNZ": 4e5}
    out = StdbinFloatDecoder(nominal).feed(data)
    assert len(out) == n
    expected = np.rint(np.r_[rate[0].astype(np.float64) * np.pi / 180 * 2e5, acc[0].astype(np.float64) * 4e5])
    np.testing.assert_array_equal(out.counts[0], expected.astype(np.int32))
    # the layouts share the 65-byte size; masks keep them apart
    assert len(StdbinDecoder().feed(data)) == 0
    assert sniff_layout(data) == "float"
    assert sniff_layout(make(3)[0]) == "raw"
    assert sniff_layout(b"garbage" * 30) is None
    with pytest.raises(ValueError):
        StdbinFloatDecoder({"HJX": 1.0})


def test_counter_tracker_separates_dropped_from_corrupted():
    tr = CounterTracker()
    assert tr.update(np.array([10, 11, 12], np.uint32)) == (0, 0)
    # 13 corrupted (decoder saw and rejected it), 14..15 never arrived
    assert tr.update(np.array([16, 17], np.uint32), corrupted=1) == (3, 2)
    # across batches and the 2**32 wrap
    tr.last = 2**32 - 2
    assert tr.update(np.array([2**32 - 1, 0, 3], np.uint32)) == (2, 2)
    # the unit restarted: a reset, not four billion drops
    assert tr.update(np.array([0, 1], np.uint32)) == (0, 0)
    assert tr.resets == 1
    assert tr.missing == 5 and tr.dropped == 4
    # corruption that showed no counter gap (garbage) does not hide a later drop
    tr.update(np.array([2, 3], np.uint32), corrupted=2)
    assert tr.update(np.array([6], np.uint32)) == (2, 2)

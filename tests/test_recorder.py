"""Recorder and time base: SDS archive of int32 counts, contiguous across chunks, gaps, midnight, jitter."""

from __future__ import annotations

import asyncio

import numpy as np
import obspy
import pytest

from drivers.base import FrameBatch
from drivers.clock import ManualClock
from rig.engine.recorder import Recorder, sds_path
from rig.engine.timebase import TimeBase, Unwrapper
from tests.recorder_frames import frames

FS = 100.0




def test_timebase_within_1ms_under_20ms_jitter():
    rng = np.random.default_rng(1)
    t0 = 1_765_000_000.123
    tb = TimeBase()
    for b in frames(0, 20000, t0, rng, jitter=0.020, per_batch=1):
        tb.observe(b.validity_ticks.astype(np.int64), b.host_time)
    truth = t0 + np.arange(0, 20000, 997) / FS
    est = tb.times(np.arange(0, 20000, 997) * 100)
    assert np.max(np.abs(est - truth)) < 1e-3


def test_unwrapper_handles_the_uint32_wrap():
    u = Unwrapper()
    a = u(np.array([2**32 - 2, 2**32 - 1], dtype=np.uint32))
    b = u(np.array([0, 1], dtype=np.uint32))
    assert list(np.concatenate([a, b])) == [2**32 - 2, 2**32 - 1, 2**32, 2**32 + 1]


def _read(root, cha):
    st = obspy.Stream()
    for f in sorted(root.rglob(f"*.{cha}.D.*")):
        st += obspy.read(str(f))
    return st


def test_chunks_read_back_contiguous_with_gap_for_dropped_frames(tmp_path):
    clock = ManualClock(start=1_765_000_000.0)
    rec = Recorder(tmp_path, clock, station="I0083", chunk_s=10.0)
    rng = np.random.default_rng(0)
    t_pu = 1_765_000_000.0
    batches = frames(0, 3000, t_pu, rng, jitter=0.005)
    # drop frames 1500..1549 (five batches)
    kept = [b for b in batches if not 1500 <= int(b.counter[0]) < 1550]

    async def go():
        for i, b in enumerate(kept):
            rec.add(b)
            if i % 37 == 0:
                await rec.flush()
        await rec.close()

    asyncio.run(go())
    assert rec.stats.dropped == 50 and rec.stats.frames == 2950 and rec.stats.written == 2950
    st = _read(tmp_path, "HJY")
    st.merge()
    st = st.split()
    assert len(st) == 2  # one gap, no overlaps
    assert [tr.stats.npts for tr in st] == [1500, 1450]
    assert st[0].stats.sampling_rate == FS
    assert abs(st[0].stats.starttime.timestamp - t_pu) < 0.006
    assert st[0].data.dtype == np.int32
    expected = (np.arange(0, 1500) * 2 % 1000 - 500).astype(np.int32)
    assert np.array_equal(st[0].data, expected)
    assert st[0].stats.mseed.encoding == "STEIM2"


def test_split_at_utc_midnight(tmp_path):
    midnight = 1_765_238_400.0  # 2025-12-09T00:00:00Z
    t_pu = midnight - 5.0
    clock = ManualClock(start=t_pu)
    rec = Recorder(tmp_path, clock, station="I0083")
    rng = np.random.default_rng(0)

    async def go():
        for b in frames(0, 1000, t_pu, rng):
            rec.add(b)
        await rec.close()

    asyncio.run(go())
    day1 = sds_path(tmp_path, "XX", "I0083", "00", "HNZ", midnight - 1)
    day2 = sds_path(tmp_path, "XX", "I0083", "00", "HNZ", midnight + 1)
    assert day1.name.endswith(".342") and day2.name.endswith(".343")
    a, b = obspy.read(str(day1))[0], obspy.read(str(day2))[0]
    assert a.stats.npts == 500 and b.stats.npts == 500
    assert b.stats.starttime.timestamp == pytest.approx(midnight, abs=1e-6)


def test_recorded_times_within_1ms_of_truth_with_20ms_arrival_jitter(tmp_path):
    t_pu = 1_765_000_000.5
    clock = ManualClock(start=t_pu)
    rec = Recorder(tmp_path, clock, station="I0083", chunk_s=5.0)
    rng = np.random.default_rng(7)

    async def go():
        for i, b in enumerate(frames(0, 6000, t_pu, rng, jitter=0.020, per_batch=5)):
            rec.add(b)
            if i % 100 == 99:
                await rec.flush()
        await rec.close()

    asyncio.run(go())
    st = _read(tmp_path, "HNZ")
    st.merge()
    assert len(st) == 1 and st[0].stats.npts == 6000
    true_times = t_pu + np.arange(6000) / FS
    recorded = st[0].stats.starttime.timestamp + np.arange(6000) / FS
    assert np.max(np.abs(recorded - true_times)) < 1e-3


def test_frames_added_while_a_flush_is_writing_are_kept(tmp_path, monkeypatch):
    """A batch arriving during a (slow) write goes into the next chunk, never lost or written twice."""
    t_pu = 1_765_000_000.0
    clock = ManualClock(start=t_pu)
    rec = Recorder(tmp_path, clock, station="I0083")
    rng = np.random.default_rng(3)
    batches = frames(0, 4000, t_pu, rng)
    write = rec._write_pending

    def slow_write(pending):
        import time

        time.sleep(0.002)  # a slow disk: the event loop goes on taking frames meanwhile (real loop, a thread)
        return write(pending)

    monkeypatch.setattr(rec, "_write_pending", slow_write)

    async def go():
        flushes = []
        for i, b in enumerate(batches):
            rec.add(b)
            if i % 50 == 0:
                flushes.append(asyncio.create_task(rec.flush()))
            await asyncio.sleep(0)
        await asyncio.gather(*flushes)
        await rec.close()

    asyncio.run(go())
    assert rec.stats.written == rec.stats.frames == 4000
    st = _read(tmp_path, "HJX")
    st.merge()
    assert len(st) == 1 and st[0].stats.npts == 4000
    assert np.array_equal(st[0].data, (np.arange(4000) * 1 % 1000 - 500).astype(np.int32))


def test_imu_restart_starts_a_new_time_base(tmp_path):
    t_pu = 1_765_000_000.0
    clock = ManualClock(start=t_pu)
    rec = Recorder(tmp_path, clock, station="I0083")
    rng = np.random.default_rng(4)
    first = frames(0, 1000, t_pu, rng)
    second = frames(0, 500, t_pu + 30.0, rng)  # powered up again 30 s later: counter from 0

    async def go():
        for b in first + second:
            rec.add(b)
        await rec.close()

    asyncio.run(go())
    assert rec.stats.epochs == 1 and rec.stats.written == 1500
    st = _read(tmp_path, "HNX")
    st.merge()
    st = st.split()
    assert [tr.stats.npts for tr in st] == [1000, 500]
    assert st[1].stats.starttime.timestamp == pytest.approx(t_pu + 30.0, abs=0.002)


# ---------------------------------------------------------------- all channels flushed together (a kill mid-write)
def noisy_frames(n: int, t_power_up: float, seed: int, per_batch: int = 10) -> list[FrameBatch]:
    """Frames whose counts carry real noise, so STEIM2 packs ~100 samples per 512-byte record."""
    rng = np.random.default_rng(seed)
    out = []
    for b0 in range(0, n, per_batch):
        c = np.arange(b0, min(n, b0 + per_batch), dtype=np.int64)
        counts = rng.integers(-2**20, 2**20, size=(len(c), 6)).astype(np.int32)
        out.append(FrameBatch(counter=c.astype(np.uint32), validity_ticks=(c * 100).astype(np.uint32),
                              counts=counts, temperatures=None,
                              host_time=np.full(len(c), t_power_up + c[-1] / FS + 0.001)))
    return out


class Killed(Exception):
    """The process dies here (SIGKILL or power loss) in the middle of a write."""


def dying_open(budget: dict[str, int]):
    """An ``open`` whose files pass ``budget['records']`` writes to the OS, then die half-way through one."""
    real_open = open

    class Dying:
        def __init__(self, fh) -> None:
            self.fh, self.name = fh, fh.name

        def write(self, b) -> int:
            b = bytes(b)
            if budget.get("dead"):
                raise Killed  # a dead process writes nothing more
            if budget["records"] <= 0:
                self.fh.write(b[: len(b) // 2])  # a torn record
                self.fh.flush()
                budget["dead"] = 1
                raise Killed
            budget["records"] -= 1
            n = self.fh.write(b)
            self.fh.flush()
            return n

        def fileno(self) -> int:
            return self.fh.fileno()

        def flush(self) -> None:
            # a write called back from C (ObsPy's encoder) cannot raise through it: die here instead
            if budget.get("dead"):
                raise Killed
            self.fh.flush()

        def close(self) -> None:
            self.fh.close()

        def __enter__(self):
            return self

        def __exit__(self, *exc) -> None:
            self.fh.close()

    return lambda path, mode="r", *a, **kw: Dying(real_open(path, mode, *a, **kw))


@pytest.mark.parametrize("records_before_kill", [1, 7, 13, 29, 41])
def test_a_kill_mid_flush_leaves_channels_ending_within_one_record(tmp_path, monkeypatch, records_before_kill):
    import rig.engine.recorder as recorder_module
    from analysis.mseed_records import check_whole, scan_file
    from drivers.base import CHANNELS
    from rig.engine.repair import repair_archive

    t_pu = 1_765_000_000.0
    rec = Recorder(tmp_path, ManualClock(start=t_pu), station="I0083")
    batches = noisy_frames(2000, t_pu, seed=records_before_kill)

    async def go() -> None:
        for b in batches[:100]:
            rec.add(b)
        await rec.flush()  # a first chunk on disk
        budget = {"records": records_before_kill}
        monkeypatch.setattr(recorder_module, "open", dying_open(budget), raising=False)
        for b in batches[100:]:
            rec.add(b)
        with pytest.raises(Killed):
            await rec.flush()

    asyncio.run(go())

    def whole_ends() -> dict[str, float]:
        out = {}
        for cha in CHANNELS:
            r = scan_file(next(tmp_path.rglob(f"*.{cha}.D.*")))
            out[cha] = float(r.end[: r.good_prefix()].max())
        return out

    files = [scan_file(f) for f in tmp_path.rglob("*.D.*")]
    longest = max(float((r.npts[: r.good_prefix()] / r.rate[: r.good_prefix()]).max()) for r in files)
    assert longest < 2.0  # records of ~1 s: "within one record" is a real bound, not a chunk
    ends = whole_ends()
    assert max(ends.values()) - min(ends.values()) <= longest + 1e-6, ends

    repair_archive(tmp_path)
    for cha in CHANNELS:
        check_whole(next(tmp_path.rglob(f"*.{cha}.D.*")))
    ends = whole_ends()
    assert max(ends.values()) - min(ends.values()) <= longest + 1e-6


# ---------------------------------------------------------------- timing quality (blockette 1001)
def test_timing_quality_mapping_follows_the_documented_decades():
    from rig.engine.timebase import timing_quality

    assert [timing_quality(r) for r in (5e-5, 1e-4, 1e-3, 1e-2, 0.1, 1.0, 10.0, 100.0)] == \
        [100, 100, 80, 60, 40, 20, 0, 0]
    assert timing_quality(float("inf")) == 0 and timing_quality(float("nan")) == 0


def _record_infos(path) -> list[dict]:
    from obspy.io.mseed.util import get_record_information

    infos, offset, size = [], 0, path.stat().st_size
    while offset < size:
        info = get_record_information(str(path), offset)
        infos.append(info)
        offset += info["record_length"]
    return infos


@pytest.mark.parametrize("jitter", [0.002, 0.5])
def test_records_carry_a_timing_quality_that_bounds_the_true_time_error(tmp_path, jitter):
    """Blockette 1001 quality and the clock-locked flag, read back with ObsPy, are honest about the error."""
    from obspy.io.mseed.util import get_flags

    t_pu = 1_765_000_000.25
    rec = Recorder(tmp_path, ManualClock(start=t_pu), station="I0083", chunk_s=5.0)
    rng = np.random.default_rng(11)

    async def go() -> None:
        for i, b in enumerate(frames(0, 6000, t_pu, rng, jitter=jitter, per_batch=5)):
            rec.add(b)
            if i % 100 == 99:
                await rec.flush()
        await rec.close()

    asyncio.run(go())
    path = next(tmp_path.rglob("*.HJZ.D.*"))
    infos = _record_infos(path)
    qualities = np.array([i["timing_quality"] for i in infos])
    locked = np.array([bool(i["io_and_clock_flags"] & 0x20) for i in infos])
    st = obspy.read(str(path)).merge()
    error = abs(st[0].stats.starttime.timestamp - t_pu)  # the true offset of the recorded times
    # the worst quality in the file still claims no more accuracy than the times have
    claimed = 1e-4 * 10 ** ((100 - qualities.min() + 0.5) / 20)
    assert error <= claimed, (error, qualities)
    assert np.all(locked == (qualities >= 80))  # locked exactly where the fit is within 1 ms
    flags = get_flags(str(path))
    if jitter < 0.01:
        assert qualities.min() >= 80 and locked.all()
        assert flags["io_and_clock_flags_counts"]["clock_locked"] == len(infos)
    else:
        assert qualities.max() < 80 and not locked.any()
        assert qualities.min() > 0  # a poor fit is still a known one


def test_a_single_batch_has_unknown_timing_quality(tmp_path):
    t_pu = 1_765_000_000.0
    rec = Recorder(tmp_path, ManualClock(start=t_pu), station="I0083")
    rec.add(frames(0, 50, t_pu, np.random.default_rng(0), per_batch=50)[0])
    asyncio.run(rec.close())
    infos = _record_infos(next(tmp_path.rglob("*.HNX.D.*")))
    assert [i["timing_quality"] for i in infos] == [0] and not infos[0]["io_and_clock_flags"] & 0x20

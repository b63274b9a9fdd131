"""Reading an SDS archive by channel reads that channel's files only."""

from __future__ import annotations

import numpy as np
import obspy
import pytest

from analysis.io import AnalysisInputError, read_channel


def test_a_channel_is_read_from_its_own_files_only(tmp_path):
    day = tmp_path / "2026" / "XX" / "I0083"
    (day / "HJX.D").mkdir(parents=True)
    (day / "HJY.D").mkdir(parents=True)
    tr = obspy.Trace(np.arange(500, dtype=np.int32), header={"network": "XX", "station": "I0083", "location": "00",
                                                              "channel": "HJX", "sampling_rate": 100.0})
    tr.write(str(day / "HJX.D" / "XX.I0083.00.HJX.D.2026.349"), format="MSEED", encoding="STEIM2")
    (day / "HJY.D" / "XX.I0083.00.HJY.D.2026.349").write_bytes(b"not miniSEED at all" * 40)
    pieces = read_channel([tmp_path], "HJX")  # the broken HJY file is never opened
    assert len(pieces) == 1 and np.array_equal(pieces[0].data, np.arange(500))
    with pytest.raises(AnalysisInputError, match="HJY"):
        read_channel([tmp_path], "HJY")


def _write(path, data, start=0.0):
    tr = obspy.Trace(np.asarray(data, dtype=np.int32), header={"network": "XX", "station": "I0083", "location": "00",
                                                                "channel": "HJX", "sampling_rate": 100.0,
                                                                "starttime": obspy.UTCDateTime(start)})
    tr.write(str(path), format="MSEED", encoding="STEIM2", reclen=512)


def test_a_channel_read_again_unchanged_comes_from_memory_and_a_changed_file_is_read_anew(tmp_path, monkeypatch):
    import analysis.io as io

    f = tmp_path / "a.mseed"
    _write(f, np.arange(1000))
    calls = []
    real = io._read_channel
    monkeypatch.setattr(io, "_read_channel", lambda s, c, w: calls.append(c) or real(s, c, w))
    first = read_channel([f], "HJX")
    again = read_channel([f], "HJX")
    assert len(calls) == 1 and again[0].data is first[0].data
    with pytest.raises(ValueError, match="read-only"):
        first[0].data[0] = 5.0  # shared with later readers: nobody may change it
    _write(f, np.arange(2000) * 2)  # the recording grew: its size (and time) changed
    grown = read_channel([f], "HJX")
    assert len(calls) == 2 and np.array_equal(grown[0].data, np.arange(2000) * 2)


def test_the_cache_keeps_within_its_bound(tmp_path, monkeypatch):
    import analysis.io as io

    monkeypatch.setattr(io, "CACHE_BYTES", 3 * 1000 * 8)
    monkeypatch.setattr(io, "_cache", type(io._cache)())
    for i in range(5):
        _write(tmp_path / f"{i}.mseed", np.arange(1000) + i)
        read_channel([tmp_path / f"{i}.mseed"], "HJX")
    assert len(io._cache) == 3  # the two oldest went
    assert sum(p.data.nbytes for v in io._cache.values() for p in v) <= io.CACHE_BYTES


def test_day_files_back_to_back_join_as_obspy_merges_them_and_a_gap_or_overlap_still_goes_through_obspy(tmp_path):
    from analysis.io import _read_channel

    rng = np.random.default_rng(3)
    data = rng.integers(-1000, 1000, 3000)
    # three files back to back (the middle one starting at the next sample), as a run's day files are
    for i, (a, b) in enumerate([(0, 1000), (1000, 2200), (2200, 3000)]):
        _write(tmp_path / f"{i}.mseed", data[a:b], start=a / 100.0)
    joined = _read_channel([tmp_path], "HJX")
    st = obspy.read(str(tmp_path / "*.mseed"))
    st.merge(method=1)
    assert len(joined) == 1 and np.array_equal(joined[0].data, st[0].data.astype(np.float64))
    assert joined[0].start == pytest.approx(st[0].stats.starttime.timestamp, abs=1e-9)
    # a 5-sample gap: two pieces; an overlap of identical samples: one, as ObsPy's merge has them
    gap = tmp_path / "gap"
    gap.mkdir()
    _write(gap / "a.mseed", data[:1000])
    _write(gap / "b.mseed", data[1005:2000], start=10.05)
    assert [len(p.data) for p in _read_channel([gap], "HJX")] == [1000, 995]
    over = tmp_path / "over"
    over.mkdir()
    _write(over / "a.mseed", data[:1000])
    _write(over / "b.mseed", data[990:2000], start=9.9)
    (piece,) = _read_channel([over], "HJX")
    assert np.array_equal(piece.data, data[:2000])


def _trace(data, *, station="I0083", rate=100.0, start=0.0):
    return obspy.Trace(np.asarray(data, dtype=np.int32), header={
        "network": "XX", "station": station, "location": "00", "channel": "HJX", "sampling_rate": rate,
        "starttime": obspy.UTCDateTime(start)})


def test_one_channel_of_two_sensors_is_refused_not_pooled(tmp_path):
    # a file from another program may hold several sensors: pooling them is no sensor's noise
    f = tmp_path / "two.mseed"
    obspy.Stream([_trace(np.arange(3000)), _trace(np.arange(3000), station="I0025")]).write(str(f), format="MSEED")
    with pytest.raises(AnalysisInputError, match=r"channel HJX of 2 sensors \(XX.I0025.00.HJX, XX.I0083.00.HJX\)"):
        read_channel([f], "HJX")


def test_one_channel_at_two_sampling_rates_is_refused_with_where_each_starts(tmp_path):
    f = tmp_path / "rates.mseed"
    obspy.Stream([_trace(np.arange(3000)), _trace(np.arange(3000), rate=50.0, start=100.0)]).write(
        str(f), format="MSEED")
    # before: ObsPy's "Can not merge traces with same ids ... but differing sampling rates" as a traceback
    with pytest.raises(AnalysisInputError, match=r"2 sampling rates \(50 Hz from 1970-01-01T00:01:40, 100 Hz from"):
        read_channel([f], "HJX")

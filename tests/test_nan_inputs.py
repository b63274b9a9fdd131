"""NaN in the data: refused by analysis (exit 2), and dropped and counted by the float STDBIN decoder
instead of becoming -2147483648 counts."""

from __future__ import annotations

import numpy as np
import obspy
import pytest

from analysis.io import AnalysisInputError, read_channel
from analysis.psd import welch_psd
from drivers.frame_accounting import CounterTracker
from drivers.stdbin import StdbinFloatDecoder, encode_float_frames
from rig.cli import main

FS = 100.0
NOMINAL = {"HJX": 2e5, "HJY": 2e5, "HJZ": 2e5, "HNX": 4e5, "HNY": 4e5, "HNZ": 4e5}


def _float_mseed(tmp_path, bad: float):
    rng = np.random.default_rng(1)
    data = rng.standard_normal(40_000).astype(np.float32)
    data[1234] = bad
    tr = obspy.Trace(data=data, header={"network": "XX", "station": "IMU01", "location": "00", "channel": "HJX",
                                        "sampling_rate": FS, "starttime": obspy.UTCDateTime(1_700_000_000)})
    path = tmp_path / "float.mseed"
    tr.write(str(path), format="MSEED", encoding="FLOAT32")
    return path


@pytest.mark.parametrize("bad", [np.nan, np.inf])
@pytest.mark.parametrize("analysis", ["psd", "ord", "allan"])
def test_analysis_of_nan_data_exits_2(analysis, bad, tmp_path, capsys):
    path = _float_mseed(tmp_path, bad)
    rc = main(["analyze", analysis, str(path), "--channel", "HJX", "--segment-seconds", "60"]
              if analysis != "allan" else ["analyze", analysis, str(path), "--channel", "HJX"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    assert f"channel HJX in {path}: 1 of 40000 samples are NaN or infinite" in err


def test_read_channel_refuses_nan(tmp_path):
    with pytest.raises(AnalysisInputError, match="1 of 40000 samples are NaN or infinite"):
        read_channel([_float_mseed(tmp_path, np.nan)], "HJX")


def test_welch_psd_refuses_nan_and_bad_scale():
    x = np.random.default_rng(0).standard_normal(10_000)
    x[5] = np.nan
    with pytest.raises(ValueError, match="NaN or infinite"):
        welch_psd(x, FS, segment_seconds=10)
    with pytest.raises(ValueError, match="scale must be a finite number above 0"):
        welch_psd(np.ones(10_000), FS, segment_seconds=10, scale=float("nan"))


def test_float_frames_with_nan_are_dropped_and_counted():
    n = 50
    rate = np.tile(np.array([[0.01, -0.02, 0.5]], np.float32), (n, 1))
    acc = np.tile(np.array([[0.1, -0.2, 9.81]], np.float32), (n, 1))
    rate[7, 1] = np.nan
    acc[20, 2] = np.inf
    acc[21, 0] = -np.nan
    data = encode_float_frames(np.arange(n), np.arange(n) * 100, rate, acc, np.full((n, 3), 21.0, np.float32))
    dec = StdbinFloatDecoder(NOMINAL)
    out = dec.feed(data)
    assert len(out) == n - 3
    assert not np.any(out.counts == np.iinfo(np.int32).min)
    assert sorted(set(range(n)) - set(out.counter.tolist())) == [7, 20, 21]
    assert out.invalid == 3 and out.corrupted == 3
    assert dec.stats.invalid == 3 and dec.stats.corrupted == 3 and dec.stats.frames == n - 3
    # the counter gaps they leave are explained as damaged frames, not reported as dropped
    tracker = CounterTracker()
    assert tracker.update(out.counter, out.corrupted) == (3, 0)


def test_all_float_frames_invalid():
    n = 4
    rate = np.full((n, 3), np.nan, np.float32)
    acc = np.zeros((n, 3), np.float32)
    data = encode_float_frames(np.arange(n), np.arange(n), rate, acc, np.zeros((n, 3), np.float32))
    out = StdbinFloatDecoder(NOMINAL).feed(data)
    assert len(out) == 0 and out.counts.shape == (0, 6) and out.invalid == n

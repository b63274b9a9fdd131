"""``rig analyze allan|psd|temperature|ord|compare``: JSON keys, run directories, errors."""

from __future__ import annotations

import json
import math

import numpy as np
import obspy
import pytest

from rig.cli import main

FS = 100.0
SCALE = 2.0e5  # counts per rad/s
T0 = 1_700_000_000.0


def _trace(channel: str, data: np.ndarray, start: float) -> obspy.Trace:
    return obspy.Trace(data=np.round(data).astype(np.int32),
                       header={"network": "XX", "station": "IMU01", "location": "00", "channel": channel,
                               "sampling_rate": FS, "starttime": obspy.UTCDateTime(start)})


def _noise(n: int, seed: int, gain: float = 1.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS
    rate = rng.standard_normal(n) * 2.909e-6 * math.sqrt(FS) * gain  # rad/s, ARW 0.01 deg/√h
    rate += 3e-5 * ((0.95 * t) % 1.0 - 0.5)  # ramp peaks
    return rate * SCALE + 50.0


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A run directory: two 20-min self-noise segments (15 and 45 °C) in an SDS archive, and a journal."""
    root = tmp_path_factory.mktemp("run")
    n = 120_000
    seg_len = n / FS
    starts = [T0, T0 + seg_len + 600.0]
    sds = root / "data" / "2023" / "XX" / "IMU01" / "HJX.D"
    sds.mkdir(parents=True)
    st = obspy.Stream([_trace("HJX", _noise(n, 1, 1.0), starts[0]), _trace("HJX", _noise(n, 2, 1.3), starts[1])])
    st.write(str(sds / "XX.IMU01.00.HJX.D.2023.318"), format="MSEED", encoding="STEIM2")
    lines = []
    for label, t0, temp in (("noise/15C", starts[0], 15.1), ("noise/45C", starts[1], 44.9)):
        lines.append({"ts": t0, "event": "segment_start", "label": label})
        for k in range(10):
            lines.append({"ts": t0 + 60 * k + 1, "event": "reading", "instrument": "multimeter",
                          "quantity": "temperature", "value": temp + 0.05 * (k % 3), "unit": "degC"})
            lines.append({"ts": t0 + 60 * k + 2, "event": "reading", "instrument": "temperature",
                          "quantity": "temperature", "value": temp + 2.0, "unit": "degC"})
        lines.append({"ts": t0 + seg_len, "event": "segment_end", "label": label})
    text = "\n".join(json.dumps(x) for x in lines) + '\n{"ts": 17000'  # torn last line
    (root / "journal.jsonl").write_text(text)
    return root


@pytest.fixture(scope="module")
def mseed(tmp_path_factory):
    path = tmp_path_factory.mktemp("files") / "hjx.mseed"
    _trace("HJX", _noise(200_000, 3), T0).write(str(path), format="MSEED", encoding="STEIM2")
    return path


def run_json(capsys, argv):
    capsys.readouterr()
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert len(out.strip().splitlines()) == 1
    return json.loads(out)


def test_allan_json_keys(capsys, mseed):
    obj = run_json(capsys, ["analyze", "allan", str(mseed), "--channel", "HJX", "--scale", str(SCALE),
                            "--taus", "octave", "--json"])
    assert list(obj) == ["taus", "adev", "mdev", "adev_ci", "mdev_ci", "alpha", "alpha_method", "segments",
                         "coefficients", "fit", "read_off", "unit"]
    n = len(obj["taus"])
    assert len(obj["alpha"]) == n and all(-2 <= a <= 2 for a in obj["alpha"])
    assert obj["alpha_method"][0] == "lag1" and obj["alpha_method"][-1] == "b1"  # τ = T/4: 4 averages
    assert obj["alpha"][0] == 0  # white rate noise where the lag-1 estimate is sharp
    assert all(list(s) == ["tau_min", "tau_max", "slope", "mdev_slope", "noise_type", "alpha"]
               for s in obj["segments"])
    assert len(obj["adev_ci"]) == len(obj["taus"]) and all(lo < hi for lo, hi in obj["adev_ci"])
    n = obj["coefficients"]["N"]
    assert n["kind"] == "estimate" and n["value"] == pytest.approx(2.909e-6, rel=0.05)
    assert n["lower"] < n["value"] < n["upper"] and n["u"] > 0
    # white noise and ramp peaks only: no bias instability or rate random walk, said as bounds
    for term in ("B", "K"):
        assert obj["coefficients"][term]["kind"] == "upper bound" and obj["coefficients"][term]["upper"] > 0
    assert obj["read_off"]["arw"] == pytest.approx(2.909e-6, rel=0.05)
    assert obj["read_off"]["bias_instability"] is None and obj["read_off"]["rrw"] is None


def test_allan_explicit_taus_and_human_output_in_counts(capsys, mseed):
    obj = run_json(capsys, ["analyze", "allan", str(mseed), "--channel", "HJX", "--taus", "1,10,100", "--json"])
    assert obj["taus"] == [1.0, 10.0, 100.0]
    capsys.readouterr()
    assert main(["analyze", "allan", str(mseed), "--channel", "HJX"]) == 0
    out = capsys.readouterr().out
    assert "counts" in out and "angle random walk" in out


def test_allan_of_run_dir_analyses_each_temperature_apart_and_pools_only_when_asked(capsys, run_dir):
    """The run holds self-noise at 15 and 45 °C (the 45 °C white noise 1.3 times the 15 °C's): by
    default each is analysed apart, and the terminal says so; --pool pools them (it used to, silently)."""
    capsys.readouterr()
    assert main(["analyze", "allan", str(run_dir), "--channel", "HJX", "--scale", str(SCALE), "--json"]) == 0
    captured = capsys.readouterr()
    obj = json.loads(captured.out)
    assert list(obj) == ["recordings"] and list(obj["recordings"]) == ["noise/15C", "noise/45C"]
    assert "2 recordings match 'noise/*'" in captured.err and "each is analysed apart" in captured.err
    n15, n45 = (obj["recordings"][k]["coefficients"]["N"]["value"] for k in ("noise/15C", "noise/45C"))
    assert n45 / n15 == pytest.approx(1.3, rel=0.05)
    pooled = run_json(capsys, ["analyze", "allan", str(run_dir), "--channel", "HJX", "--scale", str(SCALE),
                               "--pool", "--json"])
    assert max(pooled["taus"]) <= 1200.0 / 4 and "recordings" not in pooled
    assert n15 < pooled["coefficients"]["N"]["value"] < n45
    capsys.readouterr()
    assert main(["analyze", "allan", str(run_dir), "--channel", "HJX", "--scale", str(SCALE)]) == 0
    text = capsys.readouterr().out
    assert "== recording noise/15C ==" in text and "== recording noise/45C ==" in text
    assert main(["analyze", "allan", str(run_dir), "--channel", "HJX", "--segment", "noise/15C", "--json"]) == 0
    captured = capsys.readouterr()
    assert "noise/15C" in captured.err and "noise/45C" not in captured.err


def test_psd_json_keys_and_comb(capsys, mseed):
    obj = run_json(capsys, ["analyze", "psd", str(mseed), "--channel", "HJX", "--scale", str(SCALE), "--json"])
    assert {"frequency", "psd", "peaks"} <= set(obj)
    assert len(obj["frequency"]) == len(obj["psd"]) == 8193
    assert all(list(p) == ["frequency", "prominence_db"] for p in obj["peaks"])
    assert obj["comb"] is not None and obj["comb"]["fundamental"] == pytest.approx(0.95, abs=0.005)


def test_temperature_from_run_dir_uses_multimeter(capsys, run_dir):
    obj = run_json(capsys, ["analyze", "temperature", str(run_dir), "--channel", "HJX", "--scale", str(SCALE),
                            "--json"])
    assert obj["labels"] == ["noise/15C", "noise/45C"]
    assert obj["temperatures"] == pytest.approx([15.1 + 0.05 * 0.9, 44.9 + 0.05 * 0.9], abs=0.01)
    assert all(s is not None and s < 0.1 for s in obj["temperature_std"])
    assert [f["band_centre"] for f in obj["fits"]] == pytest.approx([0.125, 1.0, 8.0, 45.2548], rel=1e-4)
    assert all(f["slope"] > 0 for f in obj["fits"])  # the 45 °C segment is noisier by design


def test_temperature_of_plain_files_needs_temperatures(capsys, mseed, tmp_path):
    other = tmp_path / "warm.mseed"
    _trace("HJX", _noise(200_000, 4, 1.5), T0).write(str(other), format="MSEED", encoding="STEIM2")
    obj = run_json(capsys, ["analyze", "temperature", f"{mseed}@15", f"{other}@45", "--channel", "HJX", "--json"])
    assert obj["temperatures"] == [15.0, 45.0] and obj["unit"] == "counts/√Hz"
    capsys.readouterr()
    assert main(["analyze", "temperature", str(mseed), str(other), "--channel", "HJX"]) == 2
    assert "--temperatures" in capsys.readouterr().err


def test_ord_json(capsys, mseed):
    obj = run_json(capsys, ["analyze", "ord", str(mseed), "--channel", "HJX", "--scale", str(SCALE),
                            "--full-scale", "10", "--json"])
    assert obj["clip_rms"] == pytest.approx(10 / math.sqrt(2))
    assert len(obj["band_centres"]) == len(obj["noise_rms"]) == len(obj["dynamic_range_db"])
    assert [lv["quantity"] for lv in obj["reference_levels"]] == ["rotation_rate"]


@pytest.mark.parametrize("argv, needle", [
    (["analyze", "allan", "/nonexistent.mseed", "--channel", "HJX"], "/nonexistent.mseed"),
    (["analyze", "psd", "MSEED", "--channel", "HNZ"], "HNZ"),
    (["analyze", "allan", "MSEED", "--channel", "HJX", "--taus", "fast"], "--taus"),
])
def test_bad_input_exits_2_with_message(capsys, mseed, argv, needle):
    argv = [str(mseed) if a == "MSEED" else a for a in argv]
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_dead_channel_is_refused(capsys, tmp_path):
    path = tmp_path / "dead.mseed"
    _trace("HJY", np.zeros(50_000), T0).write(str(path), format="MSEED", encoding="STEIM2")
    capsys.readouterr()
    assert main(["analyze", "allan", str(path), "--channel", "HJY", "--json"]) == 2
    assert "HJY" in capsys.readouterr().err


def test_engine_entry_points_on_run_dir(run_dir):
    from analysis.self_noise import (
        TemperatureSegment,
        analyze_allan,
        analyze_ord,
        analyze_psd,
        analyze_temperature,
    )
    from rig.run_segments import load_segments

    segs = load_segments(run_dir)
    noise = [s for s in segs if s.label.startswith("noise/")]
    al = analyze_allan([run_dir], "HJX", noise[:1], scale=SCALE)
    assert al.allan.unit == "rad/s" and al.noise.arw == pytest.approx(2.909e-6, rel=0.05)
    ps = analyze_psd([run_dir], "HJX", noise, scale=SCALE)
    assert ps.comb is not None and ps.psd.n_segments > 0
    od = analyze_ord([run_dir], "HJX", noise, scale=SCALE, full_scale_peak=10.0)
    assert od.clip_rms == pytest.approx(10 / math.sqrt(2))
    td = analyze_temperature([run_dir], "HJX", [TemperatureSegment(segment=noise[0], temperature=15.0),
                                                TemperatureSegment(segment=noise[1], temperature=45.0)],
                             scale=SCALE)
    assert td.temperatures == [15.0, 45.0] and len(td.fits) == 4

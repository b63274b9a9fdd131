"""``rig analyze tilt|step|earth-rotation|gravity`` on miniSEED written by the tests (int32, STEIM2)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from analysis.geometry import TiltGeometry
from rig.cli import main

try:
    from tests import calib_synth as cs
except ImportError:  # tests/ on sys.path instead of the repository root
    import calib_synth as cs  # type: ignore[no-redef]

SF_HJY = 201_082.0
THETA = TiltGeometry().angle()


def _run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def _json(capsys, argv):
    code, out, err = _run(capsys, argv)
    assert code == 0, err
    return json.loads(out)  # the whole of stdout is exactly one JSON object


@pytest.fixture(scope="module")
def tilt_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("tilt") / "tilt.mseed"
    mv = cs.plan_moves(24, np.random.default_rng(41))
    cs.write_mseed(str(path), "HJY", 100.0, [(0.0, cs.tilt_counts(mv, 100.0, theta=THETA, seed=42))])
    return path


def _journal(run, segments):
    lines = []
    for label, a, b in segments:
        lines.append({"event": "segment_start", "ts": cs.T0 + a, "label": label})
        lines.append({"event": "segment_end", "ts": cs.T0 + b, "label": label})
    lines.sort(key=lambda e: e["ts"])
    (run / "journal.jsonl").write_text("\n".join(json.dumps(e) for e in lines) + "\n", encoding="utf-8")


@pytest.fixture(scope="module")
def tilt_run(tmp_path_factory):
    """A run directory: 16 steps in position 1, handling, 16 steps in position 2, with segments."""
    run = tmp_path_factory.mktemp("run")
    fs = 100.0
    c1 = cs.tilt_counts(cs.plan_moves(16, np.random.default_rng(43)), fs, theta=THETA, seed=44)
    c2 = -cs.tilt_counts(cs.plan_moves(16, np.random.default_rng(45)), fs, theta=THETA, seed=46)
    handling = np.round(310 + np.cumsum(np.random.default_rng(47).normal(0, 400, 3000)))
    data = run / "data" / "2023" / "XX" / "IMU01" / "HJY.D"
    data.mkdir(parents=True)
    cs.write_mseed(str(data / "XX.IMU01.00.HJY.D.2023.318"), "HJY", fs, [(0.0, np.concatenate((c1, handling, c2)))])
    t1 = c1.size / fs
    t2 = t1 + handling.size / fs
    _journal(run, [("tilt/HJY/pos1", 0.0, t1), ("tilt/HJY/pos1/step01", 5.0, 15.0),
                   ("tilt/HJY/pos2", t2, t2 + c2.size / fs), ("handling", t1, t2)])
    return run


# ------------------------------------------------------------------------------------------ tilt
def test_tilt_json(capsys, tilt_file):
    r = _json(capsys, ["analyze", "tilt", str(tilt_file), "--channel", "HJY", "--json"])
    assert {"scale_factor", "std", "n_steps", "steps", "uncertainty"} <= r.keys()
    assert r["n_steps"] == 24 and len(r["steps"]) == 24
    assert abs(r["scale_factor"] / SF_HJY - 1) < 0.003
    assert r["steps"][0].keys() >= {"time", "sign", "height", "scale_factor", "accepted"}
    u = r["uncertainty"]
    assert u["k"] == 2.0 and u["expanded"] == pytest.approx(2 * u["combined"])
    for c in u["components"]:
        assert c.keys() >= {"name", "value", "distribution", "divisor", "standard_uncertainty", "relative",
                            "sensitivity", "dof"}
    assert "figure" not in r


def test_tilt_geometry_options_and_angle(capsys, tmp_path):
    theta1 = TiltGeometry(lever=1.0).angle()  # 2.47e-3 rad: the bridge directly on the table
    path = tmp_path / "direct.mseed"
    cs.write_mseed(str(path), "HJX", 200.0,
                   [(0.0, cs.tilt_counts(cs.plan_moves(16, np.random.default_rng(48)), 200.0, theta=theta1,
                                         sf=200_689.0, seed=49))])
    r1 = _json(capsys, ["analyze", "tilt", str(path), "--channel", "HJX", "--lever", "1", "--height-mm", "1",
                        "--length-mm", "405", "--json"])
    r2 = _json(capsys, ["analyze", "tilt", str(path), "--channel", "HJX", "--angle", str(theta1), "--json"])
    assert r1["input_value"] == pytest.approx(2.47e-3, abs=5e-6)
    assert abs(r1["scale_factor"] / 200_689.0 - 1) < 0.002  # 3× the step height: 3× less relative noise
    assert r2["scale_factor"] == pytest.approx(r1["scale_factor"], rel=1e-9)
    names = [c["name"] for c in r2["uncertainty"]["components"]]
    assert "input angle θ (given)" in names and "bridge length L" not in names


def test_tilt_human_output(capsys, tilt_file):
    code, out, err = _run(capsys, ["analyze", "tilt", str(tilt_file)])
    assert code == 0
    assert "scale factor = " in out and "±" in out and "(k = 2)" in out and "counts/(rad/s)" in out


def test_tilt_with_arrays(capsys, tilt_file):
    r = _json(capsys, ["analyze", "tilt", str(tilt_file), "--json", "--with-arrays"])
    assert r["figure"]["traces"][0]["values"]


def test_tilt_run_directory_uses_segments(capsys, tilt_run):
    r = _json(capsys, ["analyze", "tilt", str(tilt_run), "--channel", "HJY", "--json"])
    assert r["n_steps"] == 32 and r["n_rejected"] == 0
    assert abs(r["scale_factor"] / SF_HJY - 1) < 0.003
    r1 = _json(capsys, ["analyze", "tilt", str(tilt_run), "--segment", "tilt/HJY/pos1", "--json"])
    assert r1["n_steps"] == 16


def test_tilt_unmatched_segment_is_an_error(capsys, tilt_run):
    code, out, err = _run(capsys, ["analyze", "tilt", str(tilt_run), "--segment", "tilt/HJZ/*", "--json"])
    assert code == 2 and out == ""
    assert "no segment matches 'tilt/HJZ/*'" in err and "tilt/HJY/pos1" in err


def test_nc_channel_exit_2_with_message(capsys, tmp_path):
    path = tmp_path / "nc.mseed"
    cs.write_mseed(str(path), "HJY", 100.0, [(0.0, np.zeros(20_000))])
    code, out, err = _run(capsys, ["analyze", "tilt", str(path), "--channel", "HJY", "--json"])
    assert code == 2 and out == ""
    assert "HJY" in err and "'nc'" in err and str(path) in err
    assert "Traceback" not in err


def test_missing_file_and_missing_channel(capsys, tmp_path, tilt_file):
    code, out, err = _run(capsys, ["analyze", "tilt", str(tmp_path / "nope.mseed"), "--json"])
    assert code == 2 and "nope.mseed" in err and "no such file" in err and out == ""
    code, out, err = _run(capsys, ["analyze", "tilt", str(tilt_file), "--channel", "HJZ", "--json"])
    assert code == 2 and "HJZ" in err and out == ""


def test_no_steps_exit_2(capsys, tmp_path):
    path = tmp_path / "quiet.mseed"
    cs.write_mseed(str(path), "HJY", 100.0, [(0.0, np.round(310 + np.random.default_rng(0).normal(0, 6, 30_000)))])
    code, out, err = _run(capsys, ["analyze", "tilt", str(path), "--json"])
    assert code == 2 and "no table steps found" in err and "HJY" in err


def test_angle_and_geometry_together_refused(capsys, tilt_file):
    code, _, err = _run(capsys, ["analyze", "tilt", str(tilt_file), "--angle", "1e-3", "--lever", "1"])
    assert code == 2 and "either --angle" in err


# ------------------------------------------------------------------------------------------ step
def test_step_json(capsys, tmp_path):
    path = tmp_path / "step.mseed"
    mv = cs.plan_moves(36, np.random.default_rng(50), move_s=(0.5, 1.0), dwell_s=(4.0, 10.0))
    cs.write_mseed(str(path), "HNZ", 100.0, [(0.0, cs.step_counts(mv, 100.0, seed=51))])
    r = _json(capsys, ["analyze", "step", str(path), "--channel", "HNZ", "--height-mm", "0.662", "--json"])
    assert {"scale_factor", "std", "n_steps", "steps", "uncertainty"} <= r.keys()
    assert r["n_steps"] == 36
    # the generator's ~2 µg/√Hz gives a per-step scatter of a few per cent (Table 4: 4.4 %); over 36
    # steps the mean is good to well under 2 % (a bound from the data, not from the analysis' own std)
    assert abs(r["scale_factor"] / 413_184.0 - 1) < 0.02
    assert r["unit"] == "counts/(m/s²)"


# ------------------------------------------------------------------------------------------ earth, gravity
@pytest.fixture(scope="module")
def quiet_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("earth") / "quiet.mseed"
    phi, psi = math.radians(48.1623), math.radians(30.0)
    om = 7.292115e-5
    rates = {"HJX": om * math.cos(phi) * math.cos(psi), "HJY": -om * math.cos(phi) * math.sin(psi),
             "HJZ": om * math.sin(phi), "HNZ": 9.80782}
    sfs = {"HJX": 200_689.0, "HJY": 201_082.0, "HJZ": 200_499.0, "HNZ": 413_184.0}
    data = cs.earth_counts(100.0, 1210.0, rates, sfs, noise={"HNZ": 600.0}, seed=52)
    for ch, d in data.items():
        cs.write_mseed(str(path), ch, 100.0, [(0.0, d)])
    return path


def test_earth_rotation_json(capsys, quiet_file):
    r = _json(capsys, ["analyze", "earth-rotation", str(quiet_file), "--latitude", "48.1623", "--json"])
    assert {"vertical", "horizontal", "total", "n_sections"} <= r.keys()
    for k in ("vertical", "horizontal", "total"):
        assert {"scale_factor", "std"} <= r[k].keys()
        assert r[k]["uncertainty"]["k"] == 2.0
    assert r["n_sections"] == 20 and r["section_points"] == 6001
    # white rate noise of ARW_RAD (the generator's): the 1200 s mean rate is off by ARW/sqrt(1200 s)
    rel_se = cs.ARW_RAD / math.sqrt(1200.0) / (7.292115e-5 * math.sin(math.radians(48.1623)))
    assert abs(r["vertical"]["scale_factor"] / 200_499.0 - 1) < 4 * rel_se
    r30 = _json(capsys, ["analyze", "earth-rotation", str(quiet_file), "--latitude", "48.1623", "--section-s", "30",
                         "--json"])
    assert r30["n_sections"] == 40 and r30["section_points"] == 3001


def test_earth_rotation_human(capsys, quiet_file):
    code, out, _ = _run(capsys, ["analyze", "earth-rotation", str(quiet_file), "--latitude", "48.1623"])
    assert code == 0 and "vertical" in out and "horizontal" in out and "total" in out and "±" in out


def test_gravity_json(capsys, quiet_file):
    r = _json(capsys, ["analyze", "gravity", str(quiet_file), "--channel", "HNZ", "--g", "9.80782", "--json"])
    assert {"scale_factor", "std", "n_sections"} <= r.keys()
    assert r["n_sections"] == 20
    assert r["scale_factor"] == pytest.approx(413_184.0, rel=1e-4)


def test_earth_rotation_nc_channel(capsys, tmp_path):
    path = tmp_path / "nc.mseed"
    for ch in ("HJX", "HJZ"):
        cs.write_mseed(str(path), ch, 100.0, [(0.0, np.round(np.random.default_rng(1).normal(10, 6, 13_000)))])
    cs.write_mseed(str(path), "HJY", 100.0, [(0.0, np.zeros(13_000))])
    code, out, err = _run(capsys, ["analyze", "earth-rotation", str(path), "--latitude", "48", "--json"])
    assert code == 2 and out == "" and "HJY" in err and "'nc'" in err


@pytest.mark.parametrize(("argv", "said"), [
    (["gravity", "--channel", "HJX"], "HJX is not an accelerometer channel"),
    (["step", "--channel", "HJZ"], "HJZ is not an accelerometer channel"),
    (["tilt", "--channel", "HNX"], "HNX is not a rotation-rate (gyro) channel"),
    (["tilt", "--channel", "HJXX"], "expected a three-letter SEED channel code"),
])
def test_a_calibration_on_the_wrong_kind_of_channel_is_refused_before_reading(argv, said, capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        main(["analyze", *argv, str(tmp_path / "never-read.mseed")])
    assert exc.value.code == 2 and said in capsys.readouterr().err

"""The certificate's StationXML in the seismology toolchain: it validates against the FDSN
schema with every connected channel, ObsPy's PPSD (as ``ppsd_arguments`` sets it up) agrees with
``rig analyze psd``, ``remove_sensitivity`` gives back the simulator's input within U, and a rotation of
the simulated sensor about a known axis reads back with its sign and azimuth through ObsPy."""

from __future__ import annotations

import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from obspy import Stream, UTCDateTime, read, read_inventory
from obspy.io.stationxml.core import validate_stationxml
from obspy.signal import PPSD

from drivers.sim.world import EARTH_RATE
from rig.certificate.compose import Issue, compose
from rig.certificate.limits import default_limits_path, load_limits
from rig.certificate.stationxml import inventory_of
from rig.cli import main
from rig.cli_certificate import issue_certificate
from rig.config import CHANNELS, DEFAULT_SENSORS, REPO_ROOT, load_sensors
from rig.engine.events import SegmentStart
from rig.engine.observer import Callbacks
from rig.run_segments import load_segments

LIMITS = default_limits_path("IMU50")


pytestmark = [pytest.mark.campaign, pytest.mark.xdist_group("certificate_campaign")]


@pytest.fixture(scope="module")
def campaign(certificate_campaign):
    """The short certificate campaign (HJZ tilt table, earth reference at heading 30°, self-noise), with
    its simulated world."""
    return certificate_campaign.run_dir, certificate_campaign.world


@pytest.fixture(scope="module")
def issued(campaign, tmp_path_factory):
    cert, paths = issue_certificate([campaign[0]], out_dir=tmp_path_factory.mktemp("issued"))
    return cert, read_inventory(str(paths["xml"])), paths["xml"]


@pytest.fixture(scope="module")
def noise_run(campaign, tmp_path_factory, run_sim_campaign) -> Path:
    """Three hours of self-noise of the same unit, after the certificate's calibration began."""
    return run_sim_campaign(REPO_ROOT / "procedures/self_noise.yaml", tmp_path_factory.mktemp("sxml") / "runs",
                            ["duration=3 h"])


def _segment(run: Path, label: str) -> tuple[UTCDateTime, UTCDateTime]:
    s = next(s for s in load_segments(run) if s.label == label)
    return UTCDateTime(s.start), UTCDateTime(s.end)


def _read(run: Path, channels: str, t0: UTCDateTime, t1: UTCDateTime) -> Stream:
    st = Stream()
    for ch in channels.split(","):
        st += read(str(next((run / "data").rglob(f"*.{ch}.D.*")))).merge()
    return st.trim(t0, t1)


# --------------------------------------------------------------------------------------- contents
def test_stationxml_validates_against_the_fdsn_schema_with_every_connected_channel(issued):
    cert, inv, xml = issued
    assert validate_stationxml(str(xml)) == (True, ())
    channels = {c.code: c for c in inv[0][0]}
    assert list(channels) == cert.item.channels == list(CHANNELS)  # 0083 has all six, HNY included
    certified = {a.channel: a.primary for a in cert.results}
    assert set(certified) == {"HJZ", "HNZ"}
    inventory = load_sensors(DEFAULT_SENSORS)
    for code, c in channels.items():
        units = "rad/s" if code.startswith("HJ") else "m/s**2"
        sens = c.response.instrument_sensitivity
        assert (sens.input_units, sens.output_units, sens.frequency) == (units, "count", 0.1)
        if code in certified:
            assert sens.value == certified[code].scale_factor
            assert f"calibrated by {certified[code].method}: {certified[code].result}" in c.description
        else:
            assert sens.value == inventory.scale_factor(inventory.get("0083"), code)
            assert "NOT CALIBRATED by this certificate" in c.description
        sensor, digitiser = c.response.response_stages
        assert (sensor.input_units, sensor.output_units, sensor.stage_gain) == (units, "count", sens.value)
        assert sensor.poles == [] and sensor.zeros == []  # flat: no low-pass stated for the IMU50
        assert (digitiser.input_units, digitiser.output_units, digitiser.stage_gain) == ("count", "count", 1.0)
        assert digitiser.decimation_input_sample_rate == c.sample_rate == 100.0  # config/rig.sim.yaml's imu
        assert "flat from DC to Nyquist (50 Hz)" in c.description and "no manufacturer's data sheet" in c.description
    assert "the model's nominal value" in channels["HNY"].description
    assert channels["HNY"].response.instrument_sensitivity.value == 412000.0


def _enu(azimuth: float, dip: float) -> np.ndarray:
    az, d = math.radians(azimuth), math.radians(dip)
    return np.array([math.cos(d) * math.sin(az), math.cos(d) * math.cos(az), -math.sin(d)])


def test_orientation_is_the_earth_references_mounting_and_right_handed(issued):
    _, inv, _ = issued
    c = {ch.code: ch for ch in inv[0][0]}
    # earth_reference.yaml's heading (30 degrees): X at 30, Y at 300, Z up, on both triads
    for triad in ("HJ", "HN"):
        assert [(c[triad + a].azimuth, c[triad + a].dip) for a in "XYZ"] == [(30.0, 0.0), (300.0, 0.0), (0.0, -90.0)]
        x, y, z = (_enu(c[triad + a].azimuth, c[triad + a].dip) for a in "XYZ")
        assert np.allclose(np.cross(x, y), z)
    d = c["HJY"].description
    assert "as placed for the earth reference" in d and "level on the pier, X at 30° from north" in d
    assert "right-handed" in d and "right-hand rule" in d


@pytest.mark.filterwarnings("ignore:The unit 'RAD/S' is not known to ObsPy")  # evalresp's rad/s: as it is
def test_the_inventorys_lowpass_and_nc_channels_reach_the_stationxml(campaign, tmp_path):
    run = tmp_path / campaign[0].name
    shutil.copytree(campaign[0], run)
    sensors = run / "sensors.yaml"
    text = sensors.read_text().replace("  lowpass: null", "  lowpass: {corner: 20 Hz, order: 4}")
    hnx = "HNX: {scale_factor: 411917, std: 17381, source: Table 4}"  # 0083's
    assert text.count(hnx) == 1
    sensors.write_text(text.replace(hnx, "HNX: nc"))
    cert = compose([run], limits=load_limits(LIMITS), limits_path=LIMITS, history=None,
                   issue=Issue(number="TEST", issued="2026-01-01"))
    inv = inventory_of(cert)
    assert [c.code for c in inv[0][0]] == ["HJX", "HJY", "HJZ", "HNY", "HNZ"]  # 'nc': not in the StationXML
    resp = inv.get_response(f"{cert.item.station}.HJX", UTCDateTime(cert.dates.calibration_end))
    sensor = resp.response_stages[0]
    assert len(sensor.poles) == 4 and all(p.real < 0 for p in sensor.poles)
    h = resp.get_evalresp_response_for_frequencies([0.1, 20.0], output="DEF")
    s = resp.instrument_sensitivity.value
    assert abs(h[0]) == pytest.approx(s, rel=1e-6)
    assert abs(h[1]) == pytest.approx(s / math.sqrt(2.0), rel=1e-3)  # -3 dB at the corner
    assert "4-pole Butterworth low-pass at 20 Hz" in inv[0][0][0].description
    out = tmp_path / "lowpass.xml"
    inv.write(str(out), format="STATIONXML")
    assert validate_stationxml(str(out)) == (True, ())


# --------------------------------------------------------------------------------------- PPSD
def _our_psd(run: Path, channel: str, scale: float, capsys) -> tuple[np.ndarray, np.ndarray]:
    # PPSD's resolution (2^16 points of a one-hour segment: 655.36 s) and no low-pass (PPSD has none):
    # with the paper's 163.84 s the lowest octave holds two bins beside DC, where the MEMS' slow noise
    # leaks in through the Hann window's main lobe, and the 49 Hz low-pass takes 1.3 dB at 40 Hz
    assert main(["analyze", "psd", str(run), "--channel", channel, "--scale", repr(scale),
                 "--segment-seconds", "655.36", "--lowpass", "none", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    return np.asarray(out["frequency"]), np.asarray(out["psd"])


def test_ppsd_and_rig_analyze_psd_agree_within_1_db_from_10_mhz_to_40_hz(issued, noise_run, capsys):
    from rig.certificate.stationxml import ppsd_arguments

    _, inv, _ = issued
    t0, t1 = _segment(noise_run, "noise/ambient")
    for ch in CHANNELS:
        st = _read(noise_run, ch, t0, t1)
        args = ppsd_arguments(inv, st[0].id)
        assert args.get("special_handling") == ("ringlaser" if ch.startswith("HJ") else None)
        ppsd = PPSD(st[0].stats, db_bins=(-200.0, -50.0, 0.1), **args)  # 0.1 dB: the binning costs < 0.05 dB
        assert ppsd.add(st) and len(ppsd.times_processed) >= 4
        periods, mean_db = ppsd.get_mean()
        scale = inv.get_response(st[0].id, t0).instrument_sensitivity.value
        f, p = _our_psd(noise_run, ch, scale, capsys)
        f, db = f[1:], 10.0 * np.log10(p[1:])
        compared = 0
        for left, right, centre, theirs in zip(ppsd.period_bin_left_edges, ppsd.period_bin_right_edges, periods,
                                               mean_db, strict=True):
            if not 0.01 <= 1.0 / centre <= 40.0:
                continue
            # PPSD's smoothing: the mean in dB over the bins of the period band
            ours = db[(1.0 / f >= left) & (1.0 / f <= right)].mean()
            assert abs(ours - theirs) <= 1.0, f"{ch} at {1 / centre:.3g} Hz: ours {ours:.2f} dB, PPSD {theirs:.2f} dB"
            compared += 1
        assert compared >= 90  # every 1/8 octave over 12 octaves
        if ch.startswith("HJ"):  # the rate, flat: not (2πf)² times it
            assert np.ptp(mean_db[(1.0 / periods >= 0.01) & (1.0 / periods <= 40.0)]) < 2.0
            assert -123.0 < float(np.median(mean_db)) < -119.0


def test_ppsd_arguments_name_what_is_missing(issued):
    from rig.certificate.stationxml import CertificateMetadataError, ppsd_arguments

    cert, _, xml = issued
    hjz = ppsd_arguments(str(xml), f"{cert.item.station}.HJZ")  # a path will do
    assert hjz["metadata"]["sensitivity"] == next(a for a in cert.results if a.channel == "HJZ").primary.scale_factor
    with pytest.raises(CertificateMetadataError, match=r"XX.I0083.00.HJQ: no channel in the inventory \(channels: "
                                                       r"XX.I0083.00.HJX, "):
        ppsd_arguments(str(xml), "XX.I0083.00.HJQ")


def test_the_readmes_ppsd_example_runs_as_written(issued, campaign, capsys, monkeypatch):
    text = (REPO_ROOT / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    example = next(b for b in blocks if "ppsd_arguments" in b)
    monkeypatch.chdir(campaign[0].parent.parent)  # the folder that holds runs/
    exec(compile(example, "README.md (PPSD example)", "exec"), {})
    out = capsys.readouterr().out
    levels = [float(v) for v in re.findall(r"(-\d+\.\d) dB", out.split("HNZ")[0])]
    # HJZ: the flat rate noise, -121.5 dB (8.4e-7 rad/s/√Hz), not its derivative (-133 to -72 dB); 10 minutes
    # of noise/baseline here give three PPSD segments, so the lowest band scatters by a dB or two
    assert len(levels) == 6 and all(-125.0 < v < -118.0 for v in levels)


# --------------------------------------------------------------------------------------- remove_sensitivity
def test_remove_sensitivity_gives_the_simulators_input_within_the_certificates_u(issued, campaign):
    cert, inv, _ = issued
    run, world = campaign
    u_rel = {a.channel: a.primary.expanded_uncertainty / a.primary.scale_factor for a in cert.results}
    # every channel of one recording converts (no channel is missing from the StationXML)
    t0, t1 = _segment(run, "earth/stream1")
    st = _read(run, ",".join(CHANNELS), t0, t1).remove_sensitivity(inv)
    assert sorted(tr.stats.channel for tr in st) == sorted(CHANNELS)
    # HNZ in m/s²: local gravity as the simulator drew it (the pier's levelling is second order)
    hnz = float(np.mean(st.select(channel="HNZ")[0].data))
    assert abs(hnz / world.gravity - 1.0) <= u_rel["HNZ"]
    # HJZ in rad/s: each tilt step's rotation against the simulator's true tilt, arcsin(a·z/L) with the
    # drawn lever, bridge and strokes (position 2 turns the sensor: the tilt about -Z)
    measured, true = [], []
    for pos, sign in (("pos1", 1.0), ("pos2", -1.0)):
        for seg in (s for s in load_segments(run) if re.fullmatch(f"tilt/HJZ/{pos}/step\\d+", s.label)):
            a, b = seg.start - 1.0, seg.start + 6.0  # the move (1 s) with a margin
            tr = _read(run, "HJZ", UTCDateTime(a - 10.0), UTCDateTime(b)).remove_sensitivity(inv)[0]
            t = tr.times("timestamp")
            rest = tr.data[t < a].mean()  # the earth rate and the bias, just before
            measured.append(float(np.sum(tr.data[t >= a] - rest)) * tr.stats.delta)
            theta = np.arcsin(world.lever_factor * world.table_real_mm(np.array([a, b])) / world.bridge_length_mm)
            true.append(sign * float(theta[1] - theta[0]))
    m, t = np.asarray(measured), np.asarray(true)
    assert len(m) == 8 and np.all(np.abs(t) > 8e-4)
    k = float(m @ t / (t @ t))  # S_true / S_certified
    assert abs(k - 1.0) <= u_rel["HJZ"], (k, u_rel["HJZ"])


# --------------------------------------------------------------------------------------- rotation sign
ROTATION = """\
procedure: rotation_check
title: Earth reference, then a turn about the sensor's Y axis
revision: 1
parameters:
  heading: {type: float, default: 120.0}
requires: [imu]
steps:
  - prompt:
      message: "Place the sensor level on the pier, X at {heading} degrees from north"
      choices: [ready]
      mount: {setup: pier, axis: HJY, position: 1, heading_deg: "{heading}"}
  - imu.check
  - record: {duration: 10 min, label: earth/stream1}
  - analyze: {method: earth-rotation, segments: earth/stream1, name: earth-rotation-stream1}
  - analyze: {method: gravity, channel: HNZ, segments: earth/stream1, name: gravity-HNZ-stream1}
  - record: {duration: 150 s, label: turn}
"""
HEADING = 120.0
TILT_MM = 3.0


def _zne(st: Stream, inv, triad: str) -> dict[str, np.ndarray]:
    st = st.select(channel=f"{triad}?").copy().remove_sensitivity(inv)
    st.rotate("->ZNE", inventory=inv, components=["XYZ"])
    return {tr.stats.channel[-1]: tr.data for tr in st}


def test_a_rotation_of_the_simulated_sensor_reads_back_with_its_sign_and_azimuth(tmp_path, run_sim_campaign):
    """The test turns the simulated sensor about its own +Y axis (table up: positive by the right-hand
    rule in the world's frame) while it sits at the recorded heading; ObsPy, with the certificate's
    StationXML, must put the rotation about the horizontal axis at heading − 90° with a positive sign,
    and the accelerometers' tilt must be g·(up × rotation) in the same north-east-up frame."""
    sims: list = []
    turn: list[float] = []

    def on_event(ev) -> None:
        if isinstance(ev, SegmentStart) and ev.label == "turn":
            world = sims[0].world
            world.mount.setup = "tilt_lever"  # tilted about the mount's axis, Y, position 1 (+Y)
            world.table_move_to(TILT_MM, ev.ts + 30.0)
            world.table_move_to(0.0, ev.ts + 100.0)
            turn.append(ev.ts)

    proc = tmp_path / "rotation_check.yaml"
    proc.write_text(ROTATION)
    run = run_sim_campaign(proc, tmp_path / "runs", [f"heading={HEADING}"],
                           on_engine=lambda e: sims.append(e.conn.sim), observers=[Callbacks(event=on_event)])
    world = sims[0].world
    cert, paths = issue_certificate([run], out_dir=tmp_path / "cert")
    inv = read_inventory(str(paths["xml"]))
    t = turn[0]

    # the earth's rotation, a rotation about a known axis: read back north and up, none east
    t0, t1 = _segment(run, "earth/stream1")
    earth = _zne(_read(run, "HJX,HJY,HJZ", t0, t1), inv, "HJ")
    n, e, z = (float(np.mean(earth[c])) for c in "NEZ")
    phi = math.radians(world.latitude_deg)
    assert n == pytest.approx(EARTH_RATE * math.cos(phi), rel=0.02)
    assert z == pytest.approx(EARTH_RATE * math.sin(phi), rel=0.02)
    # the sensor's true heading differs from the recorded one by the pier mark's and the placement's
    # errors: in the recorded frame the earth's north appears turned back by them
    off = world.heading_offset_deg + math.degrees(world.mount.yaw_rad)
    assert math.degrees(math.atan2(e, n)) == pytest.approx(-off, abs=0.6)

    # the turn: 3 mm of the table tilt the sensor by arcsin(a·z/L) about its +Y axis
    st = _read(run, "HJX,HJY,HJZ,HNX,HNY,HNZ", UTCDateTime(t + 5.0), UTCDateTime(t + 80.0))
    gyro, acc = _zne(st, inv, "HJ"), _zne(st, inv, "HN")
    times = st[0].times("timestamp")
    before, moving, tilted = times < t + 28.0, (times >= t + 28.0) & (times < t + 40.0), times >= t + 45.0
    rot = np.array([float(np.sum(gyro[c][moving] - gyro[c][before].mean())) * st[0].stats.delta for c in "ENZ"])
    theta = math.asin(world.lever_factor * float(world.table_real_mm(np.array([t + 45.0]))[0]) / world.bridge_length_mm)
    assert theta > 0.002
    assert np.linalg.norm(rot) == pytest.approx(theta, rel=0.01)
    azimuth = math.degrees(math.atan2(rot[0], rot[1])) % 360.0
    assert azimuth == pytest.approx(HEADING - 90.0, abs=0.3)  # +Y: positive rotation about 30°, not 210°
    assert abs(rot[2]) < 0.02 * theta  # about a horizontal axis
    da = np.array([float(acc[c][tilted].mean() - acc[c][before].mean()) for c in "ENZ"])
    expected = world.gravity * np.cross([0.0, 0.0, 1.0], rot)  # g·(up × r): X went down, HNX reads -g·sin θ
    assert np.linalg.norm(da[:2] - expected[:2]) < 0.03 * np.linalg.norm(expected)

"""The six faces (multiposition.yaml) on the simulated rig: every accelerometer's scale factor, bias
and misalignment and every gyro's bias against the simulator's truth; the frames of the analysis and
the simulator agree face by face."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from analysis.earth_multiposition import group_positions
from analysis.faces import FACES
from analysis.gravity_multiposition import gravity_multiposition
from analysis.io import AnalysisInputError, Segment
from analysis.orientations import in_sensor_frame, orientation_of
from drivers.sim.world import Mount, World
from drivers.virtual_time import run_virtual
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG, REPO_ROOT, load_rig_doc, load_sensors
from rig.engine.operator import ScriptedOperator
from rig.procedure import load_plan
from rig.procedure.parameters import parse_overrides
from rig.sessions import start_run


@pytest.mark.parametrize("face", sorted(FACES))
def test_each_face_puts_gravity_where_the_simulator_does(face):
    roll, pitch = FACES[face]
    world = World.__new__(World)  # only the frame code is used: no clock, no thermal model
    world.mount = Mount(setup="pier", roll_deg=roll, pitch_deg=pitch)
    sim = world._placed(world._rolled(np.array([[0.0, 0.0, 1.0]])))[0]
    ana = in_sensor_frame(np.array([0.0, 0.0, 1.0]), roll, pitch)
    assert ana == pytest.approx(sim, abs=1e-12)
    axis, way = face[0], 1.0 if face.endswith("up") else -1.0
    assert ana["XYZ".index(axis)] == pytest.approx(way)


def test_a_label_names_its_face_or_its_angles():
    o = orientation_of("earth-mp/mp/h30/Xup")
    assert (o.heading_deg, o.roll_deg, o.pitch_deg) == (30.0, 0.0, -90.0)
    o = orientation_of("earth-mp/mp1/h270/r-90")
    assert (o.heading_deg, o.roll_deg, o.pitch_deg) == (270.0, -90.0, 0.0)
    with pytest.raises(AnalysisInputError, match="names no orientation"):
        orientation_of("earth-mp/mp/h0/sideways")


def test_faces_that_never_excite_an_axis_name_it_not_separable():
    from analysis.io import Piece

    t0 = 1_790_000_000.0
    segs = [Segment(label=f"earth-mp/a/h0/{f}", start=t0 + k * 700, end=t0 + k * 700 + 600)
            for k, f in enumerate(("Zup", "Zdown"))]
    groups = group_positions(segs, "earth-mp/a/*")
    rng = np.random.default_rng(1)
    positions = []
    for o, _ in groups:
        g = in_sensor_frame(np.array([0.0, 0.0, 9.81]), o.roll_deg, o.pitch_deg)
        chans = [[Piece(channel=c, start=t0, sampling_rate=10.0,
                        data=412_000.0 * g[i] + rng.normal(0, 50.0, 6000))] for i, c in enumerate(("HNX", "HNY", "HNZ"))]
        positions.append((o, chans))
    res = gravity_multiposition(positions, 9.81)
    assert set(res.accelerometers) == {"HNZ"}
    assert set(res.not_separable) == {"HNX", "HNY"} and "add a face" in res.not_separable["HNX"]
    assert res.accelerometers["HNZ"].scale_factor == pytest.approx(412_000.0, rel=1e-4)


@pytest.fixture(scope="module")
def six_faces(tmp_path_factory):
    """multiposition.yaml, 10 min per face, on the simulated rig (seed 3): the run and its simulator."""
    rig, doc = load_rig_doc(DEFAULT_SIM_RIG)
    inventory = load_sensors(DEFAULT_SENSORS)
    plan = load_plan(REPO_ROOT / "procedures/multiposition.yaml", rig, rig_doc=doc, sensor=inventory.get("0083"),
                     overrides=parse_overrides(["duration=10 min"]))
    captured = {}
    out = run_virtual(start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS, sensor_serial="0083",
                                runs_dir=tmp_path_factory.mktemp("faces") / "runs",
                                operator=ScriptedOperator(default_first=True), unattended=True, seed=3,
                                on_engine=lambda e: captured.setdefault("sim", e.conn.sim)))
    assert out.status == "completed", out.message
    return out, captured["sim"], inventory


def test_six_faces_on_the_simulated_rig_give_every_axis_its_truth(six_faces):
    out, sim, inventory = six_faces
    res = json.loads((out.run_dir / "results/gravity-multiposition-mp.json").read_text())
    model = sim.sims["imu"].model
    t_mid = float(np.mean([p["mid_time"] for p in res["positions"]]))
    bias, mis = model.bias_at(t_mid), model.misalignment[1]
    spec = inventory.get("0083")
    acc = ("HNX", "HNY", "HNZ")
    assert set(res["accelerometers"]) == set(acc) and not res["not_separable"]
    for a in res["accelerometers"].values():
        i = acc.index(a["channel"])
        # within 2 U: a sign, a frame or a missing g would be off by far more (bench/bench_coverage.py
        # --procedures faces counts the coverage of U itself over units and seeds)
        sf_true = inventory.scale_factor(spec, a["channel"])
        assert abs(a["scale_factor"] - sf_true) <= 2 * a["uncertainty"]["expanded"]
        assert abs(a["bias_m_s2"] - bias[3 + i]) <= 2 * a["bias_uncertainty"]["expanded"]
        assert a["bias_mg"] == pytest.approx(a["bias_m_s2"] / res["gravity"] * 1e3)
        for other, m in a["misalignment_rad"].items():
            assert abs(m - mis[i, acc.index(other)]) <= 2 * a["misalignment_expanded_rad"][other]
    # HNZ's bias (some 13 mg, what one orientation cannot tell from g) is found, U a tenth of it
    hnz = res["accelerometers"]["HNZ"]
    assert abs(hnz["bias_m_s2"]) > 5 * hnz["bias_uncertainty"]["expanded"]
    gyros = json.loads((out.run_dir / "results/earth-multiposition-mp.json").read_text())["gyros"]
    for g in gyros.values():
        i = ("HJX", "HJY", "HJZ").index(g["channel"])
        assert abs(g["bias_rad_s"] - bias[i]) <= 2 * g["bias_uncertainty"]["expanded"]
    assert math.isfinite(gyros["HJZ"]["bias_deg_h"])


def test_rig_analyze_runs_the_engine_method_on_a_run_directory(six_faces, capsys):
    from rig.cli import main

    out, _, _ = six_faces
    assert main(["analyze", "gravity-multiposition", str(out.run_dir), "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    engine = json.loads((out.run_dir / "results/gravity-multiposition-mp.json").read_text())
    assert cli["accelerometers"] == engine["accelerometers"] and cli["sources"] == [str(out.run_dir)]
    assert main(["analyze", "earth-multiposition", str(out.run_dir)]) == 0
    text = capsys.readouterr().out
    assert "6 orientations" in text and all(f"{g}: scale factor" in text for g in ("HJX", "HJY", "HJZ"))
    # a run without tilt positions: the method's refusal, exit 2, the run named
    assert main(["analyze", "cross-axis", str(out.run_dir)]) == 2
    err = capsys.readouterr().err
    assert str(out.run_dir) in err and "no tilt position segment" in err


def test_the_run_summary_shows_each_accelerometer_of_the_faces(six_faces):
    from rig.result_text import value_text
    from rig.run_summary import summary_lines

    out, _, _ = six_faces
    lines, _ = summary_lines(out.run_dir)
    res = json.loads((out.run_dir / "results/gravity-multiposition-mp.json").read_text())["accelerometers"]
    for ch, a in res.items():
        text = f"{ch} {value_text(a['scale_factor'], a['uncertainty']['expanded'])}"
        assert any("gravity-multiposition-mp" in ln and text in ln for ln in lines), (text, lines)


def test_its_unit_is_written_as_every_other_accelerometer_result_writes_it():
    """The certificate's results table prints the unit as the result gives it: one spelling for all."""
    from analysis.calibration_step import SF_UNIT
    from analysis.gravity_multiposition import ACCEL_UNIT

    assert ACCEL_UNIT == SF_UNIT == "counts/(m/s²)"

"""The calibration context of record: the run's own rig file feeds the engine's
analysis and `rig analyze RUN_DIR` alike."""

from __future__ import annotations

import json
import math
import shutil

import pytest

from rig.calibration_context import CalibrationContext
from rig.cli import main
from rig.config import DEFAULT_SIM_RIG, REPO_ROOT


@pytest.fixture(scope="module")
def earth_run(tmp_path_factory, run_sim_campaign):
    return run_sim_campaign(REPO_ROOT / "procedures/earth_reference.yaml", tmp_path_factory.mktemp("ctx") / "runs",
                            ["duration=8 min"])


def _cli_json(capsys, *argv: str) -> dict:
    assert main(list(argv)) == 0
    obj = json.loads(capsys.readouterr().out)
    obj.pop("sources")
    return obj


def test_engine_and_rig_analyze_agree_to_the_last_digit(earth_run, capsys):
    engine = json.loads((earth_run / "results/gravity-HNZ-stream1.json").read_text())
    cli = _cli_json(capsys, "analyze", "gravity", str(earth_run), "--segment", "earth/stream1", "--json")
    assert cli == engine
    engine = json.loads((earth_run / "results/earth-rotation-stream1.json").read_text())
    cli = _cli_json(capsys, "analyze", "earth-rotation", str(earth_run), "--segment", "earth/stream1", "--json")
    assert cli == engine


def test_the_engine_uses_the_rig_files_gravity_uncertainty(earth_run):
    engine = json.loads((earth_run / "results/gravity-HNZ-stream1.json").read_text())
    ctx = CalibrationContext.of_run(earth_run)
    assert ctx.gravity_uncertainty == pytest.approx(5e-5)  # config/rig.sim.yaml, not the old 0.001
    line = next(c for c in engine["uncertainty"]["components"] if c["name"] == "local gravity g")
    assert line["quoted"] == pytest.approx(ctx.gravity_uncertainty)


def test_changing_the_rig_files_gravity_uncertainty_changes_the_budget(earth_run, tmp_path, capsys):
    run = tmp_path / earth_run.name
    shutil.copytree(earth_run, run)
    text = (run / "rig.yaml").read_text()
    assert "gravity_uncertainty: 0.00005 m/s^2" in text
    (run / "rig.yaml").write_text(text.replace("gravity_uncertainty: 0.00005 m/s^2", "gravity_uncertainty: 0.002 m/s^2"))
    before = _cli_json(capsys, "analyze", "gravity", str(earth_run), "--segment", "earth/stream1", "--json")
    after = _cli_json(capsys, "analyze", "gravity", str(run), "--segment", "earth/stream1", "--json")
    assert after["scale_factor"] == before["scale_factor"]
    # the bias limits dominate a one-orientation gravity result; the g line itself grows 40-fold
    line = next(c for c in after["uncertainty"]["components"] if c["name"] == "local gravity g")
    old = next(c for c in before["uncertainty"]["components"] if c["name"] == "local gravity g")
    assert line["quoted"] == pytest.approx(0.002)
    assert line["contribution"] == pytest.approx(40 * old["contribution"], rel=1e-9)
    assert after["uncertainty"]["expanded"] > before["uncertainty"]["expanded"]


def test_temperature_setup_angle_is_arcsin_h_over_l_with_the_papers_uncertainty():
    """The sweep's angle comes from the geometry, not the paper's rounded 2.47e-3 rad (which biased every
    sweep scale factor by −3.5e-4); its half-width is the gauge's and the bridge's combined: 3.29e-6."""
    ctx = CalibrationContext.from_file(DEFAULT_SIM_RIG)
    assert ctx.temperature_angle_rad == pytest.approx(math.asin(1.0 / 405.0), rel=1e-12)
    assert ctx.temperature_angle_rad == pytest.approx(2.46914e-3, rel=1e-5)
    assert ctx.temperature_tilt.lever == 1.0 and ctx.temperature_tilt.lever_tol == 0.0
    half_widths = math.hypot(0.0005 / 1.0, 0.5 / 405.0) * ctx.temperature_angle_rad  # rss of relative half-widths
    assert half_widths == pytest.approx(3.29e-6, rel=2e-3)
    assert ctx.temperature_tilt.angle_uncertainty() == pytest.approx(half_widths / 3**0.5, rel=1e-5)
    assert ctx.time_base_ppm == 20.0
    assert ctx.tilt.angle() == pytest.approx(8.2305e-4, rel=1e-4)


@pytest.fixture(scope="module")
def tilt_run(tmp_path_factory, run_sim_campaign):
    return run_sim_campaign(REPO_ROOT / "procedures/fog_tilt_table.yaml", tmp_path_factory.mktemp("tilt") / "runs",
                            ["steps=4", "axis=HJZ"])


def test_engine_tilt_and_rig_analyze_agree_to_the_last_digit(tilt_run, capsys):
    # failed in 2 of 3 runs before the engine waited for the IMU's late frames before analysing
    engine = json.loads((tilt_run / "results/tilt-HJZ-tilt_HJZ_pos1.json").read_text())
    cli = _cli_json(capsys, "analyze", "tilt", str(tilt_run), "--channel", "HJZ", "--segment", "tilt/HJZ/pos1", "--json")
    assert cli == engine
    assert engine["parameters"]["time_base_ppm"] == 20.0  # from the rig file's time_base reference

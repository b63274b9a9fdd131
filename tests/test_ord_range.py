"""The operating range diagram clips at the model's measuring range (the inventory's data sheet), not
at the int32 recorder full scale (10,700 rad/s, 5,213 m/s²: dynamic ranges of 188-217 dB that mean
nothing)."""

from __future__ import annotations

import json
import math

import pytest

from drivers.virtual_time import run_virtual
from rig.cli import main
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG, REPO_ROOT, load_rig_doc, load_sensors
from rig.engine.operator import ScriptedOperator
from rig.procedure import load_plan
from rig.procedure.parameters import parse_overrides
from rig.sessions import start_run


def test_the_engine_and_rig_analyze_ord_clip_at_the_measuring_range(tmp_path, capsys):
    rig, doc = load_rig_doc(DEFAULT_SIM_RIG)
    inv = load_sensors(DEFAULT_SENSORS)
    plan = load_plan(REPO_ROOT / "procedures/self_noise.yaml", rig, rig_doc=doc, sensor=inv.get("0083"),
                     overrides=parse_overrides(["duration=10 min"]))
    out = run_virtual(start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS, sensor_serial="0083",
                                runs_dir=tmp_path / "runs", operator=ScriptedOperator(), unattended=True))
    assert out.status == "completed", out.message
    res = json.loads((out.run_dir / "results/ord-noise_ambient.json").read_text())["results"]
    assert res["HJX"]["clip_peak"] == pytest.approx(500 * math.pi / 180)  # config/sensors.yaml: 500 deg/s
    assert res["HNZ"]["clip_peak"] == pytest.approx(49.0)
    assert "measuring range" in res["HJX"]["clip_source"]
    assert max(res["HNZ"]["dynamic_range_db"]) < 150
    assert main(["analyze", "ord", str(out.run_dir), "--channel", "HNZ", "--scale", "413184", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert cli["clip_peak"] == pytest.approx(49.0) and "measuring range" in cli["clip_source"]

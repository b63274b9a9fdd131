"""Earth rotation and gravity as references on the simulated rig (paper Tables 3 and 5), sensor 0083."""

from __future__ import annotations

import json
import math

import pytest

from drivers.virtual_time import run_virtual
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG, REPO_ROOT, load_rig_doc, load_sensors
from rig.engine.operator import ScriptedOperator
from rig.procedure import load_plan
from rig.procedure.resolver import parse_overrides
from rig.sessions import start_run


def test_earth_rotation_and_gravity_scale_factors_match_the_truth(tmp_path):
    rig, doc = load_rig_doc(DEFAULT_SIM_RIG)
    inventory = load_sensors(DEFAULT_SENSORS)
    sensor = inventory.get("0083")
    heading = 30.0
    plan = load_plan(REPO_ROOT / "procedures/earth_reference.yaml", rig, rig_doc=doc, sensor=sensor,
                     overrides=parse_overrides(["duration=2 h", "streams=stream1", f"heading={heading}"]))
    sims = []
    out = run_virtual(start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS,
                                sensor_serial="0083", runs_dir=tmp_path / "runs", operator=ScriptedOperator(),
                                unattended=True, on_engine=lambda e: sims.append(e.conn.sim)))
    assert out.status == "completed", out.message
    earth = json.loads((out.run_dir / "results/earth-rotation-stream1.json").read_text())
    gravity = json.loads((out.run_dir / "results/gravity-HNZ-stream1.json").read_text())

    sf = {c: inventory.scale_factor(sensor, c) for c in ("HJX", "HJY", "HJZ", "HNZ")}
    world, model = sims[0].world, sims[0].sims["imu"].model
    t_mid = world.clock.now() - 3600.0  # the middle of the 2 h stream (the run ends with it)
    w = world.earth_rate_sensor()  # at the heading, latitude and levelling the simulator drew
    om_v = 7.292115e-5 * math.sin(math.radians(48.1623))
    # one orientation: the vertical gyro reads S·(ω_z + m·ω + b), and the analysis divides by Ω sin φ
    seen = w[2] + model.misalignment[0][2] @ w + model.bias_at(t_mid)[2]
    expected = sf["HJZ"] * seen / om_v
    v = earth["vertical"]
    type_a = next(c for c in v["uncertainty"]["components"] if c["type"] == "A")["contribution"]
    assert earth["n_sections"] >= 100
    assert abs(v["scale_factor"] - expected) < 4 * type_a  # the arithmetic, on the drawn truth
    assert abs(v["scale_factor"] / sf["HJZ"] - 1) > 0.005  # 0083's 0.06 deg/h bias: 0.6 % off the truth...
    assert abs(v["scale_factor"] - sf["HJZ"]) <= v["uncertainty"]["expanded"]  # ...which its U covers
    assert abs(gravity["scale_factor"] / sf["HNZ"] - 1) > 0.01  # 13.3 mg: Table 5's 1.3 %
    assert abs(gravity["scale_factor"] - sf["HNZ"]) <= gravity["uncertainty"]["expanded"]
    g_seen = world.gravity + model.bias_at(t_mid)[5]
    assert gravity["scale_factor"] == pytest.approx(sf["HNZ"] * g_seen / 9.80782, rel=2e-4)

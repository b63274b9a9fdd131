"""The temperature sweep on the simulated rig: FOG self-noise rises and MEMS self-noise falls with temperature."""

from __future__ import annotations

import json
import math

from drivers.sim.sensor_model import NoiseParams
from drivers.virtual_time import run_virtual
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG, REPO_ROOT, load_rig_doc, load_sensors
from rig.engine.operator import ScriptedOperator
from rig.procedure import load_plan
from rig.procedure.resolver import parse_overrides
from rig.sessions import start_run


def test_temperature_sweep_finds_the_papers_trends(tmp_path):
    rig, doc = load_rig_doc(DEFAULT_SIM_RIG)
    plan = load_plan(REPO_ROOT / "procedures/temperature_sweep.yaml", rig, rig_doc=doc,
                     sensor=load_sensors(DEFAULT_SENSORS).get("0083"),
                     overrides=parse_overrides(["temperatures=30 degC,45 degC", "noise=20 min", "tolerance=1 K",
                                                   "soak=10 min", "steps=3"]))
    out = run_virtual(start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS,
                                sensor_serial="0083", runs_dir=tmp_path / "runs", operator=ScriptedOperator(), unattended=True))
    assert out.status == "completed", out.message
    res = json.loads((out.run_dir / "results/temperature-dependence.json").read_text())["results"]
    fog, mems = res["HJX"], res["HNZ"]
    assert fog["labels"] == ["noise/baseline", "noise/30C", "noise/45C"]
    t = fog["temperatures"]
    assert t[0] < 17 and abs(t[1] - 30) < 1.5 and abs(t[2] - 45) < 1.5  # multimeter means in each segment
    fog_8 = next(f for f in fog["fits"] if f["band_centre"] == 8.0)
    mems_8 = next(f for f in mems["fits"] if f["band_centre"] == 8.0)
    # the simulated unit's truth: white-noise amplitude times its temperature coefficient (per K);
    # a fit through three temperatures has one degree of freedom, so its own std is no yardstick
    p = NoiseParams()
    fog_truth = p.fog_noise_tempco_per_k * math.sqrt(2.0) * p.fog_arw_rad_sqrt_s  # rad/s/sqrt(Hz)/K
    mems_truth = p.accel_noise_tempco_per_k * p.accel_noise_ug_sqrt_hz * 9.80665e-6  # m/s^2/sqrt(Hz)/K
    assert fog_8["slope"] > 0 and abs(fog_8["slope"] / fog_truth - 1) < 0.4  # FOG noise rises
    assert mems_8["slope"] < 0 and abs(mems_8["slope"] / mems_truth - 1) < 0.4  # MEMS noise falls

    # the sweep's tilt steps are analysed with the set-up's angle from the geometry, arcsin(h/L) with the
    # bridge on the table, not the paper's rounded 2.47e-3 rad (which read every sweep result 3.5e-4 low)
    tilt = json.loads((out.run_dir / "results/tilt-HJY-45C.json").read_text())
    assert tilt["input_value"] == math.asin(1.0 / 405.0)
    names = [c["name"] for c in tilt["uncertainty"]["components"]]
    assert "lever factor a" in names and "bridge length L" in names and "table step h (gauge)" in names

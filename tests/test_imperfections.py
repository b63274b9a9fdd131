"""The simulated rig is not its drawing: what the rig file and inventory state with a tolerance is drawn
per seed, the analysis sees only what is stated, and the budgets cover what was drawn."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from drivers.sim.imperfections import RigTolerances, Tolerance, draw
from drivers.virtual_time import run_virtual
from rig import sim_rig
from rig.certificate.compose import method_results
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG, REPO_ROOT, load_rig, load_rig_doc, load_sensors
from rig.engine.operator import ScriptedOperator
from rig.procedure import load_plan
from rig.procedure.parameters import parse_overrides
from rig.run_summary import summary_lines
from rig.sessions import start_run

START = 1_790_000_000.0
DEG_H = math.pi / 180.0 / 3600.0


def _run(tmp_path: Path, procedure: str, sets: list[str], *, sensors: Path = DEFAULT_SENSORS, seed: int = 3,
         name: str = "runs") -> Path:
    rig, doc = load_rig_doc(DEFAULT_SIM_RIG)
    plan = load_plan(REPO_ROOT / "procedures" / procedure, rig, rig_doc=doc, sensor=load_sensors(sensors).get("0083"),
                     overrides=parse_overrides(sets))
    out = run_virtual(start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=sensors, sensor_serial="0083",
                                runs_dir=tmp_path / name, operator=ScriptedOperator(default_first=True),
                                unattended=True, seed=seed, start_time=START))
    assert out.status == "completed", out.message
    return out.run_dir


def test_every_stated_tolerance_is_drawn_within_it_and_none_without_one():
    tol = sim_rig.rig_tolerances(load_rig(DEFAULT_SIM_RIG))
    assert tol.bridge_length_mm == Tolerance(405.0, 0.5) and tol.lever.width == pytest.approx(0.0002)
    assert tol.time_base.width == pytest.approx(20e-6) and tol.heading_deg.width == pytest.approx(0.5)
    draws = [draw(tol, seed) for seed in range(200)]
    lengths = [d.bridge_length_mm for d in draws]
    assert max(lengths) <= 405.5 and min(lengths) >= 404.5 and max(lengths) - min(lengths) > 0.8
    assert all(abs(d.lever - 1 / 3) <= 0.0002 for d in draws)
    assert all(abs(d.step_scale - 1) <= 0.0005 for d in draws)
    assert all(abs(d.gravity - 9.80782) <= 5e-5 for d in draws)
    assert draw(tol, 7) == draw(tol, 7)  # a seed is one rig, every time
    exact = draw(tol, None)
    assert (exact.bridge_length_mm, exact.lever, exact.step_scale) == (405.0, tol.lever.value, 1.0)


def _exact_but(monkeypatch: pytest.MonkeyPatch, length_mm: float) -> None:
    """The rig exactly as stated, but for a bridge of ``length_mm``."""
    real = sim_rig.rig_tolerances

    def tolerances(rig):  # noqa: ANN001, ANN202 - the replaced function's signature
        t = real(rig)
        return RigTolerances(lever=Tolerance(t.lever.value), bridge_length_mm=Tolerance(length_mm),
                             latitude_deg=Tolerance(t.latitude_deg.value), gravity=Tolerance(t.gravity.value))

    monkeypatch.setattr(sim_rig, "rig_tolerances", tolerances)


def test_a_bridge_04_mm_longer_than_stated_biases_the_tilt_result_and_stays_inside_u(tmp_path, monkeypatch):
    """Same seed, same noise: only the drawn bridge length differs. The rig file says 405 mm; a real 405.4 mm
    tilts the bridge by arcsin(a·h/405.4), 0.099 % less, and the scale factor reads that much low. The
    budget's bridge line (±0.5 mm, rectangular) covers it."""
    runs = {}
    for length in (405.0, 405.4):
        _exact_but(monkeypatch, length)
        runs[length] = _run(tmp_path, "fog_tilt_table.yaml", ["axis=HJY"], name=f"L{length}")
    (exact,), (longer,) = (method_results([runs[k]])[0] for k in (405.0, 405.4))
    a = 0.3333333333
    expected = math.asin(a / 405.4) / math.asin(a / 405.0) - 1.0
    shift = longer.primary.scale_factor / exact.primary.scale_factor - 1.0
    assert expected == pytest.approx(-9.86e-4, rel=1e-3)
    assert shift == pytest.approx(expected, abs=2e-5)  # the same noise in both: the geometry alone
    truth = 201082.0
    assert abs(longer.primary.scale_factor - truth) <= longer.primary.expanded_uncertainty
    line = {c.name: c for c in longer.primary.budget.components}["bridge length L"]
    assert line.quoted == pytest.approx(0.5) and line.distribution == "rectangular"


def _sensors_with(tmp_path: Path, hjz_bias: str, datasheet: bool = True) -> Path:
    text = DEFAULT_SENSORS.read_text()
    old = "HJZ: {scale_factor: 200499, std: 262, source: Table 2, bias: 0.0625 deg/h, bias_drift: -0.0130 deg/h/d}"
    assert old in text
    text = text.replace(old, f"HJZ: {{scale_factor: 200499, std: 262, source: Table 2, bias: {hjz_bias}, "
                             "bias_drift: 0 deg/h/d}")
    if not datasheet:
        text = text.replace("  gyro_bias: 0.1 deg/h ", "  # no gyro bias limit ").replace(
            "  accelerometer_bias: 15 mg\n", "")
    path = tmp_path / f"sensors-{hjz_bias.replace(' ', '').replace('/', '')}-{datasheet}.yaml"
    path.write_text(text)
    return path


def test_a_gyro_bias_of_01_deg_h_moves_the_one_orientation_result_and_the_result_says_so(tmp_path):
    """0.1 deg/h on HJZ is 0.89 % of the vertical earth rate at 48°: the paper's one-orientation method reads
    that much high. The budget carries the data sheet's bias limit (±0.1 deg/h) and covers it."""
    res = {}
    for bias in ("0 deg/h", "0.1 deg/h"):
        run = _run(tmp_path, "earth_reference.yaml", ["duration=30min", "streams=stream1"],
                   sensors=_sensors_with(tmp_path, bias), name=bias.replace(" ", "").replace("/", ""))
        res[bias] = json.loads((run / "results/earth-rotation-stream1.json").read_text())["vertical"]
    s, w_v = 200499.0, 7.292115e-5 * math.sin(math.radians(48.1623))
    moved = res["0.1 deg/h"]["scale_factor"] - res["0 deg/h"]["scale_factor"]
    assert moved == pytest.approx(s * 0.1 * DEG_H / w_v, rel=2e-3)  # the same noise in both runs
    budget = res["0.1 deg/h"]["uncertainty"]
    line = {c["name"]: c for c in budget["components"]}["gyro bias, turn-on (not separable)"]
    assert line["quoted"] == pytest.approx(0.1 * DEG_H) and line["distribution"] == "rectangular"
    assert abs(res["0.1 deg/h"]["scale_factor"] - s) <= budget["expanded"]


def test_without_a_data_sheet_bias_the_one_orientation_results_are_indicative(tmp_path):
    run = _run(tmp_path, "earth_reference.yaml", ["duration=30min", "streams=stream1"],
               sensors=_sensors_with(tmp_path, "0.05 deg/h", datasheet=False))
    earth = json.loads((run / "results/earth-rotation-stream1.json").read_text())
    gravity = json.loads((run / "results/gravity-HNZ-stream1.json").read_text())
    assert earth["vertical"]["uncertainty"] is None and earth["vertical"]["indicative"]
    assert gravity["uncertainty"] is None and gravity["indicative"] == "indicative — bias not separated"
    lines, _ = summary_lines(run)
    assert any("earth-rotation-stream1" in x and "indicative — bias not separated, no verdict" in x for x in lines)
    axes, _ = method_results([run])
    hjz = next(a for a in axes if a.channel == "HJZ")
    assert hjz.primary.expanded_uncertainty is None and hjz.primary.indicative


def test_a_resumed_run_keeps_its_rig_and_its_unit():
    """Resume draws new noise (seed + 1) on the same rig and unit: a crash does not change the bridge."""
    from drivers.clock import ManualClock

    truth = sim_rig.sensor_truth("0083")
    rig = load_rig(DEFAULT_SIM_RIG)
    first = sim_rig.simulated_rig(rig, ManualClock(START), truth, seed=4, in_process=True)
    resumed = sim_rig.simulated_rig(rig, ManualClock(START), truth, seed=5, constants_seed=4, in_process=True)
    other = sim_rig.simulated_rig(rig, ManualClock(START), truth, seed=5, in_process=True)
    assert first.world.imperfections == resumed.world.imperfections
    assert first.world.bridge_length_mm != other.world.bridge_length_mm
    for a, b in ((first, resumed),):
        ma, mb = a.sims["imu"].model, b.sims["imu"].model
        assert (ma.bias == mb.bias).all() and (ma.misalignment[0] == mb.misalignment[0]).all()

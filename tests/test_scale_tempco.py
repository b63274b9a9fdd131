"""The scale factor's temperature coefficient (analysis/scale_tempco.py) and the certificate's
sweep section (rig/certificate/sweep.py): the demo's sweep measured HJY at eight temperatures and the
certificate stated no coefficient."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.scale_tempco import TempcoPoint, scale_tempco
from drivers.virtual_time import run_virtual
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG, REPO_ROOT, load_rig_doc, load_sensors
from rig.engine.operator import ScriptedOperator
from rig.procedure import load_plan
from rig.procedure.parameters import parse_overrides
from rig.sessions import start_run


def _points(slope: float, u: float, seed: int, temps=(15.0, 20, 25, 30, 35, 40, 45, 50)) -> list[TempcoPoint]:
    rng = np.random.default_rng(seed)
    return [TempcoPoint(temperature=t, scale_factor=201_000 + slope * (t - 30) + rng.normal(0, u), u_type_a=u,
                        source=f"r/{t}") for t in temps]


def test_the_slope_and_its_uncertainty_cover_the_truth_over_seeds():
    fits = [scale_tempco("HJY", "counts/(rad/s)", _points(2.0, 80.0, s)) for s in range(400)]
    within = np.mean([abs(f.slope - 2.0) <= f.expanded_uncertainty for f in fits])
    assert 0.93 <= within <= 0.985
    f = next(f for f in fits if (f.chi2_per_dof or 0) > 1)
    assert f.dof == 6 and f.k == pytest.approx(2.52, abs=0.01)  # the residuals' scatter: Student, ν = 6
    assert next(f for f in fits if (f.chi2_per_dof or 0) <= 1).k == 2.0
    assert f.relative_ppm_per_k == pytest.approx(f.slope / f.scale_factor_at_mean * 1e6)


def test_a_common_type_b_share_widens_the_slope_by_that_share():
    pts = _points(5.0, 1e-3, 1)
    bare, common = scale_tempco("HJY", "u", pts), scale_tempco("HJY", "u", pts, common_rel_u=0.01)
    assert common.expanded_uncertainty / common.k == pytest.approx(np.hypot(bare.expanded_uncertainty / bare.k,
                                                                          0.01 * bare.slope), rel=1e-6)


def test_fewer_than_three_temperatures_are_refused():
    with pytest.raises(ValueError, match="three temperatures"):
        scale_tempco("HJY", "u", _points(1.0, 1.0, 1, temps=(20.0, 30.0)))


def test_the_sweep_of_a_run_gives_the_certificate_its_coefficient(tmp_path):
    from rig.certificate.runs import load_run
    from rig.certificate.sweep import sweep_tempcos

    rig, doc = load_rig_doc(DEFAULT_SIM_RIG)
    plan = load_plan(REPO_ROOT / "procedures/temperature_sweep.yaml", rig, rig_doc=doc,
                     sensor=load_sensors(DEFAULT_SENSORS).get("0083"),
                     overrides=parse_overrides(["temperatures=30 degC,40 degC", "soak=10 min", "noise=5 min",
                                                "steps=3", "tolerance=1 K"]))
    out = run_virtual(start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS, sensor_serial="0083",
                                runs_dir=tmp_path / "runs", operator=ScriptedOperator(), unattended=True))
    assert out.status == "completed", out.message
    (c,) = sweep_tempcos([load_run(out.run_dir)])
    assert c.channel == "HJY" and len(c.points) == 3 and c.dof == 1 and c.k in (2.0, pytest.approx(13.97, abs=0.01))
    # the thermometer's temperatures, not the setpoints: the baseline is the basement's ~15 °C
    temps = [p.temperature for p in c.points]
    assert temps[0] < 20 and abs(temps[1] - 30) < 1.5 and abs(temps[2] - 40) < 1.5
    assert np.isfinite(c.slope) and c.expanded_uncertainty > 0

import math

import pytest

from rig.config import load_rig, load_rig_doc, load_sensors
from rig.yaml_source import DiagnosticError


def test_real_and_sim_rig_have_the_same_four_instruments(repo):
    real = load_rig(repo / "config/rig.yaml")
    sim = load_rig(repo / "config/rig.sim.yaml")
    assert set(real.instruments) == set(sim.instruments) == {"imu", "table", "temperature", "multimeter"}
    assert sim.simulated and not real.simulated
    assert all(i.url.startswith("socket://") for i in sim.instruments.values())
    assert real.instruments["temperature"].profile == "eurotherm3200"


def test_geometry_gives_the_papers_angles(repo):
    g = load_rig(repo / "config/rig.yaml").geometry
    assert g.tilt_angle_rad == pytest.approx(8.23e-4, abs=5e-7)
    ts = g.temperature_setup
    assert math.asin(ts.lever_factor * g.tilt_step / g.bridge_length) == pytest.approx(2.47e-3, abs=5e-6)
    assert g.accelerometer_step == pytest.approx(0.662e-3)
    assert g.gauge_tolerance == pytest.approx(0.0005e-3)


def test_site_and_safety(repo):
    rig = load_rig(repo / "config/rig.yaml")
    assert rig.site.gravity == pytest.approx(9.80782)
    assert rig.safety.max_chamber_temperature <= 60
    assert rig.safety.table_travel_max > 0 > rig.safety.table_travel_min
    assert {"multimeter", "table_gauge"} <= set(rig.references)


def test_sensor_inventory_matches_the_paper(repo):
    inv = load_sensors(repo / "config/sensors.yaml")
    assert len(inv.sensors) == 20
    assert inv.sensors[0].serial == "0024" and inv.sensors[-1].serial == "0664"
    s83 = inv.get("0083")
    assert inv.scale_factor(s83, "HJY") == 201082
    assert inv.scale_factor(s83, "HNZ") == 413184
    nc = {(s.serial, c) for s in inv.sensors for c in ("HJX", "HJY", "HJZ", "HNX", "HNY", "HNZ") if not s.is_connected(c)}
    assert nc == {("0025", "HJY"), ("0215", "HJY"), ("0664", "HJY"), ("0063", "HNX"), ("0215", "HNX"), ("0337", "HNZ")}
    with pytest.raises(KeyError, match="unknown sensor serial '9999'"):
        inv.get("9999")


def test_rig_file_errors_have_positions(write):
    p = write(
        "rig.yaml",
        """
        name: bad
        site: {name: x, latitude_deg: 48, longitude_deg: 11, height_m: 500, gravity: 9.8}
        instruments:
          imu: {kind: imu, driver: ixblue_imu50, url: /dev/null, colour: red}
        """,
    )
    with pytest.raises(DiagnosticError) as exc:
        load_rig_doc(p)
    text = str(exc.value)
    assert f"{p}:2:78: site.gravity: missing unit" in text
    assert f"{p}:4:58: unknown key 'colour'" in text


def test_the_models_response_is_flat_and_a_lowpass_must_lie_above_the_sensitivity_frequency(repo, write):
    response = load_sensors(repo / "config/sensors.yaml").response
    assert response.lowpass is None and response.sensitivity_frequency == 0.1  # flat to Nyquist, assumed
    assert "data sheet" in response.source
    p = write(
        "sensors.yaml",
        """
        response: {sensitivity_frequency: 1 Hz, lowpass: {corner: 0.5 Hz, order: 2}}
        sensors: [{serial: "0001"}]
        """,
    )
    with pytest.raises(DiagnosticError, match="sensitivity_frequency 1 Hz is not below the low-pass corner 0.5 Hz"):
        load_sensors(p)

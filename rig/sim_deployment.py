"""A simulated deployment to monitor: a certified simulated unit's SDS archive and its certificate.

The unit is one of the sensor inventory's (its scale factors are the simulator's truth); its biases
are stated (so the certificate can state them too) and it does not drift, so that every departure
from its certificate in the archive is one of the injected faults (:mod:`drivers.sim.deployment`).
The certificate is the :class:`rig.certificate.model.Certificate` a calibration of that unit would
issue (its scale factors with U, its self-noise, its biases), written as JSON and, through the
certificate's own writer (:func:`rig.certificate.stationxml.inventory_of`), as StationXML.
"""

from __future__ import annotations

import math
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path

from analysis.calibration_earth import ACC_UNIT, GYRO_UNIT
from drivers.sim.deployment import Deployment, Fault, default_faults, gyro_bias_rad_s, simulate
from drivers.sim.sensor_model import DEG, NoiseParams
from drivers.sim.world import EARTH_RATE
from rig.certificate.compose import sha256_file
from rig.certificate.limits import default_limits_path
from rig.certificate.model import (
    AccelBias,
    AxisResult,
    BeyondSection,
    Certificate,
    ChannelMetadata,
    Dates,
    Environment,
    GyroBias,
    Item,
    Laboratory,
    MethodResult,
    NoiseFigure,
    NoiseSection,
    NoiseValue,
)
from rig.certificate.stationxml import inventory_of
from rig.config import CHANNELS, DEFAULT_SENSORS, REPO_ROOT, load_sensors
from rig.engine.recorder import station_code
from rig.sim_rig import DEFAULT_SENSOR, truth_of

#: the deployed unit's stated biases: rad/s for the gyros, m/s² for the accelerometers
GYRO_BIAS_DEG_H = {"HJX": 0.04, "HJY": -0.03, "HJZ": 0.02}
ACCEL_BIAS_MG = {"HNX": 1.5, "HNY": -2.0, "HNZ": 1.2}
#: the certificate's relative expanded uncertainties (k = 2) by method
U_TILT, U_STEP, U_GRAVITY = 0.003, 0.03, 5e-4


def deployment_of(serial: str = DEFAULT_SENSOR, *, start: datetime | None = None, days: int = 30,
                  sample_rate: float = 10.0, faults: list[Fault] | None = None, seed: int = 1,
                  latitude_deg: float = 48.1623, network: str = "XX") -> Deployment:
    """The deployment of unit ``serial`` of the sensor inventory, with the standard faults by default."""
    inventory = load_sensors(DEFAULT_SENSORS)
    spec = next((s for s in inventory.sensors if s.serial == serial), None)
    if spec is None:
        raise ValueError(f"{DEFAULT_SENSORS}: no sensor {serial!r}")
    truth = truth_of(inventory, spec)
    bias = {c: gyro_bias_rad_s(v) for c, v in GYRO_BIAS_DEG_H.items()}
    bias |= {c: v * 1e-3 * 9.80665 for c, v in ACCEL_BIAS_MG.items()}
    truth = replace(truth, bias=bias, bias_drift=dict.fromkeys(CHANNELS, 0.0))
    return Deployment(truth=truth, start=start or datetime(2026, 3, 1, tzinfo=UTC), days=days,
                      sample_rate=sample_rate, latitude_deg=latitude_deg, network=network,
                      station=station_code(serial), seed=seed,
                      faults=default_faults(days) if faults is None else faults)


def write_deployment(dep: Deployment, out: str | Path) -> tuple[Path, Path, Path]:
    """The archive (``out/archive``), the certificate JSON and StationXML; returns their paths."""
    out = Path(out)
    archive = out / "archive"
    simulate(dep, archive)
    cert = certificate_of(dep)
    json_path = out / f"certificate-{dep.truth.serial}.json"
    xml_path = json_path.with_suffix(".xml")
    out.mkdir(parents=True, exist_ok=True)
    json_path.write_text(cert.model_dump_json(indent=2) + "\n", encoding="utf-8")
    inventory_of(cert).write(str(xml_path), format="STATIONXML", validate=True)
    return archive, json_path, xml_path


def _orientation(ch: str, heading: float) -> tuple[float, float]:
    """Azimuth and dip (SEED: dip down from the horizontal) of a level unit's axis at ``heading``."""
    if ch.endswith("Z"):
        return 0.0, -90.0
    return (heading % 360.0, 0.0) if ch.endswith("X") else ((heading - 90.0) % 360.0, 0.0)


def certificate_of(dep: Deployment) -> Certificate:
    """The certificate of the deployed unit as its calibration issued it (values at its truth)."""
    truth = dep.truth
    sf = truth.scale_factors
    noise = NoiseParams()
    results, meta, values = [], [], []
    for ch in CHANNELS:
        if not truth.connected.get(ch, True):
            continue
        gyro = ch.startswith("HJ")
        method, rel = ("tilt table", U_TILT) if gyro else (("gravity", U_GRAVITY) if ch == "HNZ" else ("step table", U_STEP))
        value = round(sf[ch])
        u = rel * value
        primary = MethodResult(method=method, channel=ch, scale_factor=value, expanded_uncertainty=u, k=2.0,
                               unit=GYRO_UNIT if gyro else ACC_UNIT, result=f"{value} ± {u:.0f}", n=10, std=u / 4,
                               budget=None, sources=["simulated deployment"])
        results.append(AxisResult(channel=ch, quantity="rotation rate" if gyro else "acceleration",
                                   input_units="rad/s" if gyro else "m/s**2", primary=primary))
        az, dip = _orientation(ch, dep.heading_deg)
        meta.append(ChannelMetadata(
            channel=ch, quantity="rotation rate" if gyro else "acceleration",
            input_units="rad/s" if gyro else "m/s**2", sensitivity=value, sensitivity_frequency=0.1, calibrated=True,
            sensitivity_note=f"{method}, this certificate", sample_rate=dep.sample_rate,
            response_note="flat from DC to Nyquist (the lab's assumption)", azimuth=az, dip=dip,
            orientation_note=f"level at heading {dep.heading_deg:g} deg, Z up"))
        scale = truth.noise_scale.get(ch, 1.0)
        if gyro:
            arw = noise.fog_arw_deg_sqrt_h * scale
            unit, bunit = "deg/√h", "deg/h"
        else:
            arw = noise.accel_asd_m_s2 / math.sqrt(2.0) * 60.0 * scale  # VRW, m/s/√h
            unit, bunit = "m/s/√h", "m/s²"
        values.append(NoiseValue(channel=ch, arw=NoiseFigure(kind="estimate", value=arw, expanded_uncertainty=0.1 * arw,
                                                             lower=0.9 * arw, upper=1.1 * arw),
                                 arw_unit=unit, bias_instability=None, bias_unit=bunit, rrw=None,
                                 rrw_unit=unit + "/√h" if gyro else "m/s²/√h", n_samples=360000,
                                 segments="noise/15C"))
    phi = math.radians(dep.latitude_deg)
    vertical = EARTH_RATE * math.sin(phi) * 3600.0 / DEG  # deg/h
    beyond = BeyondSection(
        biases=[GyroBias(channel=c, method="multi-position (earth rate)", scale_factor=round(sf[c]),
                         scale_factor_expanded=U_TILT * sf[c], bias_deg_h=b, bias_expanded_deg_h=0.01,
                         single_position_scale_factor=round(sf[c] * (1 + b / vertical)), n_positions=4,
                         sources=["simulated deployment"]) for c, b in GYRO_BIAS_DEG_H.items()],
        accelerometer_biases=[AccelBias(channel=c, method="multi-position (gravity)", scale_factor=round(sf[c]),
                                        scale_factor_expanded=U_GRAVITY * sf[c], bias_mg=b, bias_expanded_mg=0.05,
                                        n_positions=6, sources=["simulated deployment"])
                              for c, b in ACCEL_BIAS_MG.items()])
    limits = default_limits_path("IMU50")
    start = (dep.start.replace(tzinfo=UTC) if dep.start.tzinfo is None else dep.start).isoformat()
    return Certificate(
        number=f"SIM-{truth.serial}-DEPLOY",
        laboratory=Laboratory(name="simulated rig", site="simulated building", latitude_deg=dep.latitude_deg,
                              longitude_deg=11.5755, height_m=521.0, simulated=True),
        item=Item(manufacturer="iXblue", model="IMU50", serial=truth.serial,
                  station=f"{dep.network}.{dep.station}.{dep.location}",
                  channels=[c for c in CHANNELS if truth.connected.get(c, True)],
                  not_connected=[c for c in CHANNELS if not truth.connected.get(c, True)],
                  condition="simulated unit, certified at its truth"),
        dates=Dates(calibration_start=start, calibration_end=start, issued=dep.start.date().isoformat()),
        procedures=[], references=[],
        environment=Environment(source="none", n_readings=0, mean=None, minimum=None, maximum=None),
        results=results, noise=NoiseSection(values=values), limits_file=str(limits.relative_to(REPO_ROOT)),
        limits_sha256=sha256_file(limits), decision_rule="as the limits file states", conformity=[], previous=[],
        traceability="simulated", uncertainty_statement="k = 2", statements=["A simulated unit's certificate."],
        software={}, data_files=[], beyond=beyond, channel_metadata=meta)

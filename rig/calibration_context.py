"""The calibration context of record: what a run's own ``rig.yaml`` says about the references.

One frozen object, built from the rig file a run was made with (``runs/<id>/rig.yaml``), feeds the
engine's ``analyze`` steps, ``rig analyze RUN_DIR`` and the certificate alike, so re-analysing a run
gives the run's own numbers: site latitude and local gravity with its uncertainty, the tilt and step
geometry with their tolerances, the temperature set-up's lever and angle, the time-base tolerance and
the reference equipment.
"""

from __future__ import annotations

import math
from datetime import date
from pathlib import Path

from pydantic import BaseModel, ConfigDict

from analysis.geometry import TiltGeometry
from rig.config import DEFAULT_RIG, RigConfig, load_rig
from rig.kinds import registry as _kinds  # noqa: F401 - registers the instrument kinds a rig file may name
from rig.run_dir import RunDir

#: latitude tolerance of surveyed site coordinates, degrees (rectangular)
DEFAULT_LATITUDE_TOL_DEG = 0.01


class Reference(BaseModel):
    """A reference standard as the certificate lists it."""

    model_config = ConfigDict(frozen=True)

    name: str
    description: str
    serial: str
    certificate: str
    calibrated: date | None
    calibration_due: date
    uncertainty: str


class CalibrationContext(BaseModel):
    """Everything an analysis needs from the rig file, in SI units, immutable."""

    model_config = ConfigDict(frozen=True)

    source: str  # the rig file it was built from
    rig_name: str
    simulated: bool
    site_name: str
    latitude_deg: float
    longitude_deg: float
    height_m: float
    latitude_tol_deg: float = DEFAULT_LATITUDE_TOL_DEG
    heading_tol_deg: float = 0.5  # the pier's heading mark (rectangular)
    level_tol_deg: float = 0.1  # levelling of a placement on the pier (rectangular)
    placement_tol_deg: float = 0.5  # a placement's turn from the heading it states (rectangular)
    gravity: float  # m/s²
    gravity_uncertainty: float  # m/s², half-width of a rectangular distribution (as the budget states)
    gravity_source: str
    ambient: float  # °C
    tilt: TiltGeometry  # lever/bridge set-up (paper section 2.1)
    temperature_tilt: TiltGeometry  # the bridge directly on the table (section 2.4)
    accelerometer_step: float  # m
    gauge_tolerance: float  # m
    temperature_setup_description: str
    time_base_ppm: float
    references: tuple[Reference, ...]
    network: str
    location: str

    @classmethod
    def from_rig(cls, rig: RigConfig, source: str | Path = "") -> CalibrationContext:
        """The context of a validated rig configuration."""
        g = rig.geometry
        ts = g.temperature_setup
        common = {"height_mm": g.tilt_step * 1e3, "length_mm": g.bridge_length * 1e3,
                  "height_tol_mm": g.gauge_tolerance * 1e3, "length_tol_mm": g.bridge_length_tolerance * 1e3,
                  "alignment_tol_rad": g.alignment_tolerance, "sources": dict(g.sources)}
        tilt = TiltGeometry(lever=g.lever_factor, lever_tol=g.lever_factor_tolerance, **common)
        temperature_tilt = TiltGeometry(lever=ts.lever_factor, lever_tol=ts.lever_factor_tolerance, **common)
        refs = tuple(Reference(name=n, description=r.description, serial=r.serial, certificate=r.certificate,
                               calibrated=r.calibrated, calibration_due=r.calibration_due, uncertainty=r.uncertainty)
                     for n, r in rig.references.items())
        return cls(
            source=str(source), rig_name=rig.name, simulated=rig.simulated, site_name=rig.site.name,
            latitude_deg=rig.site.latitude_deg, longitude_deg=rig.site.longitude_deg, height_m=rig.site.height_m,
            latitude_tol_deg=math.degrees(rig.site.latitude_tolerance),
            heading_tol_deg=math.degrees(rig.site.heading_tolerance),
            level_tol_deg=math.degrees(rig.site.levelling_tolerance),
            placement_tol_deg=math.degrees(rig.site.placement_tolerance),
            gravity=rig.site.gravity, gravity_uncertainty=rig.site.gravity_uncertainty,
            gravity_source=rig.site.gravity_source, ambient=rig.site.ambient, tilt=tilt,
            temperature_tilt=temperature_tilt,
            accelerometer_step=g.accelerometer_step, gauge_tolerance=g.gauge_tolerance,
            temperature_setup_description=ts.description, time_base_ppm=rig.time_base_ppm, references=refs,
            network=rig.recording.network, location=rig.recording.location,
        )

    @classmethod
    def from_file(cls, path: str | Path) -> CalibrationContext:
        """Load and validate a rig file (errors name file:line:column) and build its context."""
        return cls.from_rig(load_rig(path), path)

    @classmethod
    def of_run(cls, run_dir: str | Path | RunDir) -> CalibrationContext:
        """The context of record of a run: its own ``rig.yaml`` (a regular file inside the run, read once
        per :class:`~rig.run_dir.RunDir`)."""
        run = run_dir if isinstance(run_dir, RunDir) else RunDir(run_dir)
        return cls.from_rig(run.rig(), run.rig_file)

    @classmethod
    def for_sources(cls, sources: list[str] | list[Path]) -> CalibrationContext:
        """The first run directory's context among ``sources``, else the lab's default rig file."""
        for s in sources:
            if RunDir(s).rig_file.is_file() and RunDir(s).is_run():
                return cls.of_run(s)
        return cls.from_file(DEFAULT_RIG)

    @property
    def temperature_angle_rad(self) -> float:
        """The temperature set-up's input angle, arcsin(a·h/L) (2.46914e-3 rad for the paper's rig)."""
        return self.temperature_tilt.angle()

    def geometry_of(self, setup: str) -> TiltGeometry:
        """The tilt geometry of a set-up: ``lever`` (the rolling lever, section 2.1) or ``direct`` (the
        bridge on the table, the temperature set-up of section 2.4)."""
        return self.temperature_tilt if setup == "direct" else self.tilt

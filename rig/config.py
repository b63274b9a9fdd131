"""The rig configuration: the rig file's model and its loader, and the one place the configuration's
public names are imported from.

``config/rig.yaml`` is the single place that says which instrument is on which port (QCoDeS
style); ``config/rig.sim.yaml`` is the same rig on the built-in simulators. Quantities are written
with units and stored in canonical units (see :mod:`rig.units`). The parts of the rig file live in
their own modules (:mod:`rig.config_site`, :mod:`rig.config_instruments`, :mod:`rig.config_safety`,
the field types in :mod:`rig.config_types`), the sensor inventory and its loader in
:mod:`rig.config_sensors`; they are re-exported here.
"""

from __future__ import annotations

import re
from pathlib import Path

from pydantic import Field, field_validator

from drivers.base import CHANNELS  # the one channel list (the IMU50 frame order)
from rig.config_instruments import (
    AnyInstrumentConfig,
    InstrumentConfig,
    InstrumentKinds,
    SerialLine,
    instrument_kinds,
    use_instrument_kinds,
)
from rig.config_safety import Interlock, Safety
from rig.config_sensors import (
    ACCEL_CHANNELS,
    GYRO_CHANNELS,
    ChannelSpec,
    DataSheet,
    Lowpass,
    ModelResponse,
    SensorInventory,
    SensorSpec,
    load_sensors,
)
from rig.config_site import Geometry, ReferenceEquipment, Site, TemperatureSetup
from rig.config_types import (
    MAX_STEP_SECONDS,
    Acceleration,
    Duration,
    EarthGravity,
    Frequency,
    Length,
    NonNegativeAcceleration,
    NonNegativeAccelerationDrift,
    NonNegativeAngle,
    NonNegativeAngularRate,
    NonNegativeAngularRateDrift,
    NonNegativeDataSize,
    NonNegativeLength,
    NonNegativeTempco,
    PlausibleTemperature,
    PositiveDuration,
    PositiveFrequency,
    PositiveLength,
    PositiveSpeed,
    PositiveTemperatureDifference,
    Speed,
    StepDuration,
    Strict,
    Temperature,
    TemperatureDifference,
)
from rig.limits import InputLimits
from rig.paths import DEFAULT_RIG, DEFAULT_SENSORS, DEFAULT_SIM_RIG, REPO_ROOT
from rig.store_url import check_store_url
from rig.yaml_source import (
    Mark,
    SourceDoc,
    load_model,
)

#: time-base tolerance when the rig file's ``references.time_base`` states none (a 20 ppm crystal)
DEFAULT_TIME_BASE_PPM = 20.0


class RecordingConfig(Strict):
    """How runs are recorded."""

    network: str = Field("XX", max_length=2)
    location: str = Field("00", max_length=2)
    chunk: PositiveDuration = 10.0
    # between chunks, every batch of frames taken is appended to data/.tail at most this often, so
    # that a killed process loses only what it had not yet taken (rig resume writes it into the
    # archive); none: a kill loses up to a chunk
    tail: PositiveDuration | None = None
    reading_interval: PositiveDuration = 10.0
    # fsync every journal line and archive chunk: a power cut then loses nothing written. Data
    # survive a killed process without it (they are in the page cache already).
    fsync: bool = True


class RigConfig(Strict):
    """A whole rig: site, geometry, instruments, references, safety."""

    name: str
    simulated: bool = False
    site: Site
    geometry: Geometry = Geometry()
    instruments: dict[str, AnyInstrumentConfig]
    references: dict[str, ReferenceEquipment] = {}
    safety: Safety = Safety()
    recording: RecordingConfig = RecordingConfig()
    # folders (relative to the rig file) an 'include' may reach besides the procedure's own tree
    include_path: list[str] = []
    limits: InputLimits = InputLimits()
    # the laboratory's shared store (postgresql://...; rig.store_url): None, the laboratory file's or
    # runs/index.sqlite
    history: str | None = None

    @field_validator("history")
    @classmethod
    def _store_url(cls, v: str | None) -> str | None:
        return check_store_url(v) if v else None

    @field_validator("instruments")
    @classmethod
    def _names(cls, v: dict[str, InstrumentConfig]) -> dict[str, InstrumentConfig]:
        for name in v:
            if not name.isidentifier():
                raise ValueError(f"instrument name '{name}' must be a plain identifier")
        return v

    @property
    def time_base_ppm(self) -> float:
        """The IMU time base's tolerance (rectangular, ppm) from ``references.time_base``; 20 ppm (a plain
        crystal) when the rig file states none."""
        tb = self.references.get("time_base")
        m = re.search(r"([0-9.]+)\s*ppm", tb.uncertainty) if tb is not None else None
        return float(m.group(1)) if m else DEFAULT_TIME_BASE_PPM

    def temperature_uncertainty(self, reference: str) -> float:
        """Standard uncertainty (K) of the reference thermometer ``references.<reference>`` ('0.2 K (k=2)'),
        0 when the rig file states none."""
        ref = self.references.get(reference)
        m = re.search(r"([0-9.]+)\s*K\s*\(k\s*=\s*([0-9.]+)\)", ref.uncertainty) if ref is not None else None
        return float(m.group(1)) / float(m.group(2)) if m else 0.0

    def names_of_kind(self, kind: str) -> list[str]:
        """The names this rig file gives its instruments of ``kind``, in file order (a lab names them
        as it likes: what a step or an analysis needs is the kind)."""
        return [name for name, cfg in self.instruments.items() if cfg.kind == kind]


def load_rig_doc(path: str | Path) -> tuple[RigConfig, SourceDoc]:
    """Load and validate a rig file, keeping its source marks."""
    return load_model(path, RigConfig, "a rig file")


def load_rig(path: str | Path = DEFAULT_RIG) -> RigConfig:
    """Load and validate a rig file."""
    return load_rig_doc(path)[0]


def reference_due_marks(doc: SourceDoc) -> dict[str, Mark]:
    """Where each reference's ``calibration_due`` is written in the rig file."""
    refs = doc.data.get("references", {}) if isinstance(doc.data, dict) else {}
    return {name: doc.mark(("references", name, "calibration_due")) for name in refs}


__all__ = [
    "ACCEL_CHANNELS",
    "CHANNELS",
    "GYRO_CHANNELS",
    "DEFAULT_RIG",
    "DEFAULT_SENSORS",
    "DEFAULT_SIM_RIG",
    "DEFAULT_TIME_BASE_PPM",
    "MAX_STEP_SECONDS",
    "REPO_ROOT",
    # the rig file
    "AnyInstrumentConfig",
    "Geometry",
    "InstrumentConfig",
    "InstrumentKinds",
    "Interlock",
    "RecordingConfig",
    "ReferenceEquipment",
    "RigConfig",
    "Safety",
    "SerialLine",
    "Site",
    "TemperatureSetup",
    "instrument_kinds",
    "load_rig",
    "load_rig_doc",
    "reference_due_marks",
    "use_instrument_kinds",
    # the sensor inventory
    "ChannelSpec",
    "DataSheet",
    "Lowpass",
    "ModelResponse",
    "SensorInventory",
    "SensorSpec",
    "load_sensors",
    # the field types of the models
    "Acceleration",
    "Duration",
    "EarthGravity",
    "Frequency",
    "Length",
    "NonNegativeAcceleration",
    "NonNegativeAccelerationDrift",
    "NonNegativeAngle",
    "NonNegativeAngularRate",
    "NonNegativeAngularRateDrift",
    "NonNegativeDataSize",
    "NonNegativeLength",
    "NonNegativeTempco",
    "PlausibleTemperature",
    "PositiveDuration",
    "PositiveFrequency",
    "PositiveLength",
    "PositiveSpeed",
    "PositiveTemperatureDifference",
    "Speed",
    "StepDuration",
    "Strict",
    "Temperature",
    "TemperatureDifference",
]

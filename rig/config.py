"""The rig configuration and the sensor inventory: pydantic models and their loaders.

``config/rig.yaml`` is the single place that says which instrument is on which port (QCoDeS
style); ``config/rig.sim.yaml`` is the same rig on the built-in simulators. Quantities are written
with units and stored in canonical units (see :mod:`rig.units`).
"""

from __future__ import annotations

import math
import re
from datetime import date
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, Protocol

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    SerializeAsAny,
    WrapValidator,
    field_validator,
    model_validator,
)

from drivers.base import CHANNELS  # the one channel list (the IMU50 frame order)

if TYPE_CHECKING:
    from analysis.calibration_earth import BiasLimits
from rig.limits import Limits
from rig.names import name_problem
from rig.paths import DEFAULT_RIG, DEFAULT_SENSORS, DEFAULT_SIM_RIG, REPO_ROOT
from rig.store_url import check_store_url
from rig.units import CANONICAL, parse_quantity
from rig.yaml_source import Diagnostic, DiagnosticError, Mark, SourceDoc, load_yaml, validate_model

GYRO_CHANNELS = CHANNELS[:3]
#: time-base tolerance when the rig file's ``references.time_base`` states none (a 20 ppm crystal)
DEFAULT_TIME_BASE_PPM = 20.0
ACCEL_CHANNELS = CHANNELS[3:]


def _q(dimension: str, *, gt: float | None = None, ge: float | None = None, le: float | None = None) -> Any:
    """Parse a quantity of ``dimension`` and check it against bounds given in the canonical unit."""

    def parse(v: Any) -> float:
        q = parse_quantity(v, dimension)
        unit = CANONICAL[dimension]
        if gt is not None and not q.value > gt:
            raise ValueError(f"must be more than {gt:g} {unit}, got '{q}'")
        if ge is not None and not q.value >= ge:
            raise ValueError(f"must be at least {ge:g} {unit}, got '{q}'")
        if le is not None and not q.value <= le:
            raise ValueError(f"must be at most {le:g} {unit}, got '{q}'")
        return q.value

    return BeforeValidator(parse)


# One step of a procedure lasts at most a year: longer is a typo, and sums of such stay finite.
MAX_STEP_SECONDS = 366 * 86400.0

Duration = Annotated[float, _q("duration")]
Length = Annotated[float, _q("length")]
Temperature = Annotated[float, _q("temperature")]
TemperatureDifference = Annotated[float, _q("temperature_difference")]
Frequency = Annotated[float, _q("frequency")]
Speed = Annotated[float, _q("speed")]
Acceleration = Annotated[float, _q("acceleration")]
# the non-physical values (a zero bridge, a negative wait) refused where they are written
PositiveDuration = Annotated[float, _q("duration", gt=0, le=MAX_STEP_SECONDS)]
StepDuration = Annotated[float, _q("duration", ge=0, le=MAX_STEP_SECONDS)]
PositiveLength = Annotated[float, _q("length", gt=0)]
NonNegativeLength = Annotated[float, _q("length", ge=0)]
PositiveTemperatureDifference = Annotated[float, _q("temperature_difference", gt=0)]
PositiveFrequency = Annotated[float, _q("frequency", gt=0)]
PositiveSpeed = Annotated[float, _q("speed", gt=0)]
NonNegativeAcceleration = Annotated[float, _q("acceleration", ge=0)]
NonNegativeDataSize = Annotated[float, _q("data_size", ge=0)]
NonNegativeAngle = Annotated[float, _q("angle", ge=0, le=math.pi / 2)]
NonNegativeAngularRate = Annotated[float, _q("angular_rate", ge=0)]
NonNegativeAngularRateDrift = Annotated[float, _q("angular_rate_drift", ge=0)]
NonNegativeAccelerationDrift = Annotated[float, _q("acceleration_drift", ge=0)]
NonNegativeTempco = Annotated[float, _q("temperature_coefficient", ge=0)]
# the physical range of the units the rig sees: -273.15 degC is absolute zero
PlausibleTemperature = Annotated[float, _q("temperature", ge=-273.15, le=1000.0)]
# surface gravity on Earth lies between 9.76 and 9.84 m/s²; the band leaves room for odd sites
EarthGravity = Annotated[float, _q("acceleration", ge=9.7, le=9.9)]


class Strict(BaseModel):
    """Base for config models: unknown keys are errors (a typo must not pass silently)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class SerialLine(Strict):
    """Serial line settings (ignored by socket:// in simulation, used on the real port)."""

    baudrate: int = Field(115200, gt=0)
    bytesize: Literal[5, 6, 7, 8] = 8
    parity: Literal["N", "E", "O"] = "N"
    stopbits: Literal[1, 2] = 1
    dtr: bool | None = None
    rts: bool | None = None


class InstrumentConfig(Strict):
    """What every instrument of the rig has: what it is, which driver speaks to it, and where.

    Each instrument kind (rig/kinds/) extends this with its own settings and each of its drivers with
    the driver's; a rig file's entry is validated against the model of the kind and driver it names
    (see :func:`_by_kind`), an entry without ``driver:`` against its kind's default driver.
    """

    kind: str
    driver: str
    url: str
    model: str = ""
    serial: SerialLine = SerialLine()
    timeout: PositiveDuration = 2.0

    @field_validator("kind")
    @classmethod
    def _known_kind(cls, v: str) -> str:
        kinds = instrument_kinds().kind_names()
        if v not in kinds:
            raise ValueError(f"unknown instrument kind '{v}' (kinds: {', '.join(kinds)})")
        return v

    @model_validator(mode="after")
    def _kind_fields(self) -> InstrumentConfig:
        drivers = instrument_kinds().driver_names(self.kind)
        if self.driver not in drivers:
            raise ValueError(f"a {self.kind} has no driver '{self.driver}' (its drivers: {', '.join(drivers)})")
        return self


class InstrumentKinds(Protocol):
    """What a rig file's entries are validated against: the instrument kinds and their drivers."""

    def kind_names(self) -> list[str]: ...

    def default_driver(self, kind: str) -> str: ...

    def driver_names(self, kind: str) -> list[str]: ...

    def config_model(self, kind: str, driver: str) -> type[InstrumentConfig] | None: ...


# the kinds are plug-ins above this data model: their registry hands itself in (use_instrument_kinds)
_instrument_kinds: InstrumentKinds | None = None


def use_instrument_kinds(kinds: InstrumentKinds) -> None:
    """Validate rig files' instrument entries against ``kinds`` (rig/kinds/registry.py calls it)."""
    global _instrument_kinds
    _instrument_kinds = kinds


def instrument_kinds() -> InstrumentKinds:
    """The instrument kinds and drivers a rig file may name."""
    if _instrument_kinds is None:
        # a programming error, not a bad rig file: RuntimeError passes through pydantic's validation
        raise RuntimeError("no instrument kinds are registered: import rig.kinds.registry before reading a rig file")
    return _instrument_kinds


def _by_kind(value: Any, handler: Any) -> Any:
    """Validate a rig file's instrument entry with the config model of the kind and driver it names."""
    kinds = instrument_kinds()
    if isinstance(value, dict) and isinstance(value.get("kind"), str) and value["kind"] in kinds.kind_names():
        kind = value["kind"]
        driver = value.get("driver", kinds.default_driver(kind))
        model = kinds.config_model(kind, driver) if isinstance(driver, str) else None
        if model is not None:
            return model.model_validate(value)
        if isinstance(driver, str):  # the settings of a driver nobody knows cannot be checked either
            raise ValueError(f"a {kind} has no driver '{driver}' (its drivers: {', '.join(kinds.driver_names(kind))})")
    return handler(value)


AnyInstrumentConfig = Annotated[SerializeAsAny[InstrumentConfig], WrapValidator(_by_kind)]


class Site(Strict):
    """Where the rig stands: the earth-rotation and gravity references depend on it."""

    name: str
    latitude_deg: float = Field(ge=-90, le=90)
    longitude_deg: float = Field(ge=-180, le=180)
    height_m: float = Field(ge=-500.0, le=9000.0)  # the Dead Sea shore to above Everest
    gravity: EarthGravity
    gravity_source: str = ""
    gravity_uncertainty: NonNegativeAcceleration = 1e-5  # half-width of a rectangular distribution
    ambient: PlausibleTemperature = 15.0
    # tolerances (rectangular half-widths) of what the earth references rely on: the surveyed
    # latitude, the pier's heading mark, and how level the sensor is set on the pier (spirit level)
    latitude_tolerance: NonNegativeAngle = math.radians(0.01)
    heading_tolerance: NonNegativeAngle = math.radians(0.5)
    levelling_tolerance: NonNegativeAngle = math.radians(0.1)
    placement_tolerance: NonNegativeAngle = math.radians(0.5)  # a placement's turn from the mark's heading


class TemperatureSetup(Strict):
    """The alternative tilt set-up for temperature tests: bridge directly on the table.

    Its input angle is θ = arcsin(a·h/L) with this set-up's lever factor (1: the bridge rests on the
    table itself) and the geometry's step and bridge: 2.46914e-3 rad for the paper's rig, whose
    "2.47e-3 ± 3.29e-6 rad" is that angle rounded, with the gauge's and the bridge's half-widths
    combined. ``angle_rad`` and ``angle_uncertainty_rad`` of older rig files are read but not used
    (the rounded 2.47e-3 biased every sweep scale factor by −3.5e-4).
    """

    description: str = ""
    lever_factor: float = Field(1.0, gt=0, le=1)
    lever_factor_tolerance: float = Field(0.0, ge=0)
    angle_rad: float | None = Field(None, gt=0, lt=1.5708)
    angle_uncertainty_rad: float | None = Field(None, ge=0)


class Geometry(Strict):
    """Tilt and step table geometry (section 2.1 and 2.2 of the paper)."""

    lever_factor: float = Field(1.0 / 3.0, gt=0, le=1)
    lever_factor_tolerance: float = Field(0.0, ge=0)  # rectangular half-width
    bridge_length: PositiveLength = 0.405
    bridge_length_tolerance: NonNegativeLength = 0.5e-3  # rectangular half-width
    tilt_step: PositiveLength = 1e-3
    gauge_tolerance: NonNegativeLength = 0.0005e-3  # rectangular half-width of every stroke (the gauge)
    # the stroke's own variation from move to move (σ): random per step, so in the steps' Type A
    step_repeatability: NonNegativeLength = 0.0
    accelerometer_step: PositiveLength = 0.662e-3
    # how far a placement of the sensor on the bridge may be turned from the tilt axis (rectangular):
    # the sensing axis then sees θ·cos α, a one-sided error, and the other axes sin α of the tilt
    alignment_tolerance: NonNegativeAngle = 1e-4
    temperature_setup: TemperatureSetup = TemperatureSetup()
    #: where each tolerance comes from (field name -> text), for the budgets; a tolerance of zero
    #: needs a reason here (DESIGN: "a line with zero uncertainty needs a reason in the rig file")
    sources: dict[str, str] = {}

    @model_validator(mode="after")
    def _tilt_possible(self) -> Geometry:
        if self.lever_factor * self.tilt_step >= self.bridge_length:
            raise ValueError("lever_factor × tilt_step must be shorter than bridge_length (θ = arcsin(a·h/L))")
        return self

    @property
    def tilt_angle_rad(self) -> float:
        """θ = arcsin(a·h/L) for one tilt step (8.23e-4 rad for the paper's rig)."""
        return math.asin(self.lever_factor * self.tilt_step / self.bridge_length)

    @property
    def temperature_angle_rad(self) -> float:
        """θ = arcsin(a·h/L) of the temperature set-up (2.46914e-3 rad for the paper's rig)."""
        return math.asin(self.temperature_setup.lever_factor * self.tilt_step / self.bridge_length)


class ReferenceEquipment(Strict):
    """A reference standard with its own calibration (traceability on the certificate)."""

    description: str
    serial: str = ""
    certificate: str = ""
    calibrated: date | None = None
    calibration_due: date
    uncertainty: str = ""


class Interlock(Strict):
    """A continuously watched condition and what the engine does when it trips."""

    reaction: Literal["pause", "abort"] = "abort"


class Safety(Strict):
    """Limits no procedure may exceed, and the interlocks the engine watches."""

    max_chamber_temperature: PlausibleTemperature = 55.0
    min_chamber_temperature: PlausibleTemperature = 5.0
    max_disagreement: PositiveTemperatureDifference = 3.0
    table_travel_min: Length = -10e-3
    table_travel_max: Length = 10e-3
    imu_stall_timeout: PositiveDuration = 2.0
    # free space the runs directory's file system must keep: a run does not start below it, and the
    # disk_space interlock trips when a run brings it there (0: not watched)
    min_free_disk: NonNegativeDataSize = 200e6
    over_temperature: Interlock = Interlock(reaction="abort")
    disagreement: Interlock = Interlock(reaction="pause")
    imu_stall: Interlock = Interlock(reaction="abort")
    instrument_lost: Interlock = Interlock(reaction="pause")
    disk_space: Interlock = Interlock(reaction="pause")

    @model_validator(mode="after")
    def _ordered(self) -> Safety:
        if self.min_chamber_temperature >= self.max_chamber_temperature:
            raise ValueError("min_chamber_temperature must be below max_chamber_temperature")
        if self.table_travel_min >= self.table_travel_max:
            raise ValueError("table_travel_min must be below table_travel_max")
        return self


class Recording(Strict):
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
    recording: Recording = Recording()
    # folders (relative to the rig file) an 'include' may reach besides the procedure's own tree
    include_path: list[str] = []
    limits: Limits = Limits()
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


class ChannelSpec(Strict):
    """One channel of a unit: connected or not, and its nominal scale factor."""

    connected: bool = True
    scale_factor: float | None = Field(None, gt=0)  # counts per rad/s (HJ*) or per m/s^2 (HN*)
    std: float | None = Field(None, ge=0)
    source: str = ""
    #: white noise of the simulated unit's channel relative to the model's default (a noisier channel)
    noise_scale: float = Field(1.0, gt=0)
    #: the unit's own constants where they are known (the simulator draws the others within the
    #: data sheet's limits): turn-on bias (rad/s, m/s²), its drift (per s), the scale factor's
    #: temperature coefficient (1/K); written with units (``0.04 deg/h``, ``13.4 mg``, ``5 ppm/K``)
    bias: float | None = None
    bias_drift: float | None = None
    tempco: float | None = None


def _channel(v: Any) -> Any:
    if v == "nc":
        return {"connected": False, "source": "not connected"}
    return {} if v is None else v


#: how each channel's constants are written: (bias, bias drift) dimensions of gyros and accelerometers
_CONSTANT_DIMENSIONS = {"gyro": ("angular_rate", "angular_rate_drift"),
                        "accelerometer": ("acceleration", "acceleration_drift")}


def _channel_constants(channel: str, spec: Any) -> Any:
    """A channel entry with its bias, drift and temperature coefficient parsed in the channel's units."""
    if not isinstance(spec, dict):
        return spec
    bias_dim, drift_dim = _CONSTANT_DIMENSIONS["gyro" if channel in GYRO_CHANNELS else "accelerometer"]
    out = dict(spec)
    for key, dim in (("bias", bias_dim), ("bias_drift", drift_dim), ("tempco", "temperature_coefficient")):
        if out.get(key) is not None and not isinstance(out[key], int | float):
            try:
                out[key] = parse_quantity(out[key], dim).value
            except ValueError as exc:
                raise ValueError(f"{channel}.{key}: {exc}") from None
    return out


class SensorSpec(Strict):
    """One IMU50 unit of the inventory."""

    serial: str
    channels: dict[str, Annotated[ChannelSpec, BeforeValidator(_channel)]] = {}

    @field_validator("channels", mode="before")
    @classmethod
    def _constants(cls, v: Any) -> Any:
        if not isinstance(v, dict):
            return v
        return {ch: _channel_constants(ch, _channel(spec)) for ch, spec in v.items()}

    @field_validator("serial")
    @classmethod
    def _serial(cls, v: str) -> str:
        if (problem := name_problem(v)) is not None:
            raise ValueError(f"{problem} (the serial names the unit's runs, archive station and certificates)")
        return v

    @field_validator("channels")
    @classmethod
    def _known(cls, v: dict[str, ChannelSpec]) -> dict[str, ChannelSpec]:
        for ch in v:
            if ch not in CHANNELS:
                raise ValueError(f"unknown channel '{ch}' (channels: {', '.join(CHANNELS)})")
        return v

    def is_connected(self, channel: str) -> bool:
        """False for channels marked 'nc'."""
        spec = self.channels.get(channel)
        return spec is None or spec.connected


class DataSheet(Strict):
    """Limits the model's data sheet states for every unit (rectangular half-widths): what a budget
    takes where a result cannot separate a quantity (the bias, from one orientation), and what the
    simulator draws a unit's constants within where the inventory does not give them."""

    source: str = ""
    gyro_bias: NonNegativeAngularRate | None = None  # turn-on bias
    gyro_bias_drift: NonNegativeAngularRateDrift | None = None  # its drift after power-up
    accelerometer_bias: NonNegativeAcceleration | None = None
    accelerometer_bias_drift: NonNegativeAccelerationDrift | None = None
    gyro_misalignment: NonNegativeAngle | None = None  # of each sensing axis towards each other one
    accelerometer_misalignment: NonNegativeAngle | None = None
    gyro_tempco: NonNegativeTempco | None = None  # of the scale factor
    accelerometer_tempco: NonNegativeTempco | None = None
    gyro_range: NonNegativeAngularRate | None = None  # measuring range (peak): where the ORD clips
    accelerometer_range: NonNegativeAcceleration | None = None

    def measuring_range(self, channel: str) -> float | None:
        """The peak input (rad/s, m/s²) the model measures on ``channel``; None: not stated."""
        return self.gyro_range if channel in GYRO_CHANNELS else self.accelerometer_range

    def limits(self) -> dict[str, float]:
        """The limits it states, by name (SI units)."""
        return {k: float(v) for k, v in self.model_dump(exclude={"source"}).items() if v is not None}

    def bias_limits(self, triad: Literal["gyro", "accelerometer"]) -> BiasLimits | None:
        """The bias limits of the gyros or the accelerometers, for a result from one orientation (None:
        the data sheet states none, so such a result is indicative)."""
        from analysis.calibration_earth import BiasLimits

        bias = getattr(self, f"{triad}_bias")
        if bias is None:
            return None
        return BiasLimits(bias=bias, drift=getattr(self, f"{triad}_bias_drift") or 0.0,
                          source=self.source or "data sheet")


class Lowpass(Strict):
    """A low-pass of the model's response (its anti-alias filter), as a Butterworth of ``order`` poles."""

    corner: PositiveFrequency
    order: int = Field(ge=1, le=10)


class ModelResponse(Strict):
    """The model's response as each certificate's StationXML states it: a sensor stage with the
    certified sensitivity at ``sensitivity_frequency`` (and the low-pass, where the model has one),
    then the digitiser at the rig file's IMU sample rate."""

    source: str = ""
    sensitivity_frequency: PositiveFrequency = 0.1
    lowpass: Lowpass | None = None

    @model_validator(mode="after")
    def _in_band(self) -> ModelResponse:
        # the certified value is a DC sensor's: stated where the response is flat, below the low-pass
        if self.lowpass is not None and self.lowpass.corner <= self.sensitivity_frequency:
            raise ValueError(f"sensitivity_frequency {self.sensitivity_frequency:g} Hz is not below the low-pass "
                             f"corner {self.lowpass.corner:g} Hz")
        return self


class SensorInventory(Strict):
    """The sensors the lab calibrates (``config/sensors.yaml``)."""

    model: str = "IMU50"
    manufacturer: str = "iXblue"
    nominal_gyro_scale_factor: float = Field(201000.0, gt=0)
    nominal_accelerometer_scale_factor: float = Field(412000.0, gt=0)
    datasheet: DataSheet = DataSheet()
    response: ModelResponse = ModelResponse()
    sensors: list[SensorSpec]

    def get(self, serial: str) -> SensorSpec:
        """The unit with ``serial``; KeyError lists the known ones."""
        for s in self.sensors:
            if s.serial == serial:
                return s
        raise KeyError(f"unknown sensor serial '{serial}' (known: {', '.join(s.serial for s in self.sensors)})")

    def scale_factor(self, sensor: SensorSpec, channel: str) -> float:
        """The unit's scale factor for ``channel`` (the inventory value, else the model's nominal)."""
        spec = sensor.channels.get(channel)
        if spec is not None and spec.scale_factor is not None:
            return spec.scale_factor
        return self.nominal_gyro_scale_factor if channel in GYRO_CHANNELS else self.nominal_accelerometer_scale_factor


def load_rig_doc(path: str | Path) -> tuple[RigConfig, SourceDoc]:
    """Load and validate a rig file, keeping its source marks."""
    doc = load_yaml(path)
    if not isinstance(doc.data, dict):
        raise DiagnosticError([Diagnostic(Mark(doc.name, 1, 1), "a rig file must be a mapping")])
    return validate_model(RigConfig, doc), doc


def load_rig(path: str | Path = DEFAULT_RIG) -> RigConfig:
    """Load and validate a rig file."""
    return load_rig_doc(path)[0]


def load_sensors(path: str | Path = DEFAULT_SENSORS) -> SensorInventory:
    """Load and validate the sensor inventory."""
    doc = load_yaml(path)
    inventory = validate_model(SensorInventory, doc)
    # two entries with one serial: whichever came first would silently win
    first: dict[str, int] = {}
    errors = []
    for i, sensor in enumerate(inventory.sensors):
        if sensor.serial in first:
            where = doc.mark(("sensors", first[sensor.serial], "serial"))
            errors.append(Diagnostic(doc.mark(("sensors", i, "serial")),
                                     f"duplicate sensor serial '{sensor.serial}' (first at line {where.line})"))
        first.setdefault(sensor.serial, i)
    if errors:
        raise DiagnosticError(errors)
    return inventory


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
    "InstrumentConfig",
    "REPO_ROOT",
    "RigConfig",
    "SensorInventory",
    "SensorSpec",
    "load_rig",
    "load_rig_doc",
    "load_sensors",
]

"""The sensor inventory (``config/sensors.yaml``): the units the lab calibrates, their model's data
sheet and response, and its loader."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import BeforeValidator, Field, field_validator, model_validator

from drivers.base import CHANNELS  # the one channel list (the IMU50 frame order)

if TYPE_CHECKING:
    from analysis.calibration_earth import BiasLimits
from rig.config_types import (
    NonNegativeAcceleration,
    NonNegativeAccelerationDrift,
    NonNegativeAngle,
    NonNegativeAngularRate,
    NonNegativeAngularRateDrift,
    NonNegativeTempco,
    PositiveFrequency,
    Strict,
)
from rig.names import name_problem
from rig.paths import DEFAULT_SENSORS
from rig.units import parse_quantity
from rig.yaml_source import Diagnostic, DiagnosticError, load_yaml, validate_model

GYRO_CHANNELS = CHANNELS[:3]
ACCEL_CHANNELS = CHANNELS[3:]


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

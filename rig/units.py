"""Quantities with units, as written in procedure and rig files (``10 s``, ``1 h``, ``45 degC``).

A small closed table instead of pint: procedure authors write ``1 h`` for an hour, which pint
reads as Planck's constant, and a closed table lets an error list exactly what is accepted.
Values are stored in one canonical unit per dimension: s, m, degC, K (temperature differences),
rad, Hz, m/s, m/s², K/s, B, rad/s, rad/s², m/s³, 1/K.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

# unit -> (dimension, factor to canonical)
_UNITS: dict[str, tuple[str, float]] = {
    "ms": ("duration", 1e-3),
    "s": ("duration", 1.0),
    "min": ("duration", 60.0),
    "h": ("duration", 3600.0),
    "d": ("duration", 86400.0),
    "um": ("length", 1e-6),
    "µm": ("length", 1e-6),
    "mm": ("length", 1e-3),
    "cm": ("length", 1e-2),
    "m": ("length", 1.0),
    "degC": ("temperature", 1.0),
    "°C": ("temperature", 1.0),
    "K": ("temperature_difference", 1.0),
    "urad": ("angle", 1e-6),
    "µrad": ("angle", 1e-6),
    "mrad": ("angle", 1e-3),
    "rad": ("angle", 1.0),
    "deg": ("angle", math.pi / 180.0),
    "mHz": ("frequency", 1e-3),
    "Hz": ("frequency", 1.0),
    "kHz": ("frequency", 1e3),
    "mm/s": ("speed", 1e-3),
    "m/s": ("speed", 1.0),
    "m/s^2": ("acceleration", 1.0),
    "m/s²": ("acceleration", 1.0),
    "K/min": ("temperature_rate", 1.0 / 60.0),
    "K/h": ("temperature_rate", 1.0 / 3600.0),
    "degC/min": ("temperature_rate", 1.0 / 60.0),
    "mg": ("acceleration", 9.80665e-3),  # milli-g (standard gravity), as data sheets give biases
    "ug": ("acceleration", 9.80665e-6),
    "µg": ("acceleration", 9.80665e-6),
    "rad/s": ("angular_rate", 1.0),
    "deg/s": ("angular_rate", math.pi / 180.0),
    "deg/h": ("angular_rate", math.pi / 180.0 / 3600.0),
    "deg/h/d": ("angular_rate_drift", math.pi / 180.0 / 3600.0 / 86400.0),  # a bias drift per day
    "rad/s^2": ("angular_rate_drift", 1.0),
    "mg/d": ("acceleration_drift", 9.80665e-3 / 86400.0),
    "ug/d": ("acceleration_drift", 9.80665e-6 / 86400.0),
    "m/s^3": ("acceleration_drift", 1.0),
    "ppm/K": ("temperature_coefficient", 1e-6),
    "1/K": ("temperature_coefficient", 1.0),
    "B": ("data_size", 1.0),
    "kB": ("data_size", 1e3),
    "MB": ("data_size", 1e6),
    "GB": ("data_size", 1e9),
    "KiB": ("data_size", 1024.0),
    "MiB": ("data_size", 1024.0**2),
    "GiB": ("data_size", 1024.0**3),
}

CANONICAL: dict[str, str] = {
    "duration": "s",
    "length": "m",
    "temperature": "degC",
    "temperature_difference": "K",
    "angle": "rad",
    "frequency": "Hz",
    "speed": "m/s",
    "acceleration": "m/s^2",
    "temperature_rate": "K/s",
    "data_size": "B",
    "angular_rate": "rad/s",
    "angular_rate_drift": "rad/s^2",
    "acceleration_drift": "m/s^3",
    "temperature_coefficient": "1/K",
}

_EXAMPLES: dict[str, str] = {
    "duration": "'10 s', '5 min', '1 h'",
    "length": "'1 mm', '662 um'",
    "temperature": "'45 degC'",
    "temperature_difference": "'0.5 K'",
    "angle": "'8.23e-4 rad', '0.05 deg'",
    "frequency": "'100 Hz'",
    "speed": "'1 mm/s'",
    "acceleration": "'9.80782 m/s^2'",
    "temperature_rate": "'1 K/min'",
    "data_size": "'500 MB', '2 GB'",
    "angular_rate": "'0.1 deg/h', '1e-6 rad/s'",
    "angular_rate_drift": "'0.03 deg/h/d'",
    "acceleration_drift": "'0.1 mg/d'",
    "temperature_coefficient": "'20 ppm/K'",
}

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_QUANTITY = re.compile(rf"^\s*({_NUMBER})\s*([^\d\s.+-]\S*)\s*$")
_BARE = re.compile(rf"^\s*{_NUMBER}\s*$")


class UnitError(ValueError):
    """A value that is not a quantity of the expected kind."""


@dataclass(frozen=True)
class Quantity:
    """A value in the canonical unit of its dimension, remembering how it was written."""

    value: float
    dimension: str
    text: str = ""

    def __str__(self) -> str:
        return self.text or f"{self.value:g} {CANONICAL[self.dimension]}"

    def __format__(self, spec: str) -> str:
        # '{T:.0f}' formats the number in the unit it was written in (45 degC -> '45'), so labels
        # like 'soak/{T:.0f}C' read naturally.
        if not spec:
            return str(self)
        return format(self.as_written(), spec)

    def as_written(self) -> float:
        """The number in the unit the author used."""
        if self.text:
            m = _QUANTITY.match(self.text)
            if m:
                return float(m.group(1))
        return self.value


def _unit_list(dimension: str) -> str:
    return ", ".join(u for u, (d, _) in _UNITS.items() if d == dimension)


def parse_quantity(raw: Any, dimension: str) -> Quantity:
    """Parse ``raw`` (``'10 s'`` or an existing Quantity) as a quantity of ``dimension``.

    A bare number is an error: the unit must be written. A temperature difference also accepts
    ``degC`` (a tolerance of 0.5 °C is 0.5 K).
    """
    if isinstance(raw, Quantity):
        if raw.dimension == dimension:
            return raw
        if dimension == "temperature_difference" and raw.dimension == "temperature":
            return Quantity(raw.value, dimension, raw.text)
        raise UnitError(f"'{raw}' is a {raw.dimension.replace('_', ' ')}, expected a {_kind(dimension)}")
    if isinstance(raw, bool) or raw is None:
        raise UnitError(f"expected a {_kind(dimension)} such as {_EXAMPLES[dimension]}, got {raw!r}")
    if isinstance(raw, int | float):
        raise UnitError(
            f"missing unit: {raw!r} is a bare number, expected a {_kind(dimension)} such as {_EXAMPLES[dimension]}"
        )
    text = str(raw).strip()
    if _BARE.match(text):
        raise UnitError(
            f"missing unit: {text!r} is a bare number, expected a {_kind(dimension)} such as {_EXAMPLES[dimension]}"
        )
    m = _QUANTITY.match(text)
    if not m:
        raise UnitError(f"cannot read {text!r} as a {_kind(dimension)}; write e.g. {_EXAMPLES[dimension]}")
    number, unit = float(m.group(1)), m.group(2)
    if unit not in _UNITS:
        raise UnitError(f"unknown unit {unit!r} in {text!r}; {_kind(dimension)} units: {_unit_list(dimension)}")
    dim, factor = _UNITS[unit]
    if dim != dimension and not (dimension == "temperature_difference" and dim == "temperature"):
        raise UnitError(f"{text!r} is a {dim.replace('_', ' ')}, expected a {_kind(dimension)} ({_unit_list(dimension)})")
    value = number if dim != dimension else number * factor
    # '1e999 s' reads as infinity and '1e308 d' overflows on conversion; neither is a time anyone means
    if not math.isfinite(value):
        raise UnitError(f"{text!r} is not a finite {_kind(dimension)}")
    return Quantity(value, dimension, text)


def _kind(dimension: str) -> str:
    return dimension.replace("_", " ")


def format_duration(seconds: float) -> str:
    """``H:MM:SS`` (with days when long), for plans and progress."""
    if not math.isfinite(seconds):
        return "unbounded"
    seconds = max(0, int(round(seconds)))
    d, rem = divmod(seconds, 86400)
    h, rem = divmod(rem, 3600)
    m, s = divmod(rem, 60)
    return f"{d}d {h:02d}:{m:02d}:{s:02d}" if d else f"{h}:{m:02d}:{s:02d}"


# ------------------------------------------------------------------ the certificate's units
#: degrees in a radian (the certificate shows angles and rates in degrees)
RAD_TO_DEG = 180.0 / math.pi
#: 1 rad/s in deg/h
RAD_S_TO_DEG_H = RAD_TO_DEG * 3600.0
#: a scale factor's unit, gyro and accelerometer
GYRO_SCALE_UNIT = "counts/(rad/s)"
ACC_SCALE_UNIT = "counts/(m/s²)"


def input_quantity(gyro: bool) -> tuple[str, str]:
    """The input of a channel's scale factor: (quantity, unit as StationXML writes it)."""
    return ("rotation rate", "rad/s") if gyro else ("acceleration", "m/s**2")


def noise_factors(gyro: bool) -> tuple[tuple[float, float, float], tuple[str, str, str]]:
    """The factors from the analysis' SI noise terms (N, B, K) to the certificate's units, and those units:
    rad/√s → deg/√h, rad/s → deg/h, rad/s/√s → deg/h/√h; m/s/√s → m/s/√h, m/s² stays, m/s²/√s → m/s²/√h."""
    if gyro:
        return (RAD_TO_DEG * 60.0, RAD_TO_DEG * 3600.0, RAD_TO_DEG * 3600.0 * 60.0), ("deg/√h", "deg/h", "deg/h/√h")
    return (60.0, 1.0, 60.0), ("m/s/√h", "m/s²", "m/s²/√h")

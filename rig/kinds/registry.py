"""The instrument kinds and drivers the rig knows: each a module exporting ``KIND`` or ``DRIVER``, listed below.

A kind is a role (rig/kinds/<kind>.py); a driver is one model of instrument in a role
(rig/kinds/drivers/<driver>.py). Adding a driver is its module and a line in :data:`DRIVER_MODULES`;
adding a kind, its module and a line in :data:`KIND_MODULES` (and a driver for it). The order of the
kinds is the teardown order too: the heater goes off before the table is stopped. Consumers select
instruments by what their kind does (:func:`temperature_readers`), never by a kind's name.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from functools import cache
from importlib import import_module

from rig.config import InstrumentConfig, RigConfig, use_instrument_kinds
from rig.kinds.base import Driver, Kind
from rig.kinds.live import InstrumentPanel

#: the modules that define a kind, one per line
KIND_MODULES = (
    "rig.kinds.temperature_controller",
    "rig.kinds.step_table",
    "rig.kinds.imu",
    "rig.kinds.thermometer",
)

#: the modules that define a driver, one per line
DRIVER_MODULES = (
    "rig.kinds.drivers.modbus_rtu",
    "rig.kinds.drivers.zaber_ascii",
    "rig.kinds.drivers.ixblue_imu50",
    "rig.kinds.drivers.metrahit",
)

KINDS: dict[str, Kind] = {}
_PLUGGED: list[Driver] = []  # drivers registered by a block of code (tests, plug-ins), not by a module line


def _checked(driver: Driver) -> Driver:
    """``driver``, once its entry is known to carry what every entry of its kind has."""
    kind = KINDS.get(driver.kind)
    if kind is not None and not issubclass(driver.config, kind.config):
        raise TypeError(f"the config of driver '{driver.name}' must extend the {kind.name}'s ({kind.config.__name__})")
    return driver


@cache
def _driver_of_module(module: str) -> Driver:
    driver = import_module(module).DRIVER
    if not isinstance(driver, Driver):
        raise TypeError(f"{module}.DRIVER is not a Driver")
    return _checked(driver)


def drivers() -> list[Driver]:
    """Every registered driver: those of :data:`DRIVER_MODULES` (read when asked, so a line added
    there counts from then on), then the plugged-in ones."""
    return [_driver_of_module(m) for m in DRIVER_MODULES] + _PLUGGED


def drivers_of(kind: str) -> dict[str, Driver]:
    """The drivers that fill the role ``kind``, by name."""
    return {d.name: d for d in drivers() if d.kind == kind}


def driver_of(cfg: InstrumentConfig) -> Driver:
    """The driver of one rig-file entry."""
    return drivers_of(cfg.kind)[cfg.driver]


def register(kind: Kind) -> Kind:
    """Add ``kind`` to the rig's vocabulary (rig files, procedures, engine, simulated rig)."""
    if kind.name in KINDS:
        raise ValueError(f"instrument kind '{kind.name}' is registered already")
    KINDS[kind.name] = kind
    return kind


@contextmanager
def registered(kind: Kind | None = None, *plugged: Driver) -> Iterator[Kind | None]:
    """``kind`` and/or drivers registered for the duration of a block (tests, plug-ins)."""
    if kind is not None:
        register(kind)
    known = {(d.kind, d.name) for d in drivers()}
    for d in plugged:
        if (d.kind, d.name) in known:
            raise ValueError(f"a {d.kind} driver '{d.name}' is registered already")
        _checked(d)
    _PLUGGED.extend(plugged)
    try:
        yield kind
    finally:
        for d in plugged:
            _PLUGGED.remove(d)
        if kind is not None:
            KINDS.pop(kind.name, None)


def kind_of(name: str) -> Kind:
    """The registered kind called ``name``."""
    return KINDS[name]


def temperature_readers(rig: RigConfig, role: str) -> list[str]:
    """The rig's instruments whose kind reads a temperature in ``role`` (``thermometer``: a reference
    probe; ``controller``: a controller's own), in rig-file order."""
    return [name for name, cfg in rig.instruments.items()
            if (kind := KINDS.get(cfg.kind)) is not None and kind.temperature is not None
            and kind.temperature[0] == role]


def panels(rig: RigConfig, names: Sequence[str] | None = None) -> dict[str, InstrumentPanel]:
    """A fresh live panel for each instrument of ``rig`` (or of ``names``, in rig-file order)."""
    return {name: KINDS[cfg.kind].panel(name) for name, cfg in rig.instruments.items()
            if (names is None or name in names) and cfg.kind in KINDS}


def safe_state_label(action: str) -> str:
    """What a person reads for a kind's safe-state action (``heater_off`` -> ``heater off``)."""
    return next((k.safe_state.label for k in KINDS.values() if k.safe_state and k.safe_state.action == action),
                action.replace("_", " "))


class _Vocabulary:
    """What rig files are validated against (rig/config_instruments.py): the kinds registered here and their drivers."""

    def kind_names(self) -> list[str]:
        return list(KINDS)

    def default_driver(self, kind: str) -> str:
        return KINDS[kind].default_driver

    def driver_names(self, kind: str) -> list[str]:
        return list(drivers_of(kind))

    def config_model(self, kind: str, driver: str) -> type[InstrumentConfig] | None:
        d = drivers_of(kind).get(driver)
        return d.config if d is not None else None


use_instrument_kinds(_Vocabulary())  # rig files are validated against the kinds and drivers registered here
for _module in KIND_MODULES:
    register(import_module(_module).KIND)

__all__ = ["DRIVER_MODULES", "KINDS", "KIND_MODULES", "driver_of", "drivers", "drivers_of", "kind_of", "panels",
           "register", "registered", "safe_state_label", "temperature_readers"]

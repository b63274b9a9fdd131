"""A rig file's instrument entries: what every instrument has, and the kinds they are validated against.

The instrument kinds (rig/kinds/) are plug-ins above this data model: their registry hands itself in
through :func:`use_instrument_kinds`, and each entry is validated with the model of its kind and driver.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Protocol

from pydantic import Field, SerializeAsAny, WrapValidator, field_validator, model_validator

from rig.config_types import PositiveDuration, Strict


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

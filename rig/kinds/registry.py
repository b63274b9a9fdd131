"""The instrument kinds the rig knows: one line per kind.

The order is the teardown order too: the heater goes off before the table is stopped.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from rig.kinds import imu, step_table, temperature_controller, thermometer
from rig.kinds.base import Kind

KINDS: dict[str, Kind] = {}


def register(kind: Kind) -> Kind:
    """Add ``kind`` to the rig's vocabulary (rig files, procedures, engine, simulated rig)."""
    if kind.name in KINDS:
        raise ValueError(f"instrument kind '{kind.name}' is registered already")
    KINDS[kind.name] = kind
    return kind


@contextmanager
def registered(kind: Kind) -> Iterator[Kind]:
    """``kind`` registered for the duration of a block (tests, plug-ins)."""
    register(kind)
    try:
        yield kind
    finally:
        KINDS.pop(kind.name, None)


def kind_of(name: str) -> Kind:
    """The registered kind called ``name``."""
    return KINDS[name]


register(temperature_controller.KIND)
register(step_table.KIND)
register(imu.KIND)
register(thermometer.KIND)

__all__ = ["KINDS", "kind_of", "register", "registered"]

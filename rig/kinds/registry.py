"""The instrument kinds the rig knows: each a module of this package exporting ``KIND``, listed below.

The order is the teardown order too: the heater goes off before the table is stopped.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from importlib import import_module

from rig.config import use_instrument_kinds
from rig.kinds.base import Kind

#: the modules of rig/kinds/ that define a kind, one per line (adding a kind: its module and a line here)
KIND_MODULES = (
    "temperature_controller",
    "step_table",
    "imu",
    "thermometer",
)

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


use_instrument_kinds(KINDS)  # rig files are validated against the kinds registered here
for _module in KIND_MODULES:
    register(import_module(f"rig.kinds.{_module}").KIND)

__all__ = ["KINDS", "kind_of", "register", "registered"]

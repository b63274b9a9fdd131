"""The reference thermometer: a probe at the sensor whose readings judge the chamber and go on the
certificate. Its read action, its entry's link to the reference equipment, and its panel; its drivers
are in rig/kinds/drivers/ (the METRAHIT multimeter by default)."""

from __future__ import annotations

from typing import Any, Literal

from rig.config import InstrumentConfig, RigConfig
from rig.kinds.base import (
    Action,
    ActionArgs,
    ActionDef,
    Kind,
    NoPlannedArgs,
    Planned,
    PlanStep,
    RunContext,
)
from rig.kinds.live import InstrumentPanel, fmt

READ_SECONDS = 1.0
#: the reference equipment (``references:`` of the rig file) a thermometer's entry names when it names none
DEFAULT_REFERENCE = "multimeter"


class ThermometerConfig(InstrumentConfig):
    """A thermometer of the rig file, whichever its driver."""

    kind: Literal["thermometer"] = "thermometer"
    reference: str = DEFAULT_REFERENCE  # its calibration: the entry of the rig file's ``references``


class Read(ActionArgs):
    """Read the reference thermometer once into the journal."""


def plan_read(step: PlanStep, args: Read) -> Planned:
    return Planned(NoPlannedArgs(), READ_SECONDS, "read the thermometer")


async def run_read(ctx: RunContext, a: Action, args: NoPlannedArgs) -> None:
    name = a.instrument or next(iter(ctx.rig.names_of_kind("thermometer")), "thermometer")
    r = await ctx.call(name, "read_temperature")
    ctx.journal.write("reading", instrument=name, quantity="temperature", value=r.celsius, unit="degC")


def references_of(rig: RigConfig, cfg: Any) -> list[str]:
    """The reference equipment a thermometer's reading relies on: its own calibration."""
    return [cfg.reference] if isinstance(cfg, ThermometerConfig) else [DEFAULT_REFERENCE]


def thermometer_references(rig: RigConfig) -> list[str]:
    """The calibrations of the rig's thermometers (what a step judging the chamber by them relies on)."""
    return list(dict.fromkeys(cfg.reference for cfg in rig.instruments.values() if isinstance(cfg, ThermometerConfig)))


async def _read(drv: Any) -> Any:
    return await drv.read_temperature()


class ThermometerPanel(InstrumentPanel):
    """A thermometer shows its last reading."""

    label = "thermometer"

    def line(self) -> str:
        return fmt(self.values.get("temperature"), ".3f", "degC")


KIND = Kind(
    name="thermometer",
    default_driver="metrahit",
    config=ThermometerConfig,
    actions={
        "read": ActionDef(Read, NoPlannedArgs, plan_read, run_read, references=references_of, summary="read"),
    },
    temperature=("thermometer", _read),
    panel=ThermometerPanel,
)

"""The reference thermometer (METRAHIT multimeter with a probe): settings, its read action, driver, simulator."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal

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
    serial_settings,
)

if TYPE_CHECKING:
    from drivers.clock import Clock
    from drivers.metrahit import Metrahit

READ_SECONDS = 1.0


class ThermometerConfig(InstrumentConfig):
    """A thermometer of the rig file."""

    kind: Literal["thermometer"] = "thermometer"
    codec: Literal["send_mode", "bd232"] | None = None


class Read(ActionArgs):
    """Read the reference thermometer once into the journal."""


def plan_read(step: PlanStep, args: Read) -> Planned:
    return Planned(NoPlannedArgs(), READ_SECONDS, "read the thermometer")


async def run_read(ctx: RunContext, a: Action, args: NoPlannedArgs) -> None:
    r = await ctx.call(a.instrument or "multimeter", "read_temperature")
    ctx.journal.write("reading", instrument=a.instrument, quantity="temperature", value=r.celsius, unit="degC")


def make_driver(name: str, cfg: ThermometerConfig, url: str, clock: Clock) -> Metrahit:
    from drivers.metrahit import Metrahit

    return Metrahit(name, url, serial_settings(cfg), clock, codec=cfg.codec or "send_mode", timeout=cfg.timeout)


def sim_settings(cfg: ThermometerConfig, rig: RigConfig, kw: dict[str, Any]) -> None:
    if cfg.codec:
        kw["multimeter_mode"] = cfg.codec
    if cfg.timeout:
        # the meter's send interval (set on its front panel) as the operator would choose it: a fresh
        # reading for every one the engine takes, well inside the read timeout
        kw["multimeter_interval_s"] = min(rig.recording.reading_interval, cfg.timeout / 2.5)


async def _read(drv: Any) -> Any:
    return await drv.read_temperature()


KIND = Kind(
    name="thermometer",
    driver="metrahit",
    config=ThermometerConfig,
    make_driver=make_driver,
    actions={
        "read": ActionDef(Read, NoPlannedArgs, plan_read, run_read, references=("multimeter",), summary="read"),
    },
    sim_role="multimeter",
    sim_settings=sim_settings,
    temperature=("thermometer", _read),
)

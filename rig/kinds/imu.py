"""The IMU under test: its settings, its one action and its panel; its drivers are in rig/kinds/drivers/
(the iXblue IMU50 over STDBIN)."""

from __future__ import annotations

from typing import Literal

from rig.config import InstrumentConfig, PositiveFrequency
from rig.kinds.base import (
    Action,
    ActionDef,
    Kind,
    NoArgs,
    NoPlannedArgs,
    Planned,
    PlanStep,
    RunContext,
)
from rig.kinds.errors import EngineError
from rig.kinds.live import InstrumentPanel, fmt

CHECK_SECONDS = 2.0
DEFAULT_SAMPLE_RATE = 100.0  # Hz: the IMU50's output rate when the rig file states none


class ImuConfig(InstrumentConfig):
    """An IMU of the rig file, whichever its driver."""

    kind: Literal["imu"] = "imu"
    sample_rate: PositiveFrequency | None = None

    @property
    def output_rate(self) -> float:
        """The rate the driver sets the IMU to (Hz): the rig file's, else the default."""
        return self.sample_rate or DEFAULT_SAMPLE_RATE


def plan_check(step: PlanStep, args: NoArgs) -> Planned:
    return Planned(NoPlannedArgs(), CHECK_SECONDS, "check the IMU stream")


async def run_check(ctx: RunContext, a: Action, args: NoPlannedArgs) -> None:
    deadline = ctx.clock.now() + max(5.0, ctx.rig.safety.imu_stall_timeout * 2)
    rec = ctx.recorder
    while rec is not None and rec.stats.frames == 0:
        if ctx.clock.now() > deadline:
            raise EngineError(f"{a.instrument}: no IMU frames received")
        await ctx.sleep(0.2)
    ctx.journal.write("imu_check", frames=rec.stats.frames if rec else 0)


class ImuPanel(InstrumentPanel):
    """An IMU shows its internal temperature (its frames are the recorder's, shown beside the panel)."""

    label = "IMU"

    def line(self) -> str:
        return f"internal {fmt(self.values.get('temperature'), '.2f', 'degC')}"


KIND = Kind(
    name="imu",
    default_driver="ixblue_imu50",
    config=ImuConfig,
    actions={
        "check": ActionDef(NoArgs, NoPlannedArgs, plan_check, run_check, summary="check the IMU stream is alive"),
    },
    panel=ImuPanel,
)

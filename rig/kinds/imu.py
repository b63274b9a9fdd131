"""The IMU under test (iXblue IMU50 over STDBIN): its settings, its one action, its driver and simulator."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal

from rig.config import InstrumentConfig, PositiveFrequency, RigConfig
from rig.kinds.base import (
    Action,
    ActionDef,
    Kind,
    NoArgs,
    NoPlannedArgs,
    Planned,
    PlanStep,
    RunContext,
    serial_settings,
)
from rig.kinds.errors import EngineError

if TYPE_CHECKING:
    from drivers.clock import Clock
    from drivers.imu50 import IMU50

CHECK_SECONDS = 2.0
DEFAULT_SAMPLE_RATE = 100.0  # Hz: the IMU50's output rate when the rig file states none


class ImuConfig(InstrumentConfig):
    """An IMU of the rig file."""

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


def make_driver(name: str, cfg: ImuConfig, url: str, clock: Clock) -> IMU50:
    from drivers.imu50 import IMU50  # numpy: imported when a rig is opened, not when a plan is made

    return IMU50(name, url, serial_settings(cfg), clock, sample_rate=cfg.output_rate,
                 read_timeout=cfg.timeout)


def sim_settings(cfg: ImuConfig, rig: RigConfig, kw: dict[str, Any]) -> None:
    if cfg.sample_rate:
        kw["sample_rate"] = cfg.sample_rate
    if cfg.timeout:
        # bursts well inside the read timeout (and so the stall limit), however it is set
        kw["imu_burst_s"] = min(10.0, cfg.timeout / 2.5)


KIND = Kind(
    name="imu",
    driver="ixblue_imu50",
    config=ImuConfig,
    make_driver=make_driver,
    actions={
        "check": ActionDef(NoArgs, NoPlannedArgs, plan_check, run_check, summary="check the IMU stream is alive"),
    },
    sim_role="imu",
    sim_settings=sim_settings,
)

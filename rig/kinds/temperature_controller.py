"""The chamber's temperature controller: actions, expected setpoint and chamber temperature, its safe
state (heater off, read back) and its panel; its drivers are in rig/kinds/drivers/ (Modbus RTU, the
Eurotherm map by default)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Literal

from drivers.base import InstrumentLinkLost
from rig.config import (
    InstrumentConfig,
    PlausibleTemperature,
    PositiveDuration,
    PositiveTemperatureDifference,
    StepDuration,
)
from rig.kinds.base import (
    Action,
    ActionArgs,
    ActionDef,
    InstrumentState,
    Kind,
    NoArgs,
    NoPlannedArgs,
    Planned,
    PlannedArgs,
    PlanStep,
    RunContext,
    SafeStateSpec,
    fmt_s,
)
from rig.kinds.errors import EngineError
from rig.kinds.live import InstrumentPanel, fmt
from rig.kinds.settle import COMMAND_TIMEOUT_S, MIN_READS, SETTLE_S, ReadBack, settled
from rig.kinds.thermometer import thermometer_references

if TYPE_CHECKING:
    from drivers.clock import Clock

HEATER_UNKNOWN = "heater state unknown — check the rig"
ZERO_OUTPUT_PCT = 0.05  # below one count of a x10-scaled output register
DEFAULT_TIME_CONSTANT_S = 600.0


class ControllerConfig(InstrumentConfig):
    """A temperature controller of the rig file, whichever its driver."""

    kind: Literal["temperature_controller"] = "temperature_controller"
    time_constant: PositiveDuration | None = None  # the chamber's, as the planner and the simulated world take it


# ----------------------------------------------------------------------------- arguments
class Set(ActionArgs):
    """Set the chamber setpoint and start regulating."""

    setpoint: PlausibleTemperature


class WaitStable(ActionArgs):
    """Wait until controller and thermometer are within ``tolerance`` of the setpoint for ``hold``."""

    tolerance: PositiveTemperatureDifference = 0.5
    hold: StepDuration = 300.0
    timeout: PositiveDuration = 4 * 3600.0


class PlannedSet(PlannedArgs):
    """A setpoint as planned (degC)."""

    setpoint: float


class PlannedWaitStable(PlannedArgs):
    """A soak as planned: the setpoint it waits for is known (degC, K, s)."""

    setpoint: float
    tolerance: float
    hold: float
    timeout: float


class ControllerState(InstrumentState):
    """What the controller is expected to be doing."""

    kind: Literal["temperature_controller"] = "temperature_controller"
    setpoint: float | None = None  # regulating at; None = heater off
    chamber: float  # degC the chamber is expected at (after the last soak)

    def restore_fields(self) -> dict[str, Any]:
        return {"setpoint": self.setpoint}


# ----------------------------------------------------------------------------- planning
def _state(step: PlanStep) -> ControllerState:
    assert isinstance(step.state, ControllerState)
    return step.state


def plan_set(step: PlanStep, args: Set) -> Planned | None:
    s = step.rig.safety
    if args.setpoint > s.max_chamber_temperature:
        step.error(f"setpoint {args.setpoint:g} degC is above the maximum chamber temperature "
                   f"{s.max_chamber_temperature:g} degC (safety.max_chamber_temperature)", "setpoint")
        return None
    if args.setpoint < s.min_chamber_temperature:
        step.error(f"setpoint {args.setpoint:g} degC is below the minimum chamber temperature "
                   f"{s.min_chamber_temperature:g} degC (safety.min_chamber_temperature)", "setpoint")
        return None
    _state(step).setpoint = args.setpoint
    return Planned(PlannedSet(setpoint=args.setpoint), 0.0, f"setpoint {args.setpoint:g} degC")


def plan_wait_stable(step: PlanStep, args: WaitStable) -> Planned:
    state = _state(step)
    target = state.setpoint if state.setpoint is not None else step.rig.site.ambient
    cfg = step.config
    tau = (cfg.time_constant if isinstance(cfg, ControllerConfig) else None) or DEFAULT_TIME_CONSTANT_S
    gap = abs(target - state.chamber)
    # first-order chamber: reaching the band takes tau*ln(gap/tolerance); the sensor lags about as much again
    approach = 2.0 * tau * math.log(gap / args.tolerance) if gap > args.tolerance else 0.0
    duration = min(args.timeout, approach + args.hold)
    state.chamber = target
    return Planned(PlannedWaitStable(setpoint=target, tolerance=args.tolerance, hold=args.hold, timeout=args.timeout),
                   duration, f"stable at {target:g} ± {args.tolerance:g} K for {fmt_s(args.hold)}")


def plan_off(step: PlanStep, args: NoArgs) -> Planned:
    _state(step).setpoint = None
    return Planned(NoPlannedArgs(), 0.0, "heater off")


# ----------------------------------------------------------------------------- execution
async def run_set(ctx: RunContext, a: Action, args: PlannedSet) -> None:
    inst = a.instrument or "temperature"
    await ctx.call(inst, "set_setpoint", args.setpoint)
    await ctx.call(inst, "run")


async def run_off(ctx: RunContext, a: Action, args: NoPlannedArgs) -> None:
    await ctx.call(a.instrument or "temperature", "heater_off")


async def run_wait_stable(ctx: RunContext, a: Action, args: PlannedWaitStable) -> None:
    sp, tol, hold, timeout = args.setpoint, args.tolerance, args.hold, args.timeout
    inst = a.instrument or "temperature"
    start = ctx.clock.now()
    stable_since: float | None = None
    poll = max(1.0, min(10.0, hold / 10.0))
    while True:
        await ctx.read_temperatures()
        temps = ctx.temperatures_for(inst)
        now = ctx.clock.now()
        inside = bool(temps) and all(abs(t - sp) <= tol for t in temps)
        stable_since = (stable_since or now) if inside else None
        if stable_since is not None and now - stable_since >= hold:
            ctx.journal.write("stable", setpoint=sp, tolerance=tol, after=now - start)
            return
        if now - start > timeout:
            raise EngineError(
                f"{a.source}: temperature not stable at {sp:g} ± {tol:g} K within {timeout / 3600:g} h "
                f"(last: {', '.join(f'{t:.2f}' for t in temps)} degC)"
            )
        await ctx.sleep(poll)


async def restore(ctx: RunContext, name: str, state: ControllerState) -> None:
    """Regulate again at the setpoint the plan had reached (a restarted controller may be in hold)."""
    if state.setpoint is not None:
        await ctx.call(name, "set_setpoint", state.setpoint)
        await ctx.call(name, "run")


async def resoak_needed(
    ctx: RunContext, name: str, state: ControllerState, soak: Action
) -> tuple[list[float], float] | None:
    """Whether the chamber left the soak's band while the run was down: (readings, setpoint) if so."""
    if state.setpoint is None:
        return None
    await ctx.read_temperatures()
    temps = ctx.temperatures_for(name)
    tol = soak.args.tolerance if isinstance(soak.args, PlannedWaitStable) else 0.5
    if not temps or any(abs(t - state.setpoint) > tol for t in temps):
        return temps, state.setpoint
    return None


def legacy_state(before: ControllerState | None, action: str, args: PlannedArgs) -> ControllerState | None:
    """The state after an action of a plan written before plans kept states (its arguments tell it;
    the chamber temperature before the first soak is not known then, and resume does not need it)."""
    state = before.model_copy() if before is not None else ControllerState(chamber=15.0)
    if isinstance(args, PlannedSet):
        state.setpoint = args.setpoint
    elif action == "off":
        state.setpoint = None
    elif isinstance(args, PlannedWaitStable):
        state.chamber = args.setpoint
    return state


# ----------------------------------------------------------------------------- safe state
async def safe_state(ctl: Any, clock: Clock) -> ReadBack:
    """Switch the heater off and read it back (run register stopped, output 0 %)."""
    import asyncio

    try:
        async with asyncio.timeout(COMMAND_TIMEOUT_S):
            await ctl.heater_off()
    except Exception as exc:  # noqa: BLE001 - any failure leaves the state unknown
        return ReadBack(False, failure=f"heater off failed: {exc}")

    async def read() -> ReadBack:
        running: bool | None = None
        is_running = getattr(ctl, "is_running", None)
        if is_running is not None:
            try:
                running = bool(await is_running())
            except InstrumentLinkLost:
                raise
            except Exception:  # noqa: BLE001 - a profile whose run state is write-only: the output decides
                running = None
        output = float(await ctl.read_output())
        state = "running" if running else "stopped" if running is False else "run state unreadable"
        return ReadBack(not running and abs(output) < ZERO_OUTPUT_PCT, reading=f"{state}, output {output:g} %")

    try:
        async with asyncio.timeout(SETTLE_S + MIN_READS * COMMAND_TIMEOUT_S):
            return await settled(clock, read)
    except Exception as exc:  # noqa: BLE001
        return ReadBack(False, failure=f"heater off sent, but its state could not be read back: {exc}")


async def _read(ctl: Any) -> Any:
    return await ctl.read_process_value()


# ----------------------------------------------------------------------------- panel
class ControllerPanel(InstrumentPanel):
    """A controller shows its setpoint, its own probe, its output and whether it regulates."""

    label = "controller"

    def on_reading(self, quantity: str, value: float) -> None:
        self.values["pv_c"] = value

    def on_command(self, method: str, args: list[Any]) -> None:
        if method == "set_setpoint" and args:
            self.values["setpoint_c"] = float(args[0])

    def on_safe_state(self, action: str) -> None:
        self.values.update(output_pct=0.0, running=False)

    async def poll(self, driver: Any) -> dict[str, Any]:
        return {"setpoint_c": float(await driver.read_setpoint()), "output_pct": float(await driver.read_output())}

    def line(self) -> str:
        v = self.values
        heater = {True: "running", False: "off", None: "-"}[v.get("running")]
        return (f"setpoint {fmt(v.get('setpoint_c'), '.2f', 'degC')}  PV {fmt(v.get('pv_c'), '.2f', 'degC')}"
                f"  output {fmt(v.get('output_pct'), '.1f', '%')}  heater {heater}")

    def brief(self) -> str:
        v = self.values
        return (f"SP {fmt(v.get('setpoint_c'), '.1f', 'C')} PV {fmt(v.get('pv_c'), '.2f', 'C')}"
                f" out {fmt(v.get('output_pct'), '.0f', '%')}")


# ----------------------------------------------------------------------------- the kind
KIND = Kind(
    name="temperature_controller",
    default_driver="modbus_rtu",
    config=ControllerConfig,
    actions={
        "set": ActionDef(Set, PlannedSet, plan_set, run_set, summary="set the chamber setpoint"),
        # the soak judges the chamber by the thermometers too: it relies on their calibrations
        "wait_stable": ActionDef(WaitStable, PlannedWaitStable, plan_wait_stable, run_wait_stable,
                                 lambda rig, cfg: thermometer_references(rig), "wait for a stable temperature"),
        "off": ActionDef(NoArgs, NoPlannedArgs, plan_off, run_off, summary="heater off"),
    },
    initial_state=lambda rig, cfg: ControllerState(chamber=rig.site.ambient),
    state_model=ControllerState,
    legacy_state=legacy_state,
    restore=restore,
    resoak_needed=resoak_needed,
    safe_state=SafeStateSpec(action="heater_off", label="heater off", unknown=HEATER_UNKNOWN, confirm=safe_state,
                         keep_trying=True, trips=("over_temperature",)),
    temperature=("controller", _read),
    panel=ControllerPanel,
)

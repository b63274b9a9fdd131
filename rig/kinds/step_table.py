"""The step/tilt table: actions, expected position, its safe state (stopped, read back idle) and its
panel; its drivers are in rig/kinds/drivers/ (the Lennartz CT-EW1 behind a Zaber-ASCII adaptor)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal

from rig.config import InstrumentConfig, Length, PositiveLength, PositiveSpeed, StepDuration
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
)
from rig.kinds.live import InstrumentPanel
from rig.kinds.settle import COMMAND_TIMEOUT_S, MIN_READS, SETTLE_S, ReadBack, settled

if TYPE_CHECKING:
    from drivers.clock import Clock

TABLE_UNKNOWN = "table state unknown — check the rig"
DEFAULT_SPEED = 1e-3  # m/s, when the rig file gives none


class TableConfig(InstrumentConfig):
    """A step table of the rig file, whichever its driver."""

    kind: Literal["step_table"] = "step_table"
    speed: PositiveSpeed | None = None


# ----------------------------------------------------------------------------- arguments
#: clock seconds a move is left to settle after the table reports idle (the bridge rings briefly)
MOVE_SETTLE_S = 2.0


class Step(ActionArgs):
    """One table step up or down (``alternate``: up from the home side, down otherwise)."""

    direction: Literal["up", "down", "alternate"] = "alternate"
    height: PositiveLength | None = None  # default: the rig's tilt step; 'direction' gives the sign
    settle: StepDuration = MOVE_SETTLE_S


class MoveTo(ActionArgs):
    """Move the table to an absolute height."""

    position: Length
    settle: StepDuration = MOVE_SETTLE_S


class PlannedStep(PlannedArgs):
    """A step as planned: its direction decided, its height and target known (metres)."""

    direction: Literal["up", "down"]
    height: float
    settle: float
    target: float


class PlannedMoveTo(PlannedArgs):
    """A move as planned (metres)."""

    position: float
    settle: float
    target: float


class TableState(InstrumentState):
    """Where the table is expected to be."""

    kind: Literal["step_table"] = "step_table"
    position: float = 0.0  # m
    homed: bool = False
    moved: bool = False  # a step or move was made since the start (resume homes and goes back)

    def restore_fields(self) -> dict[str, Any]:
        return {"table_target": self.position if self.moved else None}


# ----------------------------------------------------------------------------- planning
def _state(step: PlanStep) -> TableState:
    assert isinstance(step.state, TableState)
    return step.state


def _speed(step: PlanStep) -> float:
    cfg = step.config
    return (cfg.speed if isinstance(cfg, TableConfig) else None) or DEFAULT_SPEED


def _move(step: PlanStep, target: float, *at: str) -> float | None:
    """Seconds to move to ``target``, or None (reported) when it is outside the travel limits."""
    s = step.rig.safety
    if not s.table_travel_min - 1e-12 <= target <= s.table_travel_max + 1e-12:
        step.error(f"table would move to {target * 1e3:g} mm, outside the travel limits "
                   f"{s.table_travel_min * 1e3:g}..{s.table_travel_max * 1e3:g} mm (safety.table_travel_*)", *at)
        return None
    state = _state(step)
    distance = abs(target - state.position)
    state.position, state.moved = target, True
    return max(0.3, distance / _speed(step)) if distance > 0 else 0.0


def plan_home(step: PlanStep, args: NoArgs) -> Planned:
    state = _state(step)
    s = step.rig.safety
    travel = abs(state.position) if state.homed else (s.table_travel_max - s.table_travel_min) / 2
    state.position, state.homed = 0.0, True
    return Planned(NoPlannedArgs(), travel / _speed(step) + 1.0, "home the table")


def plan_step(step: PlanStep, args: Step) -> Planned | None:
    state = _state(step)
    height = args.height if args.height is not None else step.rig.geometry.tilt_step
    direction = args.direction
    if direction == "alternate":
        direction = "up" if state.position <= 1e-12 else "down"
    target = state.position + (height if direction == "up" else -height)
    move = _move(step, target)
    if move is None:
        return None
    return Planned(PlannedStep(direction=direction, height=height, settle=args.settle, target=target),
                   move + args.settle, f"{direction} {height * 1e3:g} mm -> {target * 1e3:g} mm")


def plan_move_to(step: PlanStep, args: MoveTo) -> Planned | None:
    move = _move(step, args.position, "position")
    if move is None:
        return None
    return Planned(PlannedMoveTo(position=args.position, settle=args.settle, target=args.position),
                   move + args.settle, f"move to {args.position * 1e3:g} mm")


def plan_stop(step: PlanStep, args: NoArgs) -> Planned:
    return Planned(NoPlannedArgs(), 0.0, "stop")


# ----------------------------------------------------------------------------- execution
async def run_home(ctx: RunContext, a: Action, args: NoPlannedArgs) -> None:
    await ctx.call(a.instrument or "table", "home")


async def _go(ctx: RunContext, a: Action, method: str, um: int, settle: float) -> None:
    inst = a.instrument or "table"
    await ctx.call(inst, method, um)
    await ctx.call(inst, "wait_idle", max(10.0, 3 * a.duration))
    await ctx.sleep(settle)


async def run_step(ctx: RunContext, a: Action, args: PlannedStep) -> None:
    um = int(round(args.height * 1e6)) * (1 if args.direction == "up" else -1)
    await _go(ctx, a, "move_relative", um, args.settle)


async def run_move_to(ctx: RunContext, a: Action, args: PlannedMoveTo) -> None:
    await _go(ctx, a, "move_absolute", int(round(args.position * 1e6)), args.settle)


async def run_stop(ctx: RunContext, a: Action, args: NoPlannedArgs) -> None:
    await ctx.call(a.instrument or "table", "stop")


async def restore(ctx: RunContext, name: str, state: TableState) -> None:
    """Home, then go back to where the plan had the table (the controller lost its position), and let
    it settle as after any move: a resumed run opens its windows again right after this."""
    if not (state.homed or state.moved):
        return
    await ctx.call(name, "home")
    if state.position:
        await ctx.call(name, "move_absolute", int(round(state.position * 1e6)))
        await ctx.call(name, "wait_idle", 60.0)
    await ctx.sleep(MOVE_SETTLE_S)


def legacy_state(before: TableState | None, action: str, args: PlannedArgs) -> TableState | None:
    """The state after an action of a plan written before plans kept states (its arguments tell it)."""
    state = before.model_copy() if before is not None else TableState()
    if action == "home":
        state.position, state.homed = 0.0, True
    elif isinstance(args, PlannedStep | PlannedMoveTo):
        state.position, state.moved = args.target, True
    return state


# ----------------------------------------------------------------------------- safe state
async def safe_state(table: Any, clock: Clock) -> ReadBack:
    """Stop the table and read it back idle."""
    import asyncio

    try:
        async with asyncio.timeout(COMMAND_TIMEOUT_S):
            await table.stop()
    except Exception as exc:  # noqa: BLE001
        return ReadBack(False, failure=f"table stop failed: {exc}")

    async def read() -> ReadBack:
        busy = await table.is_busy()
        return ReadBack(not busy, reading="busy (still moving)" if busy else "idle")

    try:
        async with asyncio.timeout(SETTLE_S + MIN_READS * COMMAND_TIMEOUT_S):
            return await settled(clock, read)
    except Exception as exc:  # noqa: BLE001
        return ReadBack(False, failure=f"table stop sent, but its state could not be read back: {exc}")


# ----------------------------------------------------------------------------- panel
class TablePanel(InstrumentPanel):
    """A table shows where it is and whether it moves."""

    label = "step table"

    def on_safe_state(self, action: str) -> None:
        self.values["busy"] = False

    async def poll(self, driver: Any) -> dict[str, Any]:
        return {"position_um": int(await driver.position()), "busy": bool(await driver.is_busy())}

    def _where(self, gap: str) -> str:
        um = self.values.get("position_um")
        busy = {True: "BUSY", False: "IDLE", None: "-"}[self.values.get("busy")]
        return "-" if um is None else f"{um / 1000:.3f} mm{gap}{busy}"

    def line(self) -> str:
        where = self._where("  ")
        return where if where == "-" else f"position {where}"

    def brief(self) -> str:
        return f"table {self._where(' ')}"


# ----------------------------------------------------------------------------- the kind
KIND = Kind(
    name="step_table",
    default_driver="zaber_ascii",
    config=TableConfig,
    actions={
        "home": ActionDef(NoArgs, NoPlannedArgs, plan_home, run_home, ("table_gauge",), "home the table"),
        "step": ActionDef(Step, PlannedStep, plan_step, run_step, ("table_gauge",), "one table step"),
        "move_to": ActionDef(MoveTo, PlannedMoveTo, plan_move_to, run_move_to, ("table_gauge",), "move to"),
        "stop": ActionDef(NoArgs, NoPlannedArgs, plan_stop, run_stop, summary="stop the table"),
    },
    initial_state=lambda rig, cfg: TableState(),
    state_model=TableState,
    legacy_state=legacy_state,
    restore=restore,
    safe_state=SafeStateSpec(action="stop", label="table stopped", unknown=TABLE_UNKNOWN, confirm=safe_state),
    panel=TablePanel,
)

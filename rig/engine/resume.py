"""Resuming a run in the same engine: the rig brought back to the state the plan had reached.

Each instrument goes back to the state its kind's planner recorded in the plan after the last
action done with it (nothing is worked out again here), a simulated rig's sensor is mounted as the
last prompt before the restart declared it, then a step marked ``resume: resoak`` is repeated if
its instrument says the run's absence left it out of its band. Only then are the segments the crash
interrupted opened again, so no movement of the restore lies inside a window the analysis reads.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from typing import TYPE_CHECKING, Any

from rig.kinds.base import InstrumentState
from rig.kinds.registry import KINDS
from rig.procedure.plan import PromptArgs

if TYPE_CHECKING:
    from drivers.clock import Clock
    from rig.engine.engine_state import EngineState
    from rig.engine.instruments import RigConnection
    from rig.engine.journal import Journal
    from rig.kinds.ports import RunContext
    from rig.procedure.plan import Action, Plan


class Restorer:
    """Brings the rig back, on resume, to the state the plan had reached after action ``start_after``.

    ``ctx`` is what the kinds' restore steps use of the engine, ``execute`` runs a plan action (a
    soak done again); ``reopen`` and ``lead_in`` are the segments opened again and the quiet time
    recorded inside them (:mod:`rig.engine.resume_point`).
    """

    def __init__(self, state: EngineState, *, plan: Plan, conn: RigConnection, journal: Journal, clock: Clock,
                 ctx: RunContext, execute: Callable[[Action], Awaitable[None]], start_after: int,
                 reopen: list[str], lead_in: float) -> None:
        self.state, self.plan, self.conn, self.journal, self.clock = state, plan, conn, journal, clock
        self.ctx, self.execute = ctx, execute
        self.start_after, self.reopen, self.lead_in = start_after, reopen, lead_in

    async def restore_state(self) -> None:
        """Bring the rig back to the state the plan had reached, with the steps' resume rules.

        Each instrument goes back to the state the planner recorded after the last step done
        with it; nothing is worked out again here.
        """
        done = [x for x in self.plan.actions if x.index <= self.start_after]
        states = expected_states(done)
        fields: dict[str, Any] = {"table_target": None, "setpoint": None}
        for state in states.values():
            fields.update(state.restore_fields())
        mount = next((x.args.mount for x in reversed(done) if isinstance(x.args, PromptArgs) and x.args.mount), None)
        self.journal.write("restore", table_target=fields["table_target"], setpoint=fields["setpoint"],
                           mount=mount.model_dump() if mount is not None else None)
        for name, state in states.items():
            kind = KINDS.get(self.conn.kinds.get(name, ""))
            if kind is not None and kind.restore is not None and name in self.conn.drivers:
                await kind.restore(self.ctx, name, state)
        if mount is not None:
            # the sensor is where the operator last set it: a simulated rig starts with its own default
            self.conn.declare_setup(mount.model_dump())
        soak = next((x for x in reversed(done) if x.resume == "resoak"), None)
        if soak is None or soak.instrument not in states:
            return
        kind = KINDS.get(self.conn.kinds.get(soak.instrument, ""))
        if kind is None or kind.resoak_needed is None:
            return
        off_band = await kind.resoak_needed(self.ctx, soak.instrument, states[soak.instrument], soak)
        if off_band is not None:
            temps, setpoint = off_band
            self.journal.write("resoak", index=soak.index, temperatures=temps, setpoint=setpoint)
            self.state.current = soak
            self.state.action_started = self.clock.now()
            await self.execute(soak)

    async def reenter(self) -> None:
        """Open again the segments the crash interrupted, and record at rest inside them what the plan
        records before the step that comes next (its flat before the movement)."""
        for label in self.reopen:
            self.journal.write("segment_start", label=label, reopened=True)
        if self.lead_in > 0:
            await self.ctx.sleep(self.lead_in)


def expected_states(done: list[Action]) -> dict[str, InstrumentState]:
    """Each instrument's expected state after the actions ``done``, as the planner recorded it."""
    states: dict[str, InstrumentState] = {}
    for a in done:
        if a.instrument is not None and a.state is not None:
            states[a.instrument] = a.state
    return states

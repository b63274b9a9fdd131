"""The one path to a safe state: the teardown of every run and every interlock trip go through
:meth:`SafeStates.bring`, which sends an instrument's safe command, reads the state back and journals
what it read (``safe_state`` with ``confirmed`` true or false, never left open).

Each kind's ``safe_state()`` (rig/kinds/) sends its safe command and reads the state back with
:func:`rig.kinds.settle.settled`, and returns a :class:`~rig.kinds.settle.ReadBack`. A read-back that
fails is an unconfirmed safe state with its reason. Whatever is not confirmed makes the run 'unsafe'
(:meth:`SafeStates.declare`); a safe state that must not be given up on (the heater) is retried,
with a growing pause, until the run closes its links (:data:`UNSAFE_GRACE_S` after the procedure
ended, or sooner if confirmed). The latest read-back of an instrument decides how it was left.
"""

from __future__ import annotations

import asyncio
from typing import TYPE_CHECKING, Any

from rig.kinds.registry import KINDS
from rig.kinds.settle import COMMAND_TIMEOUT_S, MIN_READS, POLL_S, SETTLE_S, ReadBack, settled

if TYPE_CHECKING:  # the journal (and its events) only when a run writes
    from drivers.clock import Clock
    from rig.engine.engine_state import EngineState
    from rig.engine.instruments import RigConnection
    from rig.engine.journal import Journal
    from rig.kinds.base import SafeStateSpec

RETRY_PAUSES_S = (1.0, 2.0, 5.0, 10.0, 30.0)  # clock seconds between heater-off retries, then every 30 s
UNSAFE_GRACE_S = 60.0  # clock seconds of retries a run gives an unconfirmed heater before closing its links
STOP_RETRY_S = 5.0  # loop seconds a retry may take to stop before the instrument is tried afresh


class SafeStates:
    """Brings the rig's instruments to their safe states and keeps the account in the run's state."""

    def __init__(self, state: EngineState, conn: RigConnection, clock: Clock, journal: Journal) -> None:
        self.state, self.conn, self.clock, self.journal = state, conn, clock, journal

    async def bring_all(self, *, trip: str | None = None) -> None:
        """Every instrument whose kind has a safe state, in the registry's order (heaters first); for an
        interlock ``trip``, only those of the kinds that go safe on it (``SafeStateSpec.trips``)."""
        for kind in KINDS.values():
            safe = kind.safe_state
            if safe is None or (trip is not None and trip not in safe.trips):
                continue
            instances = self.conn.instances(kind.name)
            for name, drv in instances:
                await self.bring(name, drv, safe, several=len(instances) > 1, trip=trip)

    async def bring(self, name: str, drv: Any, safe: SafeStateSpec, *, several: bool = False,
                    trip: str | None = None) -> ReadBack:
        """Instrument ``name`` to its safe state, read back and journalled; what it read.

        ``several``: its kind has more instruments on the rig (the message names it). ``trip``: the
        interlock that asked, if one did.
        """
        await self._stop_retry(name)
        back = await _read_back(safe, drv, self.clock)
        extra: dict[str, Any] = {"reason": trip} if trip is not None else {}
        self._record(name, safe, back, extra)
        if back.confirmed:
            return back
        which = f"{name}: " if several else ""
        self.state.unsafe[name] = f"{safe.unknown} ({which}{back.problem})"
        if safe.keep_trying:
            self.state.retries[name] = asyncio.create_task(self._keep_trying(name, drv, safe),
                                                           name=f"interlock-{name}-{safe.action}")
        return back

    def _record(self, name: str, safe: SafeStateSpec, back: ReadBack, extra: dict[str, Any]) -> None:
        # the journal line first: a heater that is off must be on record even if the accounting fails
        fields: dict[str, Any] = {"instrument": name, "action": safe.action, "confirmed": back.confirmed, **extra}
        if back.reading is not None:
            fields["read_back"] = back.reading
        if not back.confirmed:
            fields["problem"] = back.problem
        self.journal.write("safe_state", **fields)
        if back.confirmed:
            self.state.unsafe.pop(name, None)
            self.state.confirmed[name] = safe.action
        else:
            self.state.confirmed.pop(name, None)
            self.journal.write("error", message=f"{safe.unknown}: {back.problem}")

    async def _keep_trying(self, name: str, drv: Any, safe: SafeStateSpec) -> None:
        """Retry an unconfirmed safe state until it is confirmed (or this task is cancelled)."""
        attempt = 0
        while True:
            await self.clock.sleep(RETRY_PAUSES_S[min(attempt, len(RETRY_PAUSES_S) - 1)])
            attempt += 1
            back = await _read_back(safe, drv, self.clock)
            if back.confirmed:
                self._record(name, safe, back, {"retry": attempt})
                self.state.retries.pop(name, None)
                return
            self.journal.write("error", message=f"{safe.unknown}: {safe.action.replace('_', ' ')} retry {attempt}: "
                                                f"{back.problem}")

    async def _stop_retry(self, name: str) -> None:
        # one exchange with an instrument at a time: a retry still running is stopped before a new try
        task = self.state.retries.pop(name, None)
        if task is not None and not task.done():
            task.cancel()
            await asyncio.wait([task], timeout=STOP_RETRY_S)

    def declare(self) -> None:
        """The run's status from how its rig was left: 'unsafe' while a safe state is not confirmed (the
        error says which, and how the procedure itself ended), else the procedure's own."""
        s = self.state
        if s.status != "unsafe":
            s.ended_as = (s.status, s.error)
        status, error = s.ended_as
        if not s.unsafe:
            s.status, s.error = status, error
            return
        s.status = "unsafe"
        s.error = "; ".join(s.unsafe.values()) + f" [the procedure itself ended {status}{': ' + error if error else ''}]"

    async def finish_retrying(self, grace: float) -> str:
        """Give unconfirmed safe states up to ``grace`` more clock seconds of retries, then stop them;
        the run's status after (its procedure's own again when every one was confirmed)."""
        s = self.state
        tasks, s.retries = dict(s.retries), {}
        if not tasks:
            return s.status
        deadline = self.clock.now() + grace
        while not all(t.done() for t in tasks.values()) and self.clock.now() < deadline:
            await self.clock.sleep(min(1.0, deadline - self.clock.now()))
        pending = [t for t in tasks.values() if not t.done()]
        for t in pending:
            t.cancel()
        if pending:
            await asyncio.wait(pending, timeout=STOP_RETRY_S)
        self.declare()
        return s.status

    @property
    def summary(self) -> str:
        """How the rig was left, for the operator: what was confirmed by read-back, and what was not."""
        done = [f"{name}: {action.replace('_', ' ')}" for name, action in self.state.confirmed.items()]
        text = "safe state confirmed by read-back (" + ", ".join(done) + ")" if done else ""
        if self.state.unsafe:
            text += ("; " if text else "") + "NOT confirmed: " + "; ".join(self.state.unsafe.values())
        return text


async def _read_back(safe: SafeStateSpec, drv: Any, clock: Clock) -> ReadBack:
    """The kind's safe command and read-back; an exception it lets through is a read-back that failed."""
    try:
        back = await safe.confirm(drv, clock)
    except Exception as exc:  # noqa: BLE001 - a failure leaves the state unknown, never assumed safe
        return ReadBack(False, failure=f"{safe.action.replace('_', ' ')} failed: {exc}")
    if not isinstance(back, ReadBack):
        return ReadBack(False, failure=f"{safe.action.replace('_', ' ')}: no read-back (the kind returned {back!r})")
    return back


__all__ = ["COMMAND_TIMEOUT_S", "MIN_READS", "POLL_S", "RETRY_PAUSES_S", "SETTLE_S", "UNSAFE_GRACE_S", "ReadBack",
           "SafeStates", "settled"]

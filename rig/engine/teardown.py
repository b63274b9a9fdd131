"""The end of every run, however it ended: watchers stopped, every instrument of every kind brought to
its safe state and read back (:mod:`rig.engine.safe_state`, the path the interlock trips take too),
the recorder closed last (the samples taken meanwhile are kept), and what could not be confirmed
declared (the run is then 'unsafe', and a heater is retried)."""

from __future__ import annotations

import asyncio
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rig.engine.engine_state import EngineState
    from rig.engine.journal import Journal
    from rig.engine.recorder import Recorder
    from rig.engine.safe_state import SafeStates

#: loop seconds a background task may take to stop once cancelled
STOP_TIMEOUT_S = 5.0


class Teardown:
    """Closes a run: holds its state, journal, recorder and the safe states."""

    def __init__(self, state: EngineState, journal: Journal, recorder: Recorder | None, safe: SafeStates) -> None:
        self.state, self.journal, self.recorder, self.safe = state, journal, recorder, safe

    async def run(self) -> None:
        """Bring the rig to its safe state and close the run's recording; the status says how it was left."""
        # watchers first, so nothing reacts to the rig being switched off; then the safe state, before
        # anything is written (a full disk must not keep the heater on); the recorder last, so the
        # samples taken while the rig goes safe are kept too
        tasks = self.state.tasks
        watchers = [t for t in tasks if t.get_name() != "recorder"]
        problems = await stop_tasks(watchers)
        await self.safe.bring_all()
        problems += await stop_tasks([t for t in tasks if t not in watchers])
        for message in problems:
            self.journal.write("error", message=message)
        if self.recorder is not None:
            try:
                await self.recorder.close()
            except Exception as exc:  # noqa: BLE001 - the journal must still be closed
                self.journal.write("error", message=f"recorder: {exc}")
            stats = self.recorder.stats
            self.journal.write("recording", frames=stats.frames, written=stats.written, dropped=stats.dropped,
                               corrupted=stats.corrupted, gaps=stats.gaps)
        self.safe.declare()


async def stop_tasks(tasks: list[asyncio.Task[None]], timeout: float = STOP_TIMEOUT_S) -> list[str]:
    """Cancel ``tasks`` and wait for them, but never forever: a driver that swallows the cancel
    (inside a library retry loop) must not keep the run from closing its files. Returns what went
    wrong, for the journal (written by the caller once the rig is safe)."""
    for t in tasks:
        t.cancel()
    if not tasks:
        return []
    _, pending = await asyncio.wait(tasks, timeout=timeout)
    problems = [f"{t.get_name()}: {t.exception()}" for t in tasks
                if t.done() and not t.cancelled() and t.exception() is not None]
    if pending:
        problems.append("did not stop in time: " + ", ".join(t.get_name() for t in pending))
    return problems

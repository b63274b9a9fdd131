"""The end of every run, however it ended: watchers stopped, every instrument of every kind brought to
its safe state and read back, the recorder closed last (the samples taken meanwhile are kept), and
what could not be confirmed declared (the run is then 'unsafe', and a heater is retried)."""

from __future__ import annotations

import asyncio
from typing import TYPE_CHECKING

from rig.engine import safe_state
from rig.kinds.registry import KINDS

if TYPE_CHECKING:
    from drivers.clock import Clock
    from rig.engine.instruments import RigConnection
    from rig.engine.journal import Journal
    from rig.engine.recorder import Recorder


class Teardown:
    """The engine's teardown (a part of :class:`rig.engine.engine.Engine`)."""

    clock: Clock
    conn: RigConnection
    journal: Journal
    recorder: Recorder | None
    status: str
    error: str
    _tasks: list[asyncio.Task[None]]
    _unsafe: dict[str, str]
    _retries: dict[str, asyncio.Task[None]]
    _ended_as: tuple[str, str]
    _confirmed: list[tuple[str, str]]

    async def _teardown(self) -> None:
        # watchers first, so nothing reacts to the rig being switched off; then the safe state, before
        # anything is written (a full disk must not keep the heater on); the recorder last, so the
        # samples taken while the rig goes safe are kept too
        watchers = [t for t in self._tasks if t.get_name() != "recorder"]
        problems = await self._stop_tasks(watchers)
        await self._safe_state()
        problems += await self._stop_tasks([t for t in self._tasks if t not in watchers])
        for message in problems:
            self.journal.write("error", message=message)
        if self.recorder is not None:
            try:
                await self.recorder.close()
            except Exception as exc:  # noqa: BLE001 - the journal must still be closed
                self.journal.write("error", message=f"recorder: {exc}")
            self.journal.write("recording", frames=self.recorder.stats.frames, written=self.recorder.stats.written,
                               dropped=self.recorder.stats.dropped, corrupted=self.recorder.stats.corrupted,
                               gaps=self.recorder.stats.gaps)
        self._declare_unsafe()

    async def _stop_tasks(self, tasks: list[asyncio.Task[None]], timeout: float = 5.0) -> list[str]:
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

    @property
    def safe_summary(self) -> str:
        """How the rig was left, for the operator: what was confirmed by read-back, and what was not."""
        done = [f"{name}: {action.replace('_', ' ')}" for name, action in self._confirmed]
        text = "safe state confirmed by read-back (" + ", ".join(done) + ")" if done else ""
        if self._unsafe:
            text += ("; " if text else "") + "NOT confirmed: " + "; ".join(self._unsafe.values())
        return text

    async def _safe_state(self) -> None:
        # every instrument of every kind that has a safe state, in the registry's order (heaters
        # first); each is read back, and what cannot be confirmed makes the run 'unsafe'
        for kind in KINDS.values():
            safe = kind.safe_state
            if safe is None:
                continue
            instances = self.conn.instances(kind.name)
            for name, drv in instances:
                problem = await safe.confirm(drv, self.clock)
                if problem is None:
                    self._confirmed.append((name, safe.action))
                    self.journal.write("safe_state", instrument=name, action=safe.action, confirmed=True)
                    continue
                self.journal.write("error", message=f"{safe.unknown}: {problem}")
                which = f"{name}: " if len(instances) > 1 else ""
                self._unsafe[name] = f"{safe.unknown} ({which}{problem})"
                if safe.keep_trying:
                    self._retries[name] = asyncio.create_task(
                        safe_state.keep_safe(safe.confirm, drv, self.clock, self.journal, instrument=name,
                                             action=safe.action, unknown=safe.unknown),
                        name=f"interlock-{name}-{safe.action}")

    def _declare_unsafe(self) -> None:
        if not self._unsafe:
            return
        if self.status != "unsafe":
            self._ended_as = (self.status, getattr(self, "error", "") or "")
        status, error = self._ended_as
        self.status = "unsafe"
        self.error = "; ".join(self._unsafe.values()) + f" [the procedure itself ended {status}{': ' + error if error else ''}]"

    async def finish_retrying(self, grace: float) -> str:
        """Give unconfirmed safe states (heaters off) up to ``grace`` more clock seconds of retries, then
        stop them.

        Called as the run closes, while the links are still open. Retries that get every one
        confirmed give the run back the status its procedure ended with; returns the status.
        """
        tasks, self._retries = self._retries, {}
        if not tasks:
            return self.status
        deadline = self.clock.now() + grace
        while not all(t.done() for t in tasks.values()) and self.clock.now() < deadline:
            await self.clock.sleep(min(1.0, deadline - self.clock.now()))
        confirmed = [n for n, t in tasks.items() if t.done() and not t.cancelled() and t.exception() is None]
        for name in confirmed:
            self._unsafe.pop(name, None)
        if confirmed:
            self.status, self.error = self._ended_as
            self._declare_unsafe()  # another instrument may still be unknown
        pending = [t for t in tasks.values() if not t.done()]
        for t in pending:
            t.cancel()
        if pending:
            await asyncio.wait(pending, timeout=5.0)
        return self.status

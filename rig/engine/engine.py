"""The engine's control loop: executes a Plan on the rig, action by action, journalling everything.

The engine is one state and its collaborators. The run's mutable state is one object
(:class:`~rig.engine.engine_state.EngineState`); the collaborators each hold it and the ports they
need: the run control (pause, continue, abort: :mod:`rig.engine.run_control`), the watchers (the
recorder, the readings and the interlocks, for the whole plan: :mod:`rig.engine.watchers`), the safe
states (the one path to a safe state, read back: :mod:`rig.engine.safe_state`), the teardown
(:mod:`rig.engine.teardown`) and, on resume, the restorer (:mod:`rig.engine.resume`). What each
instrument action does is in its kind's module (rig/kinds/), which sees the engine as a
:class:`~rig.kinds.ports.RunContext`.

Actions only wait through ``sleep``/``_checkpoint``, so a pause, an abort or an interlock takes
effect within a second of clock time. Whatever ends the run (completion, abort, Ctrl-C, an error),
``run`` brings the rig to a safe state: every heater off, every table stopped, each read back,
buffered samples written, journal closed.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from drivers.base import InstrumentError
from drivers.clock import Clock
from drivers.virtual_time import VirtualTimeLoop, offload
from rig.config import RigConfig, SensorSpec
from rig.engine.engine_state import EngineState
from rig.engine.errors import EngineError, RunAborted
from rig.engine.instruments import RigConnection
from rig.engine.journal import Journal
from rig.engine.operator import Operator
from rig.engine.recorder import Recorder, station_code
from rig.engine.resume import Restorer
from rig.engine.run_control import RunControl
from rig.engine.run_progress import Progress
from rig.engine.safe_state import SafeStates
from rig.engine.storage import Storage, StorageFailure
from rig.engine.teardown import Teardown
from rig.engine.watchers import Watchers
from rig.kinds.registry import KINDS
from rig.procedure.plan import Action, AnalyzeArgs, Plan, PromptArgs, RecordArgs, SegmentArgs, WaitArgs

__all__ = ["AnalysisRunner", "Engine", "EngineError", "Progress", "RunAborted"]


AnalysisRunner = Callable[[Action, Path], dict[str, Any]]


class Engine:
    """Runs one plan; construct, then ``await run()``.

    ``state`` is the run's state; ``control``, ``watchers``, ``safe``, ``teardown`` and ``restorer``
    its collaborators. The attributes the callers read (``status``, ``error``, ``aborted_by``,
    ``completed_index``, ``paused``, ``safe_summary``) are views of the state.
    """

    #: clock seconds between progress reports while a step waits; on uncapped virtual time a
    #: report a simulated second would be hundreds a real second, and cost a wake-up each
    PROGRESS_INTERVAL = 1.0
    PROGRESS_INTERVAL_UNCAPPED = 10.0

    def __init__(
        self,
        *,
        plan: Plan,
        rig: RigConfig,
        conn: RigConnection,
        clock: Clock,
        run_dir: Path,
        journal: Journal,
        operator: Operator,
        sensor: SensorSpec | None = None,
        analysis: AnalysisRunner | None = None,
        start_after: int = 0,
        unattended: bool = False,
        storage: Storage | None = None,
        reopen: Sequence[str] = (),
        lead_in: float = 0.0,
    ) -> None:
        self.plan, self.rig, self.conn, self.clock = plan, rig, conn, clock
        self.run_dir, self.journal, self.operator, self.sensor = run_dir, journal, operator, sensor
        self.analysis = analysis
        self.recorder: Recorder | None = None
        if conn.imu is not None:
            self.recorder = Recorder(
                run_dir / "data", clock,
                station=station_code(sensor.serial if sensor else "IMU"),
                network=rig.recording.network, location=rig.recording.location,
                sample_rate=getattr(conn.imu, "sample_rate", 100.0), chunk_s=rig.recording.chunk,
                fsync=rig.recording.fsync, storage=storage, tail_s=rig.recording.tail,
            )
        self.state = EngineState.begin(clock.now(), reading_interval=rig.recording.reading_interval,
                                       start_after=start_after)
        self.control = RunControl(self.state, journal)
        self.safe = SafeStates(self.state, conn, clock, journal)
        self.watchers = Watchers(self.state, rig=rig, run_dir=run_dir, clock=clock, conn=conn, journal=journal,
                                 recorder=self.recorder, control=self.control, safe=self.safe, unattended=unattended)
        self.teardown = Teardown(self.state, journal, self.recorder, self.safe)
        # a resumed run: the segments it opens again once the rig is restored, and the quiet time it
        # records inside them before it goes on (rig.engine.resume_point)
        self.restorer = Restorer(self.state, plan=plan, conn=conn, journal=journal, clock=clock, ctx=self,
                                 execute=self._execute, start_after=start_after, reopen=list(reopen),
                                 lead_in=lead_in)
        self.start_after = start_after
        loop = asyncio.get_running_loop()
        uncapped = isinstance(loop, VirtualTimeLoop) and loop.speed is None
        self._progress_interval = self.PROGRESS_INTERVAL_UNCAPPED if uncapped else self.PROGRESS_INTERVAL
        # machine seconds left after each step, summed once: a report must cost O(1) on a 100 000-step plan
        self._left_after: dict[int, float] = {}  # action index -> machine seconds after it
        left = 0.0
        for a in reversed(plan.actions):
            self._left_after[a.index] = left
            left += a.duration
        self._planned = left
        if storage is not None:
            storage.on_failure(self.control.storage_failed)

    # ------------------------------------------------------------------ the state, as callers read it
    @property
    def status(self) -> str:
        """running, then completed, aborted, failed or unsafe (safe state unconfirmed)."""
        return self.state.status

    @property
    def error(self) -> str:
        """Why the run did not complete ('' while running or when it completed)."""
        return self.state.error

    @property
    def aborted_by(self) -> str | None:
        """Who ended the run early: 'operator', 'interlock' or 'storage'; None otherwise."""
        return self.state.aborted_by

    @property
    def completed_index(self) -> int:
        """The last action done."""
        return self.state.completed_index

    @property
    def lost(self) -> dict[str, str]:
        """The instruments lost (name -> why) until they answer again."""
        return self.state.lost

    def lost_instruments(self) -> set[str]:
        """The instruments counted as lost now (each until it answers again)."""
        return set(self.state.lost)

    @property
    def safe_summary(self) -> str:
        """How the rig was left, for the operator: what was confirmed by read-back, and what was not."""
        return self.safe.summary

    async def finish_retrying(self, grace: float) -> str:
        """Give unconfirmed safe states (heaters off) up to ``grace`` more clock seconds of retries, then
        stop them; returns the status (the procedure's own again when every one was confirmed).

        Called as the run closes, while the links are still open."""
        return await self.safe.finish_retrying(grace)

    # ------------------------------------------------------------------ control
    def request_pause(self, reason: str = "operator") -> None:
        """Hold the procedure at the next checkpoint (the recorder keeps recording)."""
        self.control.request_pause(reason)

    def request_resume(self) -> None:
        """Continue after a pause."""
        self.control.request_resume()

    def request_abort(self, reason: str = "operator", *, by: str = "operator") -> None:
        """Stop the run at the next checkpoint and bring the rig to a safe state (``by``: who asked)."""
        self.control.request_abort(reason, by=by)

    @property
    def paused(self) -> bool:
        """True while held."""
        return self.state.paused

    async def _checkpoint(self) -> None:
        self.control.raise_if_ending()
        s = self.state
        if not s.running.is_set():
            self._report("paused")
            t0 = self.clock.now()
            await s.running.wait()
            s.operator_s += self.clock.now() - t0
            self.control.raise_if_ending()

    async def sleep(self, seconds: float) -> None:
        """Wait ``seconds`` of clock time; a pause or an abort takes effect at once."""
        # Wakes at once for a pause or an abort (they set ``control``), else at each progress
        # interval to report: no polling.
        end = self.clock.now() + seconds
        control = self.state.control
        while True:
            await self._checkpoint()
            left = end - self.clock.now()
            if left <= 0:
                return
            control.clear()
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(min(self._progress_interval, left)):
                    await control.wait()
            self._report("running")

    def _report(self, status: str, note: str = "") -> None:
        # progress goes to the journal's observers (rig.engine.observer); none listening, none built
        s = self.state
        if not self.journal.observed or s.current is None:
            return
        now = self.clock.now()
        in_action = now - s.action_started
        eta = max(0.0, s.current.duration - in_action) + self._left_after[s.current.index]
        self.journal.progress(Progress(s.current.index, self.plan.last_index, s.current, now - s.started, eta,
                                       status, note, self._planned, s.operator_s))

    # ------------------------------------------------------------------ the watchers, for the kinds
    async def read_temperatures(self) -> None:
        """Read every instrument whose kind reads a temperature (controllers, thermometers), once."""
        await self.watchers.read_temperatures()

    def temperatures_for(self, instrument: str) -> list[float]:
        """The latest readings that judge ``instrument``'s chamber: its own and every thermometer's."""
        return self.watchers.temperatures_for(instrument)

    # ------------------------------------------------------------------ the run
    async def run(self) -> str:
        """Execute the plan; returns 'completed', 'aborted', 'failed', or 'unsafe' (safe state unconfirmed)."""
        s = self.state
        self.watchers.start()
        try:
            if self.start_after:
                await self.restorer.restore_state()
            await self.restorer.reenter()
            for action in self.plan.actions:
                if action.index <= self.start_after:
                    continue
                await self._checkpoint()
                s.current = action
                s.action_started = self.clock.now()
                self.journal.write("action_start", index=action.index, kind=action.kind, source=action.source,
                                   description=action.description)
                self._report("running")
                await self._execute(action)
                self.journal.write("action_end", index=action.index, kind=action.kind)
                s.completed_index = action.index
            if self.recorder is not None:
                await self._data_until(self.clock.now())  # frames of the last seconds may still be on their way
            # an abort requested during the last step (an interlock trip while it analysed) still ends the run
            await self._checkpoint()
            s.status = "completed"
        except (RunAborted, asyncio.CancelledError) as exc:
            s.status = "aborted"
            reason = str(exc) if isinstance(exc, RunAborted) else "interrupted (Ctrl-C)"
            if s.aborted_by is None:
                s.aborted_by = "operator"
            s.error = reason
            self.journal.write("abort", reason=reason, by=s.aborted_by,
                               index=s.current.index if s.current else None)
        except Exception as exc:  # noqa: BLE001 - any failure ends the run safely and is journalled
            s.status = "failed"
            self.journal.write("error", message=str(exc), index=s.current.index if s.current else None,
                               source=s.current.source if s.current else None)
            s.error = str(exc)
        finally:
            await asyncio.shield(self.teardown.run())
        return s.status

    # ------------------------------------------------------------------ actions
    async def call(self, instrument: str, method: str, *args: Any) -> Any:
        """Call ``method`` of an instrument's driver, journalled with its reply or error."""
        drv = self.conn.drivers.get(instrument)
        if drv is None:
            raise EngineError(f"instrument '{instrument}' is not connected")
        try:
            reply = await getattr(drv, method)(*args)
        except InstrumentError as exc:
            self.journal.write("command", instrument=instrument, method=method, args=list(args), error=str(exc))
            raise
        self.journal.write("command", instrument=instrument, method=method, args=list(args),
                           reply=reply if isinstance(reply, int | float | str | bool | type(None)) else str(reply))
        return reply

    async def _execute(self, a: Action) -> None:
        kind = a.kind
        if kind == "wait":
            assert isinstance(a.args, WaitArgs)
            await self.sleep(a.args.duration)
        elif kind == "record":
            await self._record(a)
        elif kind == "segment_start":
            assert isinstance(a.args, SegmentArgs)
            self.journal.write("segment_start", label=a.args.label)
        elif kind == "segment_end":
            assert isinstance(a.args, SegmentArgs)
            self.journal.write("segment_end", label=a.args.label)
        elif kind == "prompt":
            await self._prompt(a)
        elif kind == "analyze":
            await self._analyze(a)
        elif a.instrument is not None:
            spec = KINDS[self.conn.kinds[a.instrument]].actions[kind.split(".", 1)[1]]
            await spec.run(self, a, a.args)
        else:  # pragma: no cover - the resolver emits no other kinds
            raise EngineError(f"unknown action kind {kind}")

    async def _record(self, a: Action) -> None:
        # A labelled record is its segment: the window is stamped from the record's own start and
        # planned length, so segment edges carry no event-loop latency (which a fast simulated
        # clock multiplies); samples keep flowing to the archive throughout, pauses included.
        assert isinstance(a.args, RecordArgs)
        label, duration = a.args.label, a.args.duration
        t0 = self.clock.now()
        if label:
            self.journal.write("segment_start", label=label, ts=t0)
        await self.sleep(duration)
        if label:
            self.journal.write("segment_end", label=label, ts=t0 + duration)

    async def _prompt(self, a: Action) -> None:
        assert isinstance(a.args, PromptArgs)
        message, choices = a.args.message, list(a.args.choices)
        self.journal.write("prompt", message=message, choices=choices)
        answer = await self._ask(message, choices)
        self.journal.write("answer", message=message, answer=answer)
        if answer == "abort":
            raise RunAborted("operator answered 'abort'")
        mount = a.args.mount.model_dump() if a.args.mount is not None else None
        if mount:
            # the set-up the operator confirmed: a simulated rig puts its sensor there, a real one
            # only has it on record
            simulated = self.conn.declare_setup(mount)
            self.journal.write("setup", simulated=simulated, **mount)

    async def _ask(self, message: str, choices: list[str]) -> str:
        # an abort (interlock, SIGTERM) must not wait for the operator to come back to the keyboard
        ask = asyncio.ensure_future(self.operator.ask(message, choices))
        aborted = asyncio.ensure_future(self.state.aborted.wait())
        t0 = self.clock.now()
        try:
            await asyncio.wait([ask, aborted], return_when=asyncio.FIRST_COMPLETED)
        finally:
            aborted.cancel()
            if not ask.done():
                ask.cancel()
            self.state.operator_s += self.clock.now() - t0
        if not ask.done() or ask.cancelled():
            await self._checkpoint()
        return ask.result()

    async def _analyze(self, a: Action) -> None:
        assert isinstance(a.args, AnalyzeArgs)
        if self.recorder is not None:
            await self._data_until(self.clock.now())
            with contextlib.suppress(StorageFailure):  # the run is ending (the storage told the engine)
                await self.recorder.flush()
            await self._checkpoint()
        if self.analysis is None:
            self.journal.write("analysis", method=a.args.method, status="skipped", reason="no analysis runner")
            return
        try:
            summary = await offload(self.analysis, a, self.run_dir)
        except Exception as exc:  # noqa: BLE001 - an analysis failure must not stop data taking
            self.journal.write("analysis", method=a.args.method, status="failed", message=str(exc))
            return
        self.journal.write("analysis", method=a.args.method, status="ok", result=summary)

    async def _data_until(self, t: float) -> None:
        # Frames sampled before the segment ended can still be on their way (the link delivers them
        # in bursts); analysing without them would give a result that re-analysing the run does not
        # repeat. Wait until the IMU's data reach t, at most a stall timeout.
        assert self.recorder is not None
        deadline = self.clock.now() + self.rig.safety.imu_stall_timeout
        while self.conn.imu is not None and self.clock.now() < deadline:
            latest = self.recorder.latest_time()
            if latest is not None and latest >= t:
                return
            await self.clock.sleep(0.1)

"""The engine's control loop: executes a Plan on the rig, action by action, journalling everything.

Background tasks (rig/engine/watchers.py) run for the whole plan: the recorder, the readings and
the interlocks. Actions only wait through ``sleep``/``_checkpoint``, so a pause, an abort or an
interlock takes effect within a second of clock time. Whatever ends the run (completion, abort,
Ctrl-C, an error), ``run`` brings the rig to a safe state (rig/engine/teardown.py): every heater
off, every table stopped, buffered samples written, journal closed.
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
from rig.engine import interlocks
from rig.engine.errors import EngineError, RunAborted, RunFailed
from rig.engine.instruments import RigConnection
from rig.engine.journal import Journal
from rig.engine.operator import Operator
from rig.engine.recorder import Recorder, station_code
from rig.engine.resume import Resume
from rig.engine.run_progress import Progress
from rig.engine.storage import Storage, StorageFailure
from rig.engine.teardown import Teardown
from rig.engine.watchers import Watchers
from rig.kinds.registry import KINDS
from rig.procedure.plan import Action, AnalyzeArgs, Plan, PromptArgs, RecordArgs, SegmentArgs, WaitArgs

__all__ = ["AnalysisRunner", "Engine", "EngineError", "Progress", "RunAborted"]


AnalysisRunner = Callable[[Action, Path], dict[str, Any]]


class Engine(Watchers, Teardown, Resume):
    """Runs one plan; construct, then ``await run()``.

    The control loop is here; the background tasks are in :mod:`rig.engine.watchers`, the
    teardown in :mod:`rig.engine.teardown`, restoring the rig on resume in :mod:`rig.engine.resume`,
    and what each instrument action does in its kind's module (rig/kinds/).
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
        self.start_after = start_after
        # a resumed run: the segments it opens again once the rig is restored, and the quiet time it
        # records inside them before it goes on (rig.engine.resume_point)
        self.reopen, self.lead_in = list(reopen), lead_in
        self.unattended = unattended
        self.recorder: Recorder | None = None
        if conn.imu is not None:
            self.recorder = Recorder(
                run_dir / "data", clock,
                station=station_code(sensor.serial if sensor else "IMU"),
                network=rig.recording.network, location=rig.recording.location,
                sample_rate=getattr(conn.imu, "sample_rate", 100.0), chunk_s=rig.recording.chunk,
                fsync=rig.recording.fsync, storage=storage, tail_s=rig.recording.tail,
            )
        self.conditions = interlocks.Conditions(now=clock.now())
        self._sight = interlocks.ReadingWatch(rig.recording.reading_interval)
        self._running = asyncio.Event()
        self._running.set()
        self._control = asyncio.Event()  # set by a pause or abort request: wakes a waiting step
        loop = asyncio.get_running_loop()
        uncapped = isinstance(loop, VirtualTimeLoop) and loop.speed is None
        self._progress_interval = self.PROGRESS_INTERVAL_UNCAPPED if uncapped else self.PROGRESS_INTERVAL
        self._abort_reason: str | None = None
        self._failure: str | None = None  # the disk refused the run's data: the run ends 'failed'
        self.aborted_by: str | None = None  # who ended the run early: 'operator' or 'interlock'
        self._aborted = asyncio.Event()  # wakes a prompt waiting for its answer
        self._active_trips: set[str] = set()
        self._lost: dict[str, str] = {}
        self._tasks: list[asyncio.Task[None]] = []
        self._t_start = clock.now()
        # machine seconds left after each step, summed once: a report must cost O(1) on a 100 000-step plan
        self._left_after: dict[int, float] = {}  # action index -> machine seconds after it
        left = 0.0
        for a in reversed(plan.actions):
            self._left_after[a.index] = left
            left += a.duration
        self._planned = left
        self._operator_s = 0.0
        self._current: Action | None = None
        self._action_started = self._t_start
        self.status = "running"
        self.completed_index = start_after
        self._unsafe: dict[str, str] = {}  # instrument -> its safe state that could not be confirmed
        self._confirmed: list[tuple[str, str]] = []  # (instrument, action) confirmed at the teardown
        self._retries: dict[str, asyncio.Task[None]] = {}  # instrument -> retrying its safe state
        self.temperatures: dict[str, tuple[str, float]] = {}  # instrument -> (role, latest degC)
        self._ended_as = ("running", "")  # status and error of the procedure, before 'unsafe'
        self.error = ""
        self.storage = storage
        if storage is not None:
            storage.on_failure(self._storage_failed)

    # ------------------------------------------------------------------ control
    def request_pause(self, reason: str = "operator") -> None:
        """Hold the procedure at the next checkpoint (the recorder keeps recording)."""
        if self._running.is_set():
            self._running.clear()
            self._control.set()
            self.journal.write("pause", reason=reason)

    def request_resume(self) -> None:
        """Continue after a pause."""
        if not self._running.is_set():
            self.journal.write("continue")
            self._running.set()

    def request_abort(self, reason: str = "operator", *, by: str = "operator") -> None:
        """Stop the run at the next checkpoint and bring the rig to a safe state.

        ``by`` is who asked (``operator`` or ``interlock``): the exit status tells them apart.
        """
        if self._abort_reason is None:
            self._abort_reason = reason
            self.aborted_by = by
            self._aborted.set()
            self._running.set()
            self._control.set()

    def _storage_failed(self, message: str) -> None:
        """The disk refused a write (journal or archive): end the run at the next checkpoint, 'failed'.

        Nothing taken is lost (the journal and the recorder keep it), and the teardown's safe state
        does not depend on the disk."""
        if self._failure is None:
            self._failure = message
            self.request_abort(message, by="storage")
            self._control.set()  # wakes a waiting step even when an abort was already on its way

    @property
    def paused(self) -> bool:
        """True while held."""
        return not self._running.is_set()

    async def _checkpoint(self) -> None:
        self._raise_if_ending()
        if not self._running.is_set():
            self._report("paused")
            t0 = self.clock.now()
            await self._running.wait()
            self._operator_s += self.clock.now() - t0
            self._raise_if_ending()

    def _raise_if_ending(self) -> None:
        if self._failure is not None:
            raise RunFailed(self._failure)
        if self._abort_reason is not None:
            raise RunAborted(self._abort_reason)

    async def sleep(self, seconds: float) -> None:
        """Wait ``seconds`` of clock time; a pause or an abort takes effect at once."""
        # Wakes at once for a pause or an abort (they set ``_control``), else at each progress
        # interval to report: no polling.
        end = self.clock.now() + seconds
        while True:
            await self._checkpoint()
            left = end - self.clock.now()
            if left <= 0:
                return
            self._control.clear()
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(min(self._progress_interval, left)):
                    await self._control.wait()
            self._report("running")

    def _report(self, status: str, note: str = "") -> None:
        # progress goes to the journal's observers (rig.engine.observer); none listening, none built
        if not self.journal.observed or self._current is None:
            return
        now = self.clock.now()
        in_action = now - self._action_started
        eta = max(0.0, self._current.duration - in_action) + self._left_after[self._current.index]
        self.journal.progress(Progress(self._current.index, self.plan.last_index, self._current,
                                       now - self._t_start, eta, status, note, self._planned, self._operator_s))

    # ------------------------------------------------------------------ the run
    async def run(self) -> str:
        """Execute the plan; returns 'completed', 'aborted', 'failed', or 'unsafe' (safe state unconfirmed)."""
        self._start_background()
        try:
            if self.start_after:
                await self._restore_state()
            await self._reenter()
            for action in self.plan.actions:
                if action.index <= self.start_after:
                    continue
                await self._checkpoint()
                self._current = action
                self._action_started = self.clock.now()
                self.journal.write("action_start", index=action.index, kind=action.kind, source=action.source,
                                   description=action.description)
                self._report("running")
                await self._execute(action)
                self.journal.write("action_end", index=action.index, kind=action.kind)
                self.completed_index = action.index
            if self.recorder is not None:
                await self._data_until(self.clock.now())  # frames of the last seconds may still be on their way
            # an abort requested during the last step (an interlock trip while it analysed) still ends the run
            await self._checkpoint()
            self.status = "completed"
        except (RunAborted, asyncio.CancelledError) as exc:
            self.status = "aborted"
            reason = str(exc) if isinstance(exc, RunAborted) else "interrupted (Ctrl-C)"
            if self.aborted_by is None:
                self.aborted_by = "operator"
            self.error = reason
            self.journal.write("abort", reason=reason, by=self.aborted_by,
                               index=self._current.index if self._current else None)
        except Exception as exc:  # noqa: BLE001 - any failure ends the run safely and is journalled
            self.status = "failed"
            self.journal.write("error", message=str(exc), index=self._current.index if self._current else None,
                               source=self._current.source if self._current else None)
            self.error = str(exc)
        finally:
            await asyncio.shield(self._teardown())
        return self.status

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
        aborted = asyncio.ensure_future(self._aborted.wait())
        t0 = self.clock.now()
        try:
            await asyncio.wait([ask, aborted], return_when=asyncio.FIRST_COMPLETED)
        finally:
            aborted.cancel()
            if not ask.done():
                ask.cancel()
            self._operator_s += self.clock.now() - t0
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

"""The engine: executes a Plan on the rig while recording the IMU, journalling everything.

Background tasks run for the whole plan: the recorder (IMU frames to the SDS archive), the
readings (controller and thermometer into the journal at the configured interval) and the
interlocks (judged every clock second). Actions only wait through ``_sleep``/``_checkpoint``, so a
pause, an abort or an interlock takes effect within a second of clock time. Whatever ends the run
(completion, abort, Ctrl-C, an error), ``run`` brings the rig to a safe state: heater off, table
stopped, buffered samples written, journal closed.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from drivers.base import InstrumentError, InstrumentLinkLost
from drivers.clock import Clock
from drivers.virtual_time import VirtualTimeLoop, offload
from rig.config import RigConfig, SensorSpec
from rig.engine import interlocks, safe_state
from rig.engine.instruments import RigConnection
from rig.engine.journal import Journal
from rig.engine.operator import Operator
from rig.engine.recorder import Recorder, station_code
from rig.procedure.plan import Action, Plan


class RunAborted(Exception):
    """The run was aborted (operator, interlock, Ctrl-C)."""


class EngineError(Exception):
    """A step could not be carried out."""


@dataclass
class Progress:
    """Where the run is, for progress displays."""

    index: int
    total: int
    action: Action
    elapsed: float  # clock seconds since the run (or resume) started
    eta: float  # expected clock seconds of machine time left (operator time is not counted)
    status: str  # running, paused
    note: str = ""
    planned: float = 0.0  # expected machine seconds of the whole plan (steps done before a resume included)
    operator: float = 0.0  # clock seconds spent waiting for the operator (prompts, pauses) in this process

    @property
    def fraction(self) -> float:
        """Fraction of the plan's machine time done: operator waits move it not at all, a resume continues it."""
        if self.planned > 0:
            return min(1.0, max(0.0, (self.planned - self.eta) / self.planned))
        return self.index / self.total if self.total else 1.0


AnalysisRunner = Callable[[Action, Path], dict[str, Any]]


class Engine:
    """Runs one plan; construct, then ``await run()``."""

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
    ) -> None:
        self.plan, self.rig, self.conn, self.clock = plan, rig, conn, clock
        self.run_dir, self.journal, self.operator, self.sensor = run_dir, journal, operator, sensor
        self.analysis = analysis
        self.start_after = start_after
        self.unattended = unattended
        self.recorder: Recorder | None = None
        if conn.imu is not None:
            self.recorder = Recorder(
                run_dir / "data", clock,
                station=station_code(sensor.serial if sensor else "IMU"),
                network=rig.recording.network, location=rig.recording.location,
                sample_rate=getattr(conn.imu, "sample_rate", 100.0), chunk_s=rig.recording.chunk,
                fsync=rig.recording.fsync,
            )
        self.conditions = interlocks.Conditions(now=clock.now())
        self._running = asyncio.Event()
        self._running.set()
        self._control = asyncio.Event()  # set by a pause or abort request: wakes a waiting step
        loop = asyncio.get_running_loop()
        uncapped = isinstance(loop, VirtualTimeLoop) and loop.speed is None
        self._progress_interval = self.PROGRESS_INTERVAL_UNCAPPED if uncapped else self.PROGRESS_INTERVAL
        self._abort_reason: str | None = None
        self.aborted_by: str | None = None  # who ended the run early: 'operator' or 'interlock'
        self._aborted = asyncio.Event()  # wakes a prompt waiting for its answer
        self._active_trips: set[str] = set()
        self._lost: dict[str, str] = {}
        self._record_window: tuple[str, float] | None = None
        self._tasks: list[asyncio.Task[None]] = []
        self._t_start = clock.now()
        # machine seconds left after each step, summed once: a report must cost O(1) on a 100 000-step plan
        self._left_after = [0.0] * (len(plan.actions) + 1)
        for a in reversed(plan.actions):
            self._left_after[a.index - 1] = self._left_after[a.index] + a.duration
        self._operator_s = 0.0
        self._current: Action | None = None
        self._action_started = self._t_start
        self.status = "running"
        self.completed_index = start_after
        self._unsafe: list[str] = []  # safe states that could not be confirmed
        self._heater_retry: asyncio.Task[None] | None = None
        self._ended_as = ("running", "")  # status and error of the procedure, before 'unsafe'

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

    @property
    def paused(self) -> bool:
        """True while held."""
        return not self._running.is_set()

    async def _checkpoint(self) -> None:
        if self._abort_reason is not None:
            raise RunAborted(self._abort_reason)
        if not self._running.is_set():
            self._report("paused")
            t0 = self.clock.now()
            await self._running.wait()
            self._operator_s += self.clock.now() - t0
            if self._abort_reason is not None:
                raise RunAborted(self._abort_reason)

    async def _sleep(self, seconds: float) -> None:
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
        self.journal.progress(Progress(self._current.index, len(self.plan.actions), self._current,
                                  now - self._t_start, eta, status, note, self._left_after[0], self._operator_s))

    # ------------------------------------------------------------------ the run
    async def run(self) -> str:
        """Execute the plan; returns 'completed', 'aborted', 'failed', or 'unsafe' (safe state unconfirmed)."""
        self._start_background()
        try:
            if self.start_after:
                await self._restore_state()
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

    async def _teardown(self) -> None:
        # watchers first, so nothing reacts to the rig being switched off; the recorder last, so the
        # samples taken while the rig goes safe are kept too
        watchers = [t for t in self._tasks if t.get_name() != "recorder"]
        await self._stop_tasks(watchers)
        await self._safe_state()
        await self._stop_tasks([t for t in self._tasks if t not in watchers])
        if self.recorder is not None:
            try:
                await self.recorder.close()
            except Exception as exc:  # noqa: BLE001 - the journal must still be closed
                self.journal.write("error", message=f"recorder: {exc}")
            self.journal.write("recording", frames=self.recorder.stats.frames, written=self.recorder.stats.written,
                               dropped=self.recorder.stats.dropped, corrupted=self.recorder.stats.corrupted,
                               gaps=self.recorder.stats.gaps)
        self._declare_unsafe()

    async def _stop_tasks(self, tasks: list[asyncio.Task[None]], timeout: float = 5.0) -> None:
        """Cancel ``tasks`` and wait for them, but never forever: a driver that swallows the cancel
        (inside a library retry loop) must not keep the run from closing its files."""
        for t in tasks:
            t.cancel()
        if not tasks:
            return
        _, pending = await asyncio.wait(tasks, timeout=timeout)
        for t in tasks:
            if t.done() and not t.cancelled() and t.exception() is not None:
                self.journal.write("error", message=f"{t.get_name()}: {t.exception()}")
        if pending:
            self.journal.write("error", message="did not stop in time: " + ", ".join(t.get_name() for t in pending))

    async def _safe_state(self) -> None:
        # each safe state is read back; what cannot be confirmed makes the run 'unsafe'
        ctl, table = self.conn.controller, self.conn.table
        if ctl is not None:
            problem = await safe_state.heater_off_confirmed(ctl, self.clock)
            if problem is None:
                self.journal.write("safe_state", instrument="temperature", action="heater_off", confirmed=True)
            else:
                self.journal.write("error", message=f"{safe_state.HEATER_UNKNOWN}: {problem}")
                self._unsafe.append(f"{safe_state.HEATER_UNKNOWN} ({problem})")
                self._heater_retry = asyncio.create_task(
                    safe_state.keep_heater_off(ctl, self.clock, self.journal), name="interlock-heater-off")
        if table is not None:
            problem = await safe_state.table_stop_confirmed(table, self.clock)
            if problem is None:
                self.journal.write("safe_state", instrument="table", action="stop", confirmed=True)
            else:
                self.journal.write("error", message=f"{safe_state.TABLE_UNKNOWN}: {problem}")
                self._unsafe.append(f"{safe_state.TABLE_UNKNOWN} ({problem})")

    def _declare_unsafe(self) -> None:
        if not self._unsafe:
            return
        if self.status != "unsafe":
            self._ended_as = (self.status, getattr(self, "error", "") or "")
        status, error = self._ended_as
        self.status = "unsafe"
        self.error = "; ".join(self._unsafe) + f" [the procedure itself ended {status}{': ' + error if error else ''}]"

    async def finish_retrying(self, grace: float) -> str:
        """Give an unconfirmed heater-off up to ``grace`` more clock seconds of retries, then stop them.

        Called as the run closes, while the links are still open. A retry that gets the heater
        confirmed off gives the run back the status its procedure ended with; returns the status.
        """
        task, self._heater_retry = self._heater_retry, None
        if task is None:
            return self.status
        deadline = self.clock.now() + grace
        while not task.done() and self.clock.now() < deadline:
            await self.clock.sleep(min(1.0, deadline - self.clock.now()))
        if task.done() and not task.cancelled() and task.exception() is None:
            self._unsafe = [u for u in self._unsafe if not u.startswith(safe_state.HEATER_UNKNOWN)]
            self.status, self.error = self._ended_as
            self._declare_unsafe()  # the table may still be unknown
        else:
            task.cancel()
            await asyncio.wait([task], timeout=5.0)
        return self.status

    # ------------------------------------------------------------------ background
    def _start_background(self) -> None:
        if self.recorder is not None and self.conn.imu is not None:
            self.conditions.imu_expected = True
            self.conditions.last_imu_frame = self.clock.now()
            self._tasks.append(asyncio.create_task(self._record_loop(), name="recorder"))
        self._tasks.append(asyncio.create_task(self._readings_loop(), name="readings"))
        self._tasks.append(asyncio.create_task(self._interlock_loop(), name="interlocks"))

    async def _record_loop(self) -> None:
        assert self.recorder is not None and self.conn.imu is not None
        rec = self.recorder
        while True:
            try:
                async for batch in self.conn.imu.batches():
                    rec.add(batch)
                    self.conditions.last_imu_frame = self.clock.now()
                    self._mark_alive("imu")
                    if rec.due():
                        await rec.flush()
            except InstrumentLinkLost as exc:
                self._mark_lost("imu", exc)
                self.journal.write("error", message=str(exc))
                await self.clock.sleep(1.0)
            except InstrumentError as exc:
                self.journal.write("error", message=str(exc))
                await rec.flush()
                await self.clock.sleep(0.5)

    async def _readings_loop(self) -> None:
        interval = self.rig.recording.reading_interval
        while True:
            await self._read_temperatures()
            if self.recorder is not None and self.recorder.stats.last_temperatures:
                fog, acc, board = (self.recorder.stats.last_temperatures + [None] * 3)[:3]
                self.journal.write("reading", instrument="imu", quantity="temperature", value=fog,
                                   accelerometer=acc, board=board, unit="degC")
            await self.clock.sleep(interval)

    async def _read_temperatures(self) -> None:
        ctl, th = self.conn.controller, self.conn.thermometer
        if ctl is not None:
            pv = await self._reading("temperature", ctl.read_process_value)
            self.conditions.controller_c = pv if pv is not None else self.conditions.controller_c
        if th is not None:
            t = await self._reading("multimeter", th.read_temperature)
            self.conditions.thermometer_c = t if t is not None else self.conditions.thermometer_c

    async def _reading(self, name: str, read: Callable[[], Awaitable[Any]]) -> float | None:
        """One temperature reading into the journal (°C), or None with the failure handled."""
        try:
            value = await read()
        except InstrumentLinkLost as exc:
            self._mark_lost(name, exc)
            return None
        except InstrumentError as exc:
            self.journal.write("error", message=str(exc))
            return None
        celsius = float(getattr(value, "celsius", value))
        self._mark_alive(name)
        self.journal.write("reading", instrument=name, quantity="temperature", value=celsius, unit="degC")
        return celsius

    def _mark_lost(self, role: str, exc: Exception) -> None:
        # an instrument counts as lost until it answers again; the interlock clears with it
        self._lost[role] = str(exc)
        self.conditions.lost_instrument = next(iter(self._lost.values()))

    def _mark_alive(self, role: str) -> None:
        if self._lost.pop(role, None) is not None:
            self.conditions.lost_instrument = next(iter(self._lost.values()), None)

    async def _interlock_loop(self) -> None:
        while True:
            await self.clock.sleep(1.0)
            self.conditions.now = self.clock.now()
            trips = interlocks.check(self.rig.safety, self.conditions)
            names = {t.name for t in trips}
            for trip in trips:
                if trip.name not in self._active_trips:
                    self._active_trips.add(trip.name)
                    await self._trip(trip)
            cleared = self._active_trips - names
            for name in cleared:
                self._active_trips.discard(name)
                self.journal.write("interlock_clear", name=name)
            if cleared and self.paused and not self._active_trips and self.unattended and self._abort_reason is None:
                self.request_resume()

    async def _trip(self, trip: interlocks.Trip) -> None:
        self.journal.write("interlock", name=trip.name, message=trip.message, reaction=trip.reaction)
        if trip.name == "over_temperature" and self.conn.controller is not None:
            try:
                await self.conn.controller.heater_off()
                self.journal.write("safe_state", instrument="temperature", action="heater_off", reason=trip.name)
            except InstrumentError as exc:
                self.journal.write("error", message=f"heater off failed: {exc}")
        if trip.reaction == "abort":
            self.request_abort(f"interlock {trip.name}: {trip.message}", by="interlock")
        else:
            self.request_pause(f"interlock {trip.name}: {trip.message}")

    # ------------------------------------------------------------------ actions
    async def _call(self, instrument: str, method: str, *args: Any) -> Any:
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
            await self._sleep(a.args["duration"])
        elif kind == "record":
            await self._record(a)
        elif kind == "segment_start":
            if self._next_is_labelled_record(a):
                return  # the record stamps its own window (see _record)
            self.journal.write("segment_start", label=a.args["label"])
        elif kind == "segment_end":
            window = self._record_window
            if window is not None and window[0] == a.args["label"]:
                self._record_window = None
                self.journal.write("segment_end", label=a.args["label"], ts=window[1])
            else:
                self.journal.write("segment_end", label=a.args["label"])
        elif kind == "prompt":
            await self._prompt(a)
        elif kind == "analyze":
            await self._analyze(a)
        elif a.instrument is not None:
            await getattr(self, "_do_" + self.conn.kinds[a.instrument] + "_" + kind.split(".", 1)[1])(a)
        else:  # pragma: no cover - the resolver emits no other kinds
            raise EngineError(f"unknown action kind {kind}")

    def _next_is_labelled_record(self, a: Action) -> bool:
        nxt = self.plan.actions[a.index] if a.index < len(self.plan.actions) else None
        return nxt is not None and nxt.kind == "record" and nxt.args.get("label") == a.args["label"]

    async def _record(self, a: Action) -> None:
        # A labelled record is its segment: the window is stamped from the record's own start and
        # planned length, so segment edges carry no event-loop latency (which a fast simulated
        # clock multiplies); samples keep flowing to the archive throughout, pauses included.
        label, duration = a.args.get("label"), a.args["duration"]
        t0 = self.clock.now()
        if label:
            self.journal.write("segment_start", label=label, ts=t0)
        await self._sleep(duration)
        if label:
            self._record_window = (label, t0 + duration)

    async def _prompt(self, a: Action) -> None:
        message, choices = a.args["message"], a.args["choices"]
        self.journal.write("prompt", message=message, choices=choices)
        answer = await self._ask(message, choices)
        self.journal.write("answer", message=message, answer=answer)
        if answer == "abort":
            raise RunAborted("operator answered 'abort'")
        mount = a.args.get("mount")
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
        if self.recorder is not None:
            await self._data_until(self.clock.now())
            await self.recorder.flush()
        if self.analysis is None:
            self.journal.write("analysis", method=a.args["method"], status="skipped", reason="no analysis runner")
            return
        try:
            summary = await offload(self.analysis, a, self.run_dir)
        except Exception as exc:  # noqa: BLE001 - an analysis failure must not stop data taking
            self.journal.write("analysis", method=a.args["method"], status="failed", message=str(exc))
            return
        self.journal.write("analysis", method=a.args["method"], status="ok", result=summary)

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

    # step table
    async def _do_step_table_home(self, a: Action) -> None:
        await self._call(a.instrument or "table", "home")

    async def _do_step_table_step(self, a: Action) -> None:
        um = int(round(a.args["height"] * 1e6)) * (1 if a.args["direction"] == "up" else -1)
        await self._move(a, "move_relative", um)

    async def _do_step_table_move_to(self, a: Action) -> None:
        await self._move(a, "move_absolute", int(round(a.args["position"] * 1e6)))

    async def _move(self, a: Action, method: str, um: int) -> None:
        inst = a.instrument or "table"
        await self._call(inst, method, um)
        await self._call(inst, "wait_idle", max(10.0, 3 * a.duration))
        await self._sleep(a.args.get("settle", 0.0))

    async def _do_step_table_stop(self, a: Action) -> None:
        await self._call(a.instrument or "table", "stop")

    # temperature controller
    async def _do_temperature_controller_set(self, a: Action) -> None:
        inst = a.instrument or "temperature"
        await self._call(inst, "set_setpoint", a.args["setpoint"])
        await self._call(inst, "run")

    async def _do_temperature_controller_off(self, a: Action) -> None:
        await self._call(a.instrument or "temperature", "heater_off")

    async def _do_temperature_controller_wait_stable(self, a: Action) -> None:
        sp, tol, hold, timeout = a.args["setpoint"], a.args["tolerance"], a.args["hold"], a.args["timeout"]
        start = self.clock.now()
        stable_since: float | None = None
        poll = max(1.0, min(10.0, hold / 10.0))
        while True:
            await self._read_temperatures()
            temps = [t for t in (self.conditions.controller_c, self.conditions.thermometer_c) if t is not None]
            now = self.clock.now()
            inside = bool(temps) and all(abs(t - sp) <= tol for t in temps)
            stable_since = (stable_since or now) if inside else None
            if stable_since is not None and now - stable_since >= hold:
                self.journal.write("stable", setpoint=sp, tolerance=tol, after=now - start)
                return
            if now - start > timeout:
                raise EngineError(
                    f"{a.source}: temperature not stable at {sp:g} ± {tol:g} K within {timeout / 3600:g} h "
                    f"(last: {', '.join(f'{t:.2f}' for t in temps)} degC)"
                )
            await self._sleep(poll)

    # thermometer
    async def _do_thermometer_read(self, a: Action) -> None:
        r = await self._call(a.instrument or "multimeter", "read_temperature")
        self.journal.write("reading", instrument=a.instrument, quantity="temperature", value=r.celsius, unit="degC")

    # imu
    async def _do_imu_check(self, a: Action) -> None:
        deadline = self.clock.now() + max(5.0, self.rig.safety.imu_stall_timeout * 2)
        rec = self.recorder
        while rec is not None and rec.stats.frames == 0:
            if self.clock.now() > deadline:
                raise EngineError(f"{a.instrument}: no IMU frames received")
            await self._sleep(0.2)
        self.journal.write("imu_check", frames=rec.stats.frames if rec else 0)

    # ------------------------------------------------------------------ resume
    async def _restore_state(self) -> None:
        """Bring the rig back to the state the plan had reached, with the steps' resume rules."""
        done = [x for x in self.plan.actions if x.index <= self.start_after]
        table_target = next((x.args.get("target") for x in reversed(done) if x.kind.endswith((".step", ".move_to"))),
                            None)
        homed = any(x.kind.endswith(".home") for x in done)
        setpoint = None
        for x in done:
            if x.kind.endswith(".set"):
                setpoint = x.args["setpoint"]
            elif x.kind.endswith(".off"):
                setpoint = None
        self.journal.write("restore", table_target=table_target, setpoint=setpoint)
        table = next((n for n, k in self.conn.kinds.items() if k == "step_table"), None)
        if table and (homed or table_target is not None):
            await self._call(table, "home")
            if table_target:
                await self._call(table, "move_absolute", int(round(table_target * 1e6)))
                await self._call(table, "wait_idle", 60.0)
        ctl = next((n for n, k in self.conn.kinds.items() if k == "temperature_controller"), None)
        if ctl and setpoint is not None:
            await self._call(ctl, "set_setpoint", setpoint)
            await self._call(ctl, "run")
            soak = next((x for x in reversed(done) if x.resume == "resoak"), None)
            if soak is not None:
                await self._read_temperatures()
                temps = [t for t in (self.conditions.controller_c, self.conditions.thermometer_c) if t is not None]
                tol = soak.args.get("tolerance", 0.5)
                if not temps or any(abs(t - setpoint) > tol for t in temps):
                    self.journal.write("resoak", index=soak.index, temperatures=temps, setpoint=setpoint)
                    self._current = soak
                    self._action_started = self.clock.now()
                    await self._execute(soak)


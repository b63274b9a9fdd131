"""The engine on its own thread and loop, and what crosses between it and the TUI.

Textual owns the main thread's asyncio loop; the engine gets a thread with its own loop (virtual time
for a simulated rig, so a run repeats as ``rig run --sim`` does; a plain loop for a real one). Events
go to the app through ``post`` (the app's ``call_from_thread``); commands (pause, continue, abort) go
to the engine with ``loop.call_soon_threadsafe``. Live readings are not pushed one by one: the engine
thread keeps a :class:`LiveState` up to date and the app samples it a few times a second, so a fast
simulated clock cannot flood the UI. Each instrument's part of it is its kind's panel
(:mod:`rig.kinds.live`), which keeps and renders its own state.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from drivers.virtual_time import VirtualTimeLoop, run_virtual
from rig.engine.engine import Engine, Progress, RunAborted
from rig.engine.events import Command, JournalEvent, Reading, SafeState
from rig.engine.session import RunOutcome
from rig.kinds.live import InstrumentPanel
from rig.kinds.registry import panels
from rig.procedure import Plan
from rig.sessions import resume_run, start_run

CHANNELS = ("HJX", "HJY", "HJZ", "HNX", "HNY", "HNZ")
TRACE_POINTS = 60  # samples kept per channel trace


@dataclass
class LiveState:
    """The rig as last seen (written by the engine thread, read by the app)."""

    instruments: dict[str, InstrumentPanel] = field(default_factory=dict)  # each one's state, kept by its kind
    frame_rate: float | None = None
    frames: int = 0
    dropped: int = 0
    connected: dict[str, str] = field(default_factory=dict)  # instrument -> state text
    traces: dict[str, deque[float]] = field(
        default_factory=lambda: {c: deque(maxlen=TRACE_POINTS) for c in CHANNELS})
    sim_time: float | None = None


class TuiOperator:
    """Answers prompts through the app: ``ask`` shows a modal dialog and waits for the choice.

    On a virtual-time loop the simulated clock is held until the answer comes (as it is while
    :class:`~rig.engine.operator.TerminalOperator` waits in ``input``), so the simulated rig does
    not record hours while a person reads the prompt.
    """

    def __init__(self, show: Callable[[str, list[str], concurrent.futures.Future[str]], None]) -> None:
        self._show = show
        self.pending: concurrent.futures.Future[str] | None = None

    async def ask(self, message: str, choices: list[str]) -> str:
        """The operator's choice (``RunAborted`` if the run was aborted while asking)."""
        fut: concurrent.futures.Future[str] = concurrent.futures.Future()
        self.pending = fut
        try:
            loop = asyncio.get_running_loop()
            if isinstance(loop, VirtualTimeLoop):
                loop.hold(fut)
            self._show(message, choices, fut)
            return await asyncio.wrap_future(fut)
        finally:
            self.pending = None

    def abort_pending(self, reason: str) -> None:
        """End an open prompt: the engine takes it as an abort."""
        fut = self.pending
        if fut is not None and not fut.done():
            fut.set_exception(RunAborted(reason))


class RunBridge:
    """One run at a time, on a worker thread; callbacks arrive on the app thread via ``post``."""

    MONITOR_INTERVAL = 1.0  # clock seconds between rig-panel samples
    FRAME_RATE_HOLD_S = 30.0  # clock seconds without a frame before the panel shows 0 Hz

    def __init__(self, *, post: Callable[..., Any], on_event: Callable[[JournalEvent], None],
                 on_outcome: Callable[[RunOutcome | None, str], None],
                 show_prompt: Callable[[str, list[str], concurrent.futures.Future[str]], None],
                 on_started: Callable[[str, Path], None] | None = None,
                 scales: dict[str, float | None] | None = None,
                 instruments: dict[str, InstrumentPanel] | None = None) -> None:
        self._post = post
        self._on_event = on_event
        self._on_outcome = on_outcome
        self._on_started = on_started
        self.operator = TuiOperator(lambda m, c, f: self._post(show_prompt, m, c, f))
        self.live = LiveState(instruments=instruments or {})
        self.progress: Progress | None = None  # latest report, sampled by the app
        self.engine: Engine | None = None
        self.loop: asyncio.AbstractEventLoop | None = None
        self.thread: threading.Thread | None = None
        self.scales: dict[str, float | None] = scales or {}
        self._frame_mark: tuple[float, int] | None = None

    @property
    def active(self) -> bool:
        """A run is in progress (its thread has not ended)."""
        return self.thread is not None and self.thread.is_alive()

    # ------------------------------------------------------------------ start
    def start(self, plan: Plan, *, rig_path: Path, sensors_path: Path, sensor: str, runs_dir: Path,
              simulated: bool, speed: float | None, seed: int = 0) -> None:
        """Run ``plan`` on the worker thread."""
        self._launch(lambda: start_run(
            plan, rig_path=rig_path, sensors_path=sensors_path, sensor_serial=sensor, runs_dir=runs_dir,
            operator=self.operator, speed=speed, observers=[self], on_started=self._started,
            on_engine=self._engine_ready, unattended=False, seed=seed), simulated, speed)

    def resume(self, run_dir: Path, *, simulated: bool, speed: float | None) -> None:
        """Continue an interrupted run on the worker thread."""
        self._launch(lambda: resume_run(run_dir, operator=self.operator, speed=speed, observers=[self],
                                        on_engine=self._engine_ready, unattended=False), simulated, speed)

    def _launch(self, make: Callable[[], Any], simulated: bool, speed: float | None) -> None:
        if self.active:
            raise RuntimeError("a run is already in progress")
        self.engine, self.progress, self._frame_mark = None, None, None
        # nothing from the last run passes for this one's
        self.live = LiveState(instruments={n: type(p)(n) for n, p in self.live.instruments.items()})

        async def main() -> RunOutcome:
            self.loop = asyncio.get_running_loop()
            return await make()

        def body() -> None:
            outcome: RunOutcome | None = None
            error = ""
            try:
                outcome = run_virtual(main(), speed=speed) if simulated else asyncio.run(main())
            except Exception as exc:  # noqa: BLE001 - shown to the operator, never a traceback
                error = str(exc) or type(exc).__name__
            finally:
                self.loop = None
                self._run_over()
            self._post(self._on_outcome, outcome, error)

        self.thread = threading.Thread(target=body, name="sixcal-engine", daemon=True)
        self.thread.start()

    # ------------------------------------------------------------------ engine thread callbacks
    def _run_over(self) -> None:
        self.live.connected = {name: "closed" for name in self.live.connected}

    def _started(self, run_id: str, run_dir: Path) -> None:
        if self._on_started is not None:
            self._post(self._on_started, run_id, run_dir)

    # the bridge is a run observer (rig.engine.observer): events and progress come on the engine thread
    def on_progress(self, p: Progress) -> None:
        """Keep the latest report for the app to sample."""
        self.progress = p

    def _engine_ready(self, engine: Engine) -> None:
        self.engine = engine
        self.live.instruments = panels(engine.rig)
        self.live.connected = {name: "connected" for name in engine.conn.drivers}
        asyncio.get_running_loop().create_task(self._monitor(engine), name="tui-monitor")

    def on_event(self, ev: JournalEvent) -> None:
        """A journal event: readings update the live panel, the rest go to the app."""
        if isinstance(ev, Reading):
            self._take_reading(ev)
            return  # readings reach the app through LiveState, not one message each
        panel = self.live.instruments.get(getattr(ev, "instrument", None) or "")
        if isinstance(ev, Command) and panel is not None:
            panel.on_command(ev.method, list(ev.args))
        elif isinstance(ev, SafeState) and panel is not None:
            panel.on_safe_state(ev.action)
        self._post(self._on_event, ev)

    def _take_reading(self, ev: Reading) -> None:
        panel = self.live.instruments.get(ev.instrument or "")
        if panel is not None and ev.value is not None:
            panel.on_reading(ev.quantity, float(ev.value))

    async def _monitor(self, engine: Engine) -> None:
        # On the simulated rig the panel takes each simulator's own account (no extra bus traffic, so the
        # run repeats to the bit as with `rig run --sim`); on a real rig each kind's panel asks its driver.
        clock, conn = engine.clock, engine.conn
        while engine.status == "running":
            now = clock.now()
            self.live.sim_time = now
            # only the instruments this run connected: the others are not "live"
            for name, panel in list(self.live.instruments.items()):
                if name not in conn.drivers:
                    continue
                try:
                    values = conn.simulated_state(name) if conn.simulated else await panel.poll(conn.drivers[name])
                    if values:
                        panel.update(values)
                except Exception:  # noqa: BLE001 - a panel reading must never disturb the run
                    pass
            self._sample_recorder(engine, now)
            # the engine counts an instrument lost until it answers again (its interlock clears with it)
            lost = engine.lost_instruments()
            self.live.connected = {name: ("LOST" if name in lost else "connected") for name in conn.drivers}
            await clock.sleep(self.MONITOR_INTERVAL)

    def _sample_recorder(self, engine: Engine, now: float) -> None:
        rec = engine.recorder
        if rec is None:
            return
        st = rec.stats
        # frames come in bursts (a USB-serial adapter; seconds apart on a fast simulated rig): the rate
        # is taken from one burst's arrival to the next, and only drops to 0 when none came for a while
        if self._frame_mark is None:
            self._frame_mark = (now, st.frames)
        elif st.frames != self._frame_mark[1] and now > self._frame_mark[0]:
            self.live.frame_rate = (st.frames - self._frame_mark[1]) / (now - self._frame_mark[0])
            self._frame_mark = (now, st.frames)
        elif now - self._frame_mark[0] > self.FRAME_RATE_HOLD_S:
            self.live.frame_rate = 0.0
        self.live.frames, self.live.dropped = st.frames, st.dropped
        for ch, counts in zip(CHANNELS, st.last_counts, strict=False):
            scale = self.scales.get(ch)
            if scale:  # physical units: rad/s for the gyros, m/s^2 for the accelerometers
                self.live.traces[ch].append(counts / scale)

    # ------------------------------------------------------------------ commands from the app
    def _call(self, fn: Callable[..., Any], *args: Any) -> bool:
        loop, engine = self.loop, self.engine
        if loop is None or engine is None or loop.is_closed():
            return False
        try:
            loop.call_soon_threadsafe(fn, *args)
        except RuntimeError:  # the loop closed in between
            return False
        return True

    def pause(self) -> bool:
        """Hold the run at its next checkpoint."""
        return self.engine is not None and self._call(self.engine.request_pause, "the operator pressed Pause")

    def resume_run(self) -> bool:
        """Continue a paused run."""
        return self.engine is not None and self._call(self.engine.request_resume)

    def abort(self, reason: str = "the operator pressed Abort") -> bool:
        """Abort: the engine brings the rig to its safe state; an open prompt ends too."""
        self.operator.abort_pending(reason)
        return self.engine is not None and self._call(self.engine.request_abort, reason)

    def join(self, timeout: float | None = None) -> bool:
        """Wait for the run's thread (and so its safe state); True if it has ended."""
        if self.thread is None:
            return True
        deadline = None if timeout is None else time.monotonic() + timeout
        self.thread.join(None if deadline is None else max(0.0, deadline - time.monotonic()))
        return not self.thread.is_alive()

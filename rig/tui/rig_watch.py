"""A read-only connection to the rig while no run owns it, so the Rig tab is live whenever the TUI
is open: before a run (does the IMU stream, does the chamber read sensibly?) and after one (watch it
cool down).

It reads and never commands: positions, process values, setpoints, outputs, thermometer readings and
the IMU's frames. A run needs the instruments to itself (a serial port has one owner), so the app
stops this watch before a run starts and starts it again when the run has ended. On a simulated rig
the watch has a simulated world of its own, on virtual time paced to the wall clock: a run draws its
world from its own seed, so nothing the watch does reaches a run's data.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from drivers.base import FrameBatch
from drivers.virtual_time import run_virtual
from rig.config import RigConfig, load_rig, load_sensors
from rig.engine.instruments import make_driver
from rig.engine.session import make_clock
from rig.kinds.live import InstrumentPanel
from rig.kinds.registry import KINDS, panels
from rig.sessions import SERVICES
from rig.tui.bridge import CHANNELS, LiveState

NOT_CONNECTED = "not connected"


def first_line(exc: BaseException) -> str:
    """An exception in one line of plain words."""
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


async def read_instrument(kind: str, drv: Any, panel: InstrumentPanel) -> None:
    """One reading of an instrument of ``kind`` into its panel (the IMU streams instead; see
    :meth:`RigWatch._stream`): what its kind's panel samples, and the temperature it reads in a run."""
    panel.update(await panel.poll(drv))
    spec = KINDS[kind]
    if spec.temperature is not None:
        value = await spec.temperature[1](drv)
        panel.on_reading("temperature", float(getattr(value, "celsius", value)))


class RigWatch:
    """The rig's instruments, connected read-only on a thread of their own; :attr:`live` is what
    they read, :attr:`live.connected <rig.tui.bridge.LiveState.connected>` says per instrument
    "connected" or "not connected: <reason>"."""

    POLL_S = 1.0  # clock seconds between readings
    RETRY_S = 15.0  # clock seconds before an instrument that could not be reached is tried again
    TIMEOUT_S = 5.0  # clock seconds a connection or a reading may take beyond the instrument's own timeout

    def __init__(self, rig_path: Path, sensors_path: Path, sensor: Callable[[], str | None],
                 scales: Callable[[], dict[str, float | None]], seed: int = 0) -> None:
        self.rig_path, self.sensors_path, self.seed = rig_path, sensors_path, seed
        self._sensor, self._scales = sensor, scales
        try:  # each instrument's panel, shown (empty) before the watch connects or when it is off
            self.live = LiveState(instruments=panels(load_rig(rig_path)))
        except Exception:  # noqa: BLE001 - start() says what is wrong with the rig file
            self.live = LiveState()
        self.thread: threading.Thread | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._stopping = threading.Event()

    @property
    def active(self) -> bool:
        """The watch's thread is running."""
        return self.thread is not None and self.thread.is_alive()

    def start(self) -> None:
        """Connect on a new thread (a no-op while it runs)."""
        if self.active:
            return
        self.live = LiveState()
        self._stopping.clear()
        try:
            rig = load_rig(self.rig_path)
        except Exception as exc:  # noqa: BLE001 - the app says it; the rig file was checked by `rig tui`
            self.live.connected = {"rig": f"{NOT_CONNECTED}: {first_line(exc)}"}
            return
        self.live = LiveState(instruments=panels(rig))
        self.live.connected = {name: "connecting..." for name in rig.instruments}

        def body() -> None:
            try:
                if rig.simulated:
                    run_virtual(self._main(rig), speed=1.0)
                else:
                    asyncio.run(self._main(rig))
            except Exception as exc:  # noqa: BLE001 - shown in the panel, never a traceback
                self.live.connected = {name: f"{NOT_CONNECTED}: {first_line(exc)}" for name in rig.instruments}
            finally:
                self._loop = None

        self.thread = threading.Thread(target=body, name="sixcal-rig-watch", daemon=True)
        self.thread.start()

    def stop(self, timeout: float = 10.0) -> bool:
        """Close the connections and wait for the thread (True once it has ended)."""
        self._stopping.set()
        loop, stop = self._loop, self._stop
        if loop is not None and stop is not None:
            try:
                loop.call_soon_threadsafe(stop.set)
            except RuntimeError:  # the loop closed in between
                pass
        if self.thread is not None:
            self.thread.join(timeout)
        ended = not self.active
        if ended:
            self.live.connected = {name: "closed" for name in self.live.connected}
        return ended

    # ------------------------------------------------------------------ the watch's thread
    async def _main(self, rig: RigConfig) -> None:
        self._loop, self._stop = asyncio.get_running_loop(), asyncio.Event()
        if self._stopping.is_set():
            return
        clock = make_clock(rig)
        urls = {name: cfg.url for name, cfg in rig.instruments.items()}
        sim = None
        if rig.simulated:
            inventory = load_sensors(self.sensors_path)
            assert SERVICES.simulators is not None  # the session layer's services bring the simulated rig
            sim = SERVICES.simulators(rig, clock, inventory=inventory, sensor=inventory.get(self._sensor() or ""),
                                      seed=self.seed, constants_seed=None)
            await sim.start()
            # an instrument whose driver brings no simulator is reached at its own URL
            urls.update({name: url for name, url in sim.urls.items() if name in urls})
        drivers: dict[str, Any] = {}
        streams: dict[str, asyncio.Task[None]] = {}
        connecting: dict[str, asyncio.Task[Any]] = {}
        retry_at: dict[str, float] = {}
        try:
            while not self._stop.is_set():
                now = clock.now()
                self.live.sim_time = now
                for name in rig.instruments:  # each on its own: a meter that sends every 10 s holds up no other
                    if name not in drivers and name not in connecting and retry_at.get(name, 0.0) <= now:
                        connecting[name] = asyncio.create_task(self._connect(name, rig.instruments[name], urls[name], clock))
                for name, task in list(connecting.items()):
                    if not task.done():
                        continue
                    del connecting[name]
                    drv = task.result()
                    if drv is None:
                        retry_at[name] = clock.now() + self.RETRY_S
                        continue
                    drivers[name] = drv
                    if rig.instruments[name].kind == "imu":
                        streams[name] = asyncio.create_task(self._stream(name, drv, clock))
                for name, drv in list(drivers.items()):
                    kind = rig.instruments[name].kind
                    if kind == "imu":
                        if streams[name].done():  # the stream said why in the panel
                            del drivers[name], streams[name]
                            retry_at[name] = now + self.RETRY_S
                            await _close(drv)
                        continue
                    try:
                        panel = self.live.instruments.get(name)
                        if panel is not None:
                            await asyncio.wait_for(read_instrument(kind, drv, panel), self._timeout(rig.instruments[name]))
                        self.live.connected[name] = "connected"
                    except Exception as exc:  # noqa: BLE001 - said in the panel; tried again later
                        self.live.connected[name] = f"{NOT_CONNECTED}: {first_line(exc) or 'no answer'}"
                        del drivers[name]
                        retry_at[name] = now + self.RETRY_S
                        await _close(drv)
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(self._stop.wait(), self.POLL_S)
        finally:
            tasks = [*streams.values(), *connecting.values()]
            for task in tasks:
                task.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)
            for drv in drivers.values():
                await _close(drv)
            if sim is not None:
                await sim.stop()

    def _timeout(self, cfg: Any) -> float:
        return float(cfg.timeout) + self.TIMEOUT_S

    async def _connect(self, name: str, cfg: Any, url: str, clock: Any) -> Any | None:
        drv = None
        try:
            drv = make_driver(name, cfg, url, clock)
            await asyncio.wait_for(drv.connect(), self._timeout(cfg))
        except asyncio.CancelledError:  # the watch stops: nothing left open behind it
            if drv is not None:
                await _close(drv)
            raise
        except Exception as exc:  # noqa: BLE001 - said in the panel; tried again later
            reason = "no answer" if isinstance(exc, TimeoutError) else first_line(exc)
            self.live.connected[name] = f"{NOT_CONNECTED}: {reason}"
            return None
        self.live.connected[name] = "connected"
        return drv

    async def _stream(self, name: str, drv: Any, clock: Any) -> None:
        """The IMU's frames: counts, rate and traces (the mean of each batch, in physical units)."""
        mark: tuple[float, int] | None = None
        try:
            async for batch in drv.batches():
                self._take_batch(name, batch)
                now = clock.now()
                if mark is None:
                    mark = (now, self.live.frames)
                elif now > mark[0]:
                    self.live.frame_rate = (self.live.frames - mark[1]) / (now - mark[0])
                    mark = (now, self.live.frames)
        except asyncio.CancelledError:
            raise
        except Exception as exc:  # noqa: BLE001 - said in the panel; tried again later
            self.live.connected[name] = f"{NOT_CONNECTED}: {first_line(exc)}"

    def _take_batch(self, name: str, batch: FrameBatch) -> None:
        n = len(batch)
        self.live.dropped += int(batch.corrupted)
        if n == 0:
            return
        self.live.frames += n
        if (panel := self.live.instruments.get(name)) is not None:  # the IMU's internal temperature
            panel.on_reading("temperature", float(batch.temperatures[-1][0]))
        means = batch.counts.mean(axis=0)
        scales = self._scales()
        for ch, counts in zip(CHANNELS, means, strict=False):
            scale = scales.get(ch)
            if scale:
                self.live.traces[ch].append(float(counts) / scale)


async def _close(drv: Any) -> None:
    try:
        await drv.close()
    except Exception:  # noqa: BLE001 - closing must reach every instrument
        pass

"""Wire-level IMU50 simulator: streams STDBIN frames to its clients, on the clock it is given.

Reached over loopback TCP (``rig sim``, scaled real time) or, with ``in_process=True``, as
``sim://NAME`` on a virtual-time loop. On virtual time the frames leave in bursts every
``burst_s`` clock seconds, as a USB-serial adapter hands them over, each burst holding the frames
that were due by then less a transmission latency drawn from the seeded generator
(``latency_s`` plus up to ``jitter_s``): the host's arrival jitter, which the recorder's time-base
fit must cope with, is modelled explicitly and the same seed gives the same arrivals.

Like the instrument, it streams from power-up (``start()``) whether or not anyone listens: frames due
while no client is connected are generated and lost, and the counter keeps going. Every connected
client gets the same bytes. Frame ``c`` is stamped with validity time ``c/fs`` after power-up
(100 µs ticks) and averages the sensor over the preceding sample interval, so its true time is
``t_power_up + c/fs`` (``true_time()``), the end of that interval.

Faults (``FaultPlan``, flipped by tests at run time, checked on every tick):
``drop_link`` aborts all connections and stops listening until cleared; ``stall`` keeps connections
but sends nothing (frames are still generated, so the counter jumps on recovery); ``corrupt_every``
flips one byte, at a random position, in every N-th frame; ``reply_delay_s`` holds frames back by
that many clock seconds and ``extra["jitter_s"]`` adds a random extra hold per send, up to that many.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from drivers.clock import Clock
from drivers.inproc import InProcessListener
from drivers.sim.sensor_model import SensorModel
from drivers.sim.world import FaultPlan, SensorTruth, World
from drivers.stdbin import FRAME_SIZE, TICKS_PER_SECOND, encode_frames
from drivers.virtual_time import is_virtual

if TYPE_CHECKING:
    from drivers.sim.rig_sim import SimSlot

log = logging.getLogger(__name__)


class IMUSimulator:
    """Streams a simulated IMU50 to TCP clients on loopback."""

    #: real seconds between wake-ups: short enough for smooth arrival, long enough for big vectorised batches
    MIN_TICK_REAL = 0.005
    MAX_TICK_REAL = 0.02
    #: frames generated per tick at most (catch-up after a long pause is spread over several ticks)
    MAX_FRAMES_PER_TICK = 50_000
    #: real seconds a burst lasts at most when a person watches a capped virtual-time run
    WATCHED_BURST_REAL_S = 0.25
    #: a client that does not read loses data beyond this many buffered bytes, as a serial port would
    MAX_CLIENT_BUFFER = 4 << 20

    def __init__(
        self,
        world: World,
        sensor: SensorModel | SensorTruth | None = None,
        clock: Clock | None = None,
        sample_rate: float = 100.0,
        host: str = "127.0.0.1",
        port: int = 0,
        faults: FaultPlan | None = None,
        *,
        seed: int = 0,
        constants_seed: int | None = None,
        in_process: bool | None = None,
        burst_s: float = 1.0,
        latency_s: float = 1e-3,
        jitter_s: float = 2e-3,
    ) -> None:
        self.world = world
        self.clock = clock if clock is not None else world.clock
        self.sample_rate = float(sample_rate)
        if isinstance(sensor, SensorModel):
            if sensor.fs != self.sample_rate:
                raise ValueError(f"sensor model runs at {sensor.fs} Hz, simulator at {self.sample_rate} Hz")
            self.model = sensor
        else:
            truth = sensor if sensor is not None else world.truth
            self.model = SensorModel(truth, world, self.sample_rate, seed, constants_seed=constants_seed)
        self.host = host
        self._port = port
        self.in_process = in_process
        self.burst_s = burst_s
        self.latency_s = latency_s
        self.jitter_s = jitter_s
        self._url = ""
        self.faults = faults if faults is not None else FaultPlan()
        self._rng = np.random.default_rng([seed, 7])
        self._server: asyncio.AbstractServer | InProcessListener | None = None
        self._clients: set[asyncio.StreamWriter] = set()
        self._task: asyncio.Task[None] | None = None
        self._t_power_up: float | None = None
        self.frames_emitted = 0  # frames generated since power-up (= next counter value)
        self.frames_sent = 0  # frames handed to at least one client
        self.bytes_lost = 0  # bytes a slow client could not take
        self.connections = 0  # accepted connections so far

    # ------------------------------------------------------------------ lifecycle
    @property
    def url(self) -> str:
        """``socket://HOST:PORT`` (or ``sim://NAME`` in process) once started."""
        if self._url:
            return self._url
        if not self._port:
            raise RuntimeError("IMU simulator not started")
        return f"socket://{self.host}:{self._port}"

    @property
    def port(self) -> int:
        return self._port

    @property
    def t_power_up(self) -> float:
        if self._t_power_up is None:
            raise RuntimeError("IMU simulator not started")
        return self._t_power_up

    def true_time(self, counter: int | np.ndarray) -> float | np.ndarray:
        """Clock time frame ``counter`` refers to (end of its sample interval; emission time)."""
        return self.t_power_up + np.asarray(counter, dtype=np.float64) / self.sample_rate

    async def start(self) -> str:
        """Power up: bind the port and start streaming; returns the URL."""
        if self._task is not None:
            return self.url
        await self._listen()
        self._t_power_up = self.clock.now()
        if self.model.samples == 0:
            # sample c covers [t_pu + (c-1)/fs, t_pu + c/fs): the model's sample 0 starts one period earlier
            self.model.t0 = self._t_power_up - 1.0 / self.sample_rate
        else:
            raise RuntimeError(
                "the sensor model has already generated samples; give the simulator a fresh one"
            )
        self._task = asyncio.create_task(self._stream(), name="imu-sim-stream")
        return self.url

    async def stop(self) -> None:
        """Stop streaming, close every connection and the port; safe to call twice."""
        task, self._task = self._task, None
        if task is not None:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
        self._abort_clients()
        await self._unlisten()

    async def __aenter__(self) -> IMUSimulator:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.stop()

    async def _listen(self) -> None:
        if self.in_process is None:
            self.in_process = is_virtual()  # in process exactly when the loop runs on virtual time
        if self.in_process:
            listener = InProcessListener("imu-sim", self._on_client, name=self._url or None)
            self._server, self._url = listener, listener.url
            return
        server = await asyncio.start_server(self._on_client, self.host, self._port, reuse_address=True)
        self._server = server
        self._port = server.sockets[0].getsockname()[1]

    async def _unlisten(self) -> None:
        server, self._server = self._server, None
        if server is not None:
            server.close()
        if isinstance(server, asyncio.AbstractServer):
            with contextlib.suppress(Exception):
                await server.wait_closed()

    def _abort_clients(self) -> None:
        # abort(), not close(): a broken link loses whatever was in flight
        for w in list(self._clients):
            w.transport.abort()
        self._clients.clear()

    async def _on_client(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        if self.faults.drop_link or self._task is None:
            writer.transport.abort()
            return
        self.connections += 1
        self._clients.add(writer)
        try:
            # The IMU ignores anything sent to it; reading tells us when the client goes away.
            while await reader.read(4096):
                pass
        except (ConnectionError, OSError):
            pass
        finally:
            self._clients.discard(writer)
            writer.transport.abort()

    # ------------------------------------------------------------------ streaming
    def _tick_clock_seconds(self) -> float:
        if is_virtual():
            # bursts, like a USB-serial adapter; under a speed cap (a person watching, the TUI) a burst
            # lasts at most WATCHED_BURST_REAL_S of real time, so the stream still looks live
            speed = getattr(asyncio.get_running_loop(), "speed", None)
            return self.burst_s if speed is None else min(self.burst_s, self.WATCHED_BURST_REAL_S * speed)
        speed = float(getattr(self.clock, "speed", 1.0))
        period_real = 1.0 / self.sample_rate / speed
        if period_real >= self.MIN_TICK_REAL:
            # slow clock: wake when the next frame is due, so it leaves on time as from the real unit
            next_due = self.t_power_up + self.frames_emitted / self.sample_rate + max(0.0, self.faults.reply_delay_s)
            return max(0.0, min(next_due - self.clock.now(), self.MAX_TICK_REAL * speed))
        # fast clock: fixed real-time ticks, each sending every frame that fell due (no spinning)
        return self.MIN_TICK_REAL * speed

    async def _stream(self) -> None:
        try:
            while True:
                await self._apply_link_faults()
                self._emit_due()
                await self.clock.sleep(self._tick_clock_seconds())
        except asyncio.CancelledError:
            raise
        except Exception:  # a simulator bug must not die silently: the driver would only see a stall
            log.exception("IMU simulator stream failed")
            raise

    async def _apply_link_faults(self) -> None:
        if self.faults.drop_link:
            if self._clients:
                self._abort_clients()
            if self._server is not None:
                await self._unlisten()
        elif self._server is None:
            try:
                await self._listen()
            except OSError as exc:  # port taken meanwhile: try again next tick
                log.warning("IMU simulator cannot re-listen on %s: %s", self._port, exc)

    def _emit_due(self) -> None:
        fs = self.sample_rate
        hold = max(0.0, self.faults.reply_delay_s)
        jitter = float(self.faults.extra.get("jitter_s", 0.0))
        if is_virtual():
            hold += self.latency_s
            jitter += self.jitter_s
        if jitter > 0:
            hold += float(self._rng.uniform(0.0, jitter))
        cutoff = self.clock.now() - hold - self.t_power_up
        due = int(np.floor(cutoff * fs + 1e-9)) + 1 - self.frames_emitted  # frames 0..floor(cutoff·fs)
        if due <= 0:
            return
        n = min(due, self.MAX_FRAMES_PER_TICK)
        first = self.frames_emitted
        counts, temps = self.model.generate(n)
        counter = np.arange(first, first + n, dtype=np.int64)
        ticks = np.rint(counter * (TICKS_PER_SECOND / fs)).astype(np.int64)
        self.frames_emitted += n
        if self.faults.stall or not self._clients:
            return  # generated and lost, as on an unread serial line
        data = encode_frames(counter, ticks, counts, temps)
        if self.faults.corrupt_every > 0:
            data = self._corrupt(data, counter)
        for w in list(self._clients):
            if w.transport.is_closing():
                self._clients.discard(w)
                continue
            if w.transport.get_write_buffer_size() > self.MAX_CLIENT_BUFFER:
                self.bytes_lost += len(data)
                continue
            w.write(data)
        self.frames_sent += n

    def _corrupt(self, data: bytes, counter: np.ndarray) -> bytes:
        every = self.faults.corrupt_every
        hit = np.flatnonzero(counter % every == every - 1)
        if hit.size == 0:
            return data
        buf = np.frombuffer(data, np.uint8).copy()
        pos = hit * FRAME_SIZE + self._rng.integers(0, FRAME_SIZE, hit.size)
        buf[pos] ^= self._rng.integers(1, 256, hit.size).astype(np.uint8)  # never 0: always a real change
        return buf.tobytes()


def simulate(world: World, slot: SimSlot, options: Mapping[str, Any]) -> IMUSimulator:
    """The IMU50 of a simulated rig (``options``: ``sample_rate``, ``burst_s``)."""
    return IMUSimulator(world, slot.truth, slot.clock, host=slot.host, port=slot.port, seed=slot.seed,
                        constants_seed=slot.constants_seed, in_process=slot.in_process, **options)

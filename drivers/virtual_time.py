"""Virtual time for in-process simulation: an asyncio event loop whose clock only moves when idle.

A simulated run is a discrete-event simulation. The loop's own ``time()`` is the simulated time, so
every timeout (ours, pymodbus', asyncio's) is in simulated seconds. Time advances only when every
task is waiting: when the loop would block in its selector with nothing ready, it jumps straight to
the next timer instead of sleeping. Bytes between the drivers and the in-process simulators travel
over socketpairs (see :mod:`drivers.inproc`), which the kernel delivers inside the ``send`` call,
so the selector's zero-timeout poll sees them before the loop can call itself idle.

Work handed to a thread (``run_in_executor``, ``asyncio.to_thread``) holds the clock: while any such
job runs, the loop waits for it in real time and does not jump, so the rig cannot race ahead of an
analysis or a file write.

``speed`` caps the ratio of simulated to real time (for a person watching): the loop then sleeps in
real time before a jump that would run ahead. ``None`` runs as fast as the machine allows.

Prior art: ``looptime`` (a pytest plugin) patches a running loop's ``time()`` and selector the same
way. We write our own, about a hundred lines, because we need it outside pytest (``rig run --sim``,
the TUI, benchmarks), with a speed cap and with executor jobs holding the clock, which looptime
does not do.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import selectors
import time
from collections.abc import Callable, Coroutine
from typing import Any, TypeVar, TypeVarTuple

T = TypeVar("T")
Ts = TypeVarTuple("Ts")

#: a capped loop that falls this far behind real time forgets the debt instead of racing to catch up
_MAX_LAG_REAL_S = 0.5
#: the slowest speed cap: 100 s of real time per simulated second, so a one-minute procedure takes
#: under two hours to watch; at 1e-300 a simulated second would outlast the universe
MIN_SPEED = 0.01


class _VirtualSelector(selectors.BaseSelector):
    """Wraps the real selector: polls without blocking, and turns idle waits into time jumps."""

    def __init__(self, real: selectors.BaseSelector, loop: VirtualTimeLoop) -> None:
        self._real = real
        self._loop = loop

    # the loop registers file descriptors through these; they go to the real selector
    def register(self, fileobj: Any, events: int, data: Any = None) -> selectors.SelectorKey:
        return self._real.register(fileobj, events, data)

    def unregister(self, fileobj: Any) -> selectors.SelectorKey:
        return self._real.unregister(fileobj)

    def modify(self, fileobj: Any, events: int, data: Any = None) -> selectors.SelectorKey:
        return self._real.modify(fileobj, events, data)

    def get_key(self, fileobj: Any) -> selectors.SelectorKey:
        return self._real.get_key(fileobj)

    def get_map(self) -> Any:
        return self._real.get_map()

    def close(self) -> None:
        self._real.close()

    def select(self, timeout: float | None = None) -> list[tuple[selectors.SelectorKey, int]]:
        events = self._real.select(0)
        if events or timeout == 0:
            return events
        loop = self._loop
        if loop.held:
            # a thread is working for us: wait for it in real time, the clock stands still
            return self._real.select(timeout if timeout is None else min(timeout, 0.05))
        if timeout is None:
            # nothing scheduled at all: only the outside world (a signal, a thread) can wake us
            return self._real.select(None)
        return loop._jump(timeout, self._real)


class VirtualTimeLoop(asyncio.SelectorEventLoop):
    """A selector event loop on virtual time (see the module docstring)."""

    def __init__(self, speed: float | None = None, start: float = 0.0) -> None:
        super().__init__(selectors.DefaultSelector())
        if speed is not None and not speed >= MIN_SPEED:
            self.close()
            raise ValueError(f"speed must be at least {MIN_SPEED:g} (or None for as fast as possible), got {speed!r}")
        self._selector = _VirtualSelector(self._selector, self)  # type: ignore[has-type]
        self._virtual = float(start)
        self.speed = speed
        self._held = 0
        self._anchor_real = time.monotonic()
        self._anchor_virtual = self._virtual
        self.jumps = 0  # how many times the clock moved on an idle loop (for benchmarks and tests)

    def time(self) -> float:
        return self._virtual

    @property
    def held(self) -> bool:
        """True while work handed to a thread is running (the clock is held)."""
        return self._held > 0

    def _jump(self, timeout: float, real: selectors.BaseSelector) -> list[tuple[selectors.SelectorKey, int]]:
        target = self._virtual + timeout
        events: list[tuple[selectors.SelectorKey, int]] = []
        if self.speed is not None:
            now = time.monotonic()
            allowed = self._anchor_virtual + (now - self._anchor_real) * self.speed
            if allowed > target + _MAX_LAG_REAL_S * self.speed:
                # we fell behind (the machine was busy): re-anchor rather than burst to catch up
                self._anchor_real, self._anchor_virtual = now, self._virtual
                allowed = self._virtual
            if allowed < target:
                events = real.select((target - allowed) / self.speed)
                now = time.monotonic()
                allowed = self._anchor_virtual + (now - self._anchor_real) * self.speed
                target = min(target, max(allowed, self._virtual))
        self._virtual = max(self._virtual, target)
        self.jumps += 1
        return events

    def run_in_executor(
        self, executor: concurrent.futures.Executor | None, func: Callable[[*Ts], T], *args: *Ts
    ) -> asyncio.Future[T]:
        fut = super().run_in_executor(executor, func, *args)
        self._held += 1

        def release(_: asyncio.Future[T]) -> None:
            self._held -= 1

        fut.add_done_callback(release)
        return fut

    def hold(self, future: concurrent.futures.Future[Any]) -> None:
        """Hold the clock until ``future`` (work done in a thread we did not start) is done."""
        self._held += 1
        future.add_done_callback(lambda _: self.call_soon_threadsafe(self._release))

    def _release(self) -> None:
        self._held -= 1


def is_virtual(loop: asyncio.AbstractEventLoop | None = None) -> bool:
    """True when ``loop`` (default: the running loop) runs on virtual time."""
    if loop is None:
        try:
            loop = asyncio.get_running_loop()
        except RuntimeError:
            return False
    return isinstance(loop, VirtualTimeLoop)


def run_virtual(main: Coroutine[Any, Any, T], *, speed: float | None = None, debug: bool | None = None) -> T:
    """Like :func:`asyncio.run`, on a :class:`VirtualTimeLoop`."""
    with asyncio.Runner(debug=debug, loop_factory=lambda: VirtualTimeLoop(speed=speed)) as runner:
        return runner.run(main)


async def offload(func: Callable[..., T], *args: Any) -> T:
    """Run blocking work ``func(*args)`` without stalling the rig.

    On a real loop it goes to a worker thread, so the instruments keep being served meanwhile. On a
    virtual-time loop it runs inline: the clock would stand still for it anyway, and a thread's
    completion would land among the loop's other events at a moment that depends on the machine's
    load, which changes the order of same-instant events (and so the simulated world) from run to run.
    """
    if is_virtual():
        await asyncio.sleep(0)  # a cancellation point, as the thread hand-over is
        return func(*args)
    return await asyncio.to_thread(func, *args)

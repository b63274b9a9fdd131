"""Confirming that an instrument shows the state it was told, by reading it back for a while.

A command that was sent is not a heater that is off: the write can be lost with the link, and a
controller can ignore it. Each kind's ``safe_state()`` sends its safe command and then reads the
state back with :func:`settled`, and tells what it read (:class:`ReadBack`); the engine's one path to
a safe state (teardown and interlock trips alike), which journals it, is :mod:`rig.engine.safe_state`.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from drivers.clock import Clock


COMMAND_TIMEOUT_S = 10.0  # loop seconds for one safe command (asyncio.timeout, not wait_for: 3.11 cancels)
SETTLE_S = 5.0  # clock seconds a controller or table may take to show the state it was told
POLL_S = 0.5
MIN_READS = 3


@dataclass(frozen=True)
class ReadBack:
    """What reading a safe state back showed.

    ``confirmed``: the instrument shows the safe state. ``reading``: what was read back (``stopped,
    output 0 %``), None when nothing could be read; ``failure``: why the command or the read failed.
    """

    confirmed: bool
    reading: str | None = None
    failure: str | None = None

    @property
    def problem(self) -> str | None:
        """What stands in the way of the safe state, for the operator; None when confirmed."""
        if self.confirmed:
            return None
        return self.failure or f"read back {self.reading}"


async def settled(clock: Clock, read: Callable[[], Awaitable[ReadBack]]) -> ReadBack:
    """Poll ``read()`` until it confirms, for up to :data:`SETTLE_S` clock seconds; the last read.

    At least :data:`MIN_READS` reads: one round trip can outlast the window (a slow link), and the
    first read after the command may still show the state before it (the controller updates on its
    next cycle).
    """
    deadline = clock.now() + SETTLE_S
    reads = 0
    while True:
        back = await read()
        reads += 1
        if back.confirmed or (clock.now() >= deadline and reads >= MIN_READS):
            return back
        await clock.sleep(POLL_S)

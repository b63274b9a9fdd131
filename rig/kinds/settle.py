"""Confirming that an instrument shows the state it was told, by reading it back for a while.

A command that was sent is not a heater that is off: the write can be lost with the link, and a
controller can ignore it. Each kind's ``safe_state()`` sends its safe command and then reads the
state back with :func:`settled`; the engine's retry of an unconfirmed safe state is
:mod:`rig.engine.safe_state`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from drivers.clock import Clock


COMMAND_TIMEOUT_S = 10.0  # loop seconds for one safe command (asyncio.timeout, not wait_for: 3.11 cancels)
SETTLE_S = 5.0  # clock seconds a controller or table may take to show the state it was told
POLL_S = 0.5
MIN_READS = 3


async def settled(clock: Clock, read: Any) -> str | None:
    """Poll ``read()`` (None = confirmed, else what it read) for up to :data:`SETTLE_S` clock seconds.

    At least :data:`MIN_READS` reads: one round trip can outlast the window (a slow link), and the
    first read after the command may still show the state before it (the controller updates on its
    next cycle).
    """
    deadline = clock.now() + SETTLE_S
    reads = 0
    while True:
        problem = await read()
        reads += 1
        if problem is None or (clock.now() >= deadline and reads >= MIN_READS):
            return problem
        await clock.sleep(POLL_S)

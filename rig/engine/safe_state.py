"""Confirming a safe state by reading it back, and retrying one that could not be confirmed.

A command that was sent is not a heater that is off: the write can be lost with the link, and a
controller can ignore it. Each kind's ``safe_state()`` (rig/kinds/) sends its safe command and then
reads the state back with :func:`settled`; it returns None when the instrument confirms it, or what
stands in the way. A safe state that must not be given up on (the heater) is retried by
:func:`keep_safe`, with a growing pause, until the run closes its links (:data:`UNSAFE_GRACE_S`
after the procedure ended, or sooner if confirmed).
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from drivers.clock import (
        Clock,  # the kinds import the settle constants; the journal (and its events) only when a run writes
    )
    from rig.engine.journal import Journal

COMMAND_TIMEOUT_S = 10.0  # loop seconds for one safe command (asyncio.timeout, not wait_for: 3.11 cancels)
SETTLE_S = 5.0  # clock seconds a controller or table may take to show the state it was told
POLL_S = 0.5
MIN_READS = 3
RETRY_PAUSES_S = (1.0, 2.0, 5.0, 10.0, 30.0)  # clock seconds between heater-off retries, then every 30 s
UNSAFE_GRACE_S = 60.0  # clock seconds of retries a run gives an unconfirmed heater before closing its links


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


async def keep_safe(
    confirm: Callable[[Any, Clock], Awaitable[str | None]],
    driver: Any,
    clock: Clock,
    journal: Journal,
    *,
    instrument: str,
    action: str,
    unknown: str,
) -> None:
    """Retry ``confirm`` until it succeeds (or this task is cancelled as the process ends)."""
    attempt = 0
    while True:
        await clock.sleep(RETRY_PAUSES_S[min(attempt, len(RETRY_PAUSES_S) - 1)])
        attempt += 1
        problem = await confirm(driver, clock)
        if problem is None:
            journal.write("safe_state", instrument=instrument, action=action, confirmed=True,
                          retry=attempt)
            return
        journal.write("error", message=f"{unknown}: {action.replace('_', ' ')} retry {attempt}: {problem}")

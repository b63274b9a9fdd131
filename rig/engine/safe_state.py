"""Retrying a safe state that could not be confirmed.

Each kind's ``safe_state()`` (rig/kinds/) sends its safe command and reads the state back with
:func:`rig.kinds.settle.settled`; it returns None when the instrument confirms it, or what stands in
the way. A safe state that must not be given up on (the heater) is retried by :func:`keep_safe`,
with a growing pause, until the run closes its links (:data:`UNSAFE_GRACE_S` after the procedure
ended, or sooner if confirmed).
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from typing import TYPE_CHECKING, Any

from rig.kinds.settle import COMMAND_TIMEOUT_S, MIN_READS, POLL_S, SETTLE_S, settled

if TYPE_CHECKING:  # the journal (and its events) only when a run writes
    from drivers.clock import Clock
    from rig.engine.journal import Journal

RETRY_PAUSES_S = (1.0, 2.0, 5.0, 10.0, 30.0)  # clock seconds between heater-off retries, then every 30 s
UNSAFE_GRACE_S = 60.0  # clock seconds of retries a run gives an unconfirmed heater before closing its links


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

__all__ = ["COMMAND_TIMEOUT_S", "MIN_READS", "POLL_S", "RETRY_PAUSES_S", "SETTLE_S", "UNSAFE_GRACE_S", "keep_safe",
           "settled"]

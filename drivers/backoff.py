"""Retrying a connection with exponential backoff on the injected clock (one implementation for all
drivers: the serial transports, the Modbus client and the multimeter's reader)."""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from typing import TypeVar

from drivers.base import InstrumentLinkLost
from drivers.clock import Clock
from drivers.link import LinkStatus

T = TypeVar("T")


async def retry_with_backoff(
    attempt: Callable[[], Awaitable[T]],
    clock: Clock,
    *,
    attempts: int | None = 6,
    first_delay: float = 0.2,
    max_delay: float = 5.0,
    link: LinkStatus | None = None,
) -> T:
    """``await attempt()`` until it does not raise :class:`InstrumentLinkLost`, waiting first_delay, 2x,
    4x ... up to max_delay (clock seconds) between tries; after ``attempts`` tries (None: forever) the last
    failure is raised. ``link`` is told of the failure and of the success that ends it."""
    delay = first_delay
    tries = 0
    while True:
        try:
            result = await attempt()
        except InstrumentLinkLost as exc:
            if link is not None:
                link.lost(exc.detail)
            tries += 1
            if attempts is not None and tries >= attempts:
                raise
        else:
            if link is not None:
                link.restored()
            return result
        await clock.sleep(delay)
        delay = min(max_delay, delay * 2)

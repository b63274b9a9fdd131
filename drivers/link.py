"""When an instrument's link is down, and who is told: each driver that reconnects keeps a
:class:`LinkStatus`, so a run can journal its outages (the drivers know nothing of the journal).

A driver reconnects with back-off (:mod:`drivers.backoff`); an outage that the back-off bridges never
reaches the caller as an error, so without this it showed only in the library's log.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from drivers.clock import Clock


@dataclass(frozen=True)
class LinkChange:
    """An instrument's link went down (``up`` False, with the ``reason``) or came back after ``down_s``."""

    instrument: str
    url: str
    up: bool
    at: float  # clock time of the change
    reason: str = ""
    down_s: float = 0.0


LinkListener = Callable[[LinkChange], None]


class LinkStatus:
    """One instrument's link: down since when, and the listeners of its changes."""

    def __init__(self, instrument: str, url: str, clock: Clock) -> None:
        self.instrument, self.url, self.clock = instrument, url, clock
        self.down_since: float | None = None
        self.outages = 0
        self._listeners: list[LinkListener] = []

    def subscribe(self, listener: LinkListener) -> Callable[[], None]:
        """Call ``listener`` at every change from now on; returns the function that stops it."""
        self._listeners.append(listener)
        return lambda: self._listeners.remove(listener) if listener in self._listeners else None

    def lost(self, reason: str) -> None:
        """The link failed; only the first failure of an outage counts (the reconnect's own are its echo)."""
        if self.down_since is not None:
            return
        self.down_since = self.clock.now()
        self.outages += 1
        self._tell(LinkChange(self.instrument, self.url, False, self.down_since, reason=reason))

    def restored(self) -> None:
        """The link works again (a no-op when it was not down)."""
        if self.down_since is None:
            return
        now = self.clock.now()
        down_s, self.down_since = now - self.down_since, None
        self._tell(LinkChange(self.instrument, self.url, True, now, down_s=down_s))

    def _tell(self, change: LinkChange) -> None:
        for listener in list(self._listeners):
            listener(change)


__all__ = ["LinkChange", "LinkListener", "LinkStatus"]

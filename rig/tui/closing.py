"""Handlers that may run after the app has taken its widgets down.

Textual delivers the messages still queued for the app (a tab switch, a row highlight, an event the
engine thread posted) after ``App._shutdown`` has removed the screen's widgets. A handler that queries
a widget then raises ``NoMatches`` and the app fails on closing, which a loaded machine makes likely.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from typing import Any, TypeVar

from textual.app import App
from textual.css.query import NoMatches

F = TypeVar("F", bound=Callable[..., Any])

#: a widget every screen of the app is built around: when it is gone, so is everything a handler shows
ROOT_WIDGET = "#tabs"


def _tree_is_gone(app: App[Any]) -> bool:
    try:
        return not app.query(ROOT_WIDGET)
    except Exception:  # noqa: BLE001 - no screen at all: the app is past its widgets
        return True


def while_shown(fn: F) -> F:
    """Run ``fn``; if it finds a widget missing because the app's widgets are gone, drop its work.

    A widget missing while the tree is still there is a bug and still raises.
    """
    if inspect.iscoroutinefunction(fn):
        @functools.wraps(fn)
        async def run_async(self: App[Any], *args: Any, **kwargs: Any) -> Any:
            try:
                return await fn(self, *args, **kwargs)
            except NoMatches:
                if _tree_is_gone(self):
                    return None
                raise
        return run_async  # type: ignore[return-value]

    @functools.wraps(fn)
    def run(self: App[Any], *args: Any, **kwargs: Any) -> Any:
        try:
            return fn(self, *args, **kwargs)
        except NoMatches:
            if _tree_is_gone(self):
                return None
            raise
    return run  # type: ignore[return-value]

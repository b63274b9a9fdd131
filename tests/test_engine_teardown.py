"""Teardown never waits forever on a task that swallows its cancel (as some library retry loops do)."""

from __future__ import annotations

import asyncio

from rig.engine.teardown import stop_tasks


def test_stop_tasks_gives_up_on_a_task_that_ignores_cancel():
    problems: list[str] = []

    async def stubborn() -> None:
        try:
            await asyncio.sleep(10)
        except asyncio.CancelledError:
            pass  # swallows the first cancel...
        await asyncio.sleep(10)  # ...and goes on waiting (a later cancel ends it)

    async def polite() -> None:
        await asyncio.sleep(10)

    async def go() -> None:
        a = asyncio.create_task(stubborn(), name="stubborn")
        b = asyncio.create_task(polite(), name="polite")
        await asyncio.sleep(0)
        problems.extend(await stop_tasks([a, b], timeout=0.2))
        assert b.cancelled() and not a.done()
        a.cancel()

    asyncio.run(go())
    # returned for the journal, which the teardown writes once the rig is safe
    assert problems == ["did not stop in time: stubborn"]

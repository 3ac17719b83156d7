"""The pool's idle workers: handed out by priority, never lost to a task that gives up."""

from __future__ import annotations

import asyncio
from typing import Any

from mlncla.service.pool import _Idle


def test_idle_workers_go_to_the_most_urgent_waiter_first() -> None:
    async def scenario() -> list[tuple[str, Any]]:
        idle = _Idle()
        served: list[tuple[str, Any]] = []

        async def wait(name: str, priority: int) -> None:
            served.append((name, await idle.get(priority)))

        tasks = [
            asyncio.ensure_future(wait(name, priority))
            for name, priority in [("query", 2), ("step", 1), ("query2", 2), ("decode", 0)]
        ]
        await asyncio.sleep(0)
        for worker in ["w1", "w2", "w3", "w4"]:
            idle.put(worker)  # type: ignore[arg-type]
            await asyncio.sleep(0)
        await asyncio.gather(*tasks)
        return served

    assert asyncio.run(scenario()) == [
        ("decode", "w1"),
        ("step", "w2"),
        ("query", "w3"),
        ("query2", "w4"),
    ]


def test_a_waiter_that_gives_up_loses_no_worker() -> None:
    async def scenario() -> tuple[int, Any]:
        idle = _Idle()
        gives_up = asyncio.ensure_future(idle.get(2))
        await asyncio.sleep(0)
        idle.put("w1")  # type: ignore[arg-type]
        gives_up.cancel()  # handed over, but cancelled before it could run
        await asyncio.gather(gives_up, return_exceptions=True)
        assert gives_up.cancelled()
        late = asyncio.ensure_future(idle.get(2))
        stale = asyncio.ensure_future(idle.get(2))
        await asyncio.sleep(0)
        stale.cancel()
        await asyncio.gather(stale, return_exceptions=True)
        return len(idle), await late

    assert asyncio.run(scenario()) == (0, "w1")

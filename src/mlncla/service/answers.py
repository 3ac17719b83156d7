"""The query-answer cache: deterministic answers per question, and one computation per
question at a time."""

from __future__ import annotations

import asyncio
from collections import OrderedDict
from collections.abc import Awaitable, Callable
from typing import Any

from mlncla.service.calls import Call
from mlncla.service.schemas import QueryResponse

__all__ = ["Answers"]


class Answers:
    """Deterministic answers, per question (step, evidence, options): the same question
    asked while it is being computed waits for that answer instead of computing it too."""

    def __init__(self, size: int) -> None:
        self.size = size
        self._cache: OrderedDict[tuple[Any, ...], QueryResponse] = OrderedDict()
        self._computing: dict[tuple[Any, ...], tuple[asyncio.Lock, list[None]]] = {}

    def _hit(self, key: tuple[Any, ...]) -> QueryResponse | None:
        hit = self._cache.get(key)
        if hit is None:
            return None
        self._cache.move_to_end(key)
        return hit.model_copy(update={"cached": True})

    async def answer(
        self,
        key: tuple[Any, ...],
        call: Call,
        compute: Callable[[], Awaitable[QueryResponse]],
        *,
        deterministic: bool,
    ) -> QueryResponse:
        """The answer to the question ``key``: from the cache (marked ``cached``), from the same
        question being computed by another request, or by ``compute``.

        Only ``deterministic`` questions are cached or shared, and an answer is kept only if it is
        exact or was sampled with a given seed (the key's last entry)."""
        hit = self._hit(key)
        if hit is not None:
            return hit
        if not self.size or not deterministic:  # nothing to wait for: it would not be kept
            return await compute()
        lock, users = self._computing.setdefault(key, (asyncio.Lock(), []))
        users.append(None)
        try:
            async with call.holding(lock):
                hit = self._hit(key)  # computed by the query this one waited for
                if hit is not None:
                    return hit
                answer = await compute()
                if self.size and (answer.exact or key[-1] is not None):  # key[-1]: the seed
                    self._cache[key] = answer
                    while len(self._cache) > self.size:
                        self._cache.popitem(last=False)
                return answer
        finally:
            users.pop()
            if not users:
                del self._computing[key]

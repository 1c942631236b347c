"""Pre-serialised JSON answers of hot GET routes, valid while the store has not changed.

A route names the store topic its answer is built from (``"recordings"``, ``"run:<id>"``) and a
key (its query). :meth:`ResponseCache.get` serves the stored bytes while the topic's generation
is the one they were built under; otherwise it builds them again, in a worker thread so the
event loop is never held by SQLite or JSON work. A hit costs a dictionary lookup: no thread
hop, no pydantic validation, no JSON encoding.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Annotated

from fastapi import Depends, Request
from starlette.concurrency import run_in_threadpool
from starlette.responses import Response

from server.store import Store

__all__ = ["ResponseCache", "CacheDep", "json_response"]

_JSON = "application/json"


def json_response(body: bytes) -> Response:
    """An HTTP 200 answer with a JSON body that is already encoded."""
    return Response(content=body, media_type=_JSON)


class ResponseCache:
    """JSON bodies keyed by (topic, key), each tagged with the topic's generation.

    Args:
        store: the store whose generations tell when an answer is stale.
        size: most answers kept (least recently used ones go first).
    """

    def __init__(self, store: Store, size: int = 256) -> None:
        self.store = store
        self.size = size
        self._items: OrderedDict[tuple[str, Hashable], tuple[int, bytes]] = OrderedDict()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    async def get(self, topic: str, key: Hashable, build: Callable[[], bytes]) -> Response:
        """The cached answer of ``(topic, key)``, built by ``build()`` when missing or stale.

        Args:
            topic: the store topic the answer is made of.
            key: what else the answer depends on (filters, page).
            build: makes the JSON body from the store; runs in a worker thread. Exceptions it
                raises (``NotFound``, ...) propagate and nothing is cached.
        """
        generation = self.store.generation(topic)  # before the data is read (see Store)
        item = self._items.get((topic, key))
        if item is not None and item[0] == generation:
            self.hits += 1
            return json_response(item[1])
        body = await run_in_threadpool(build)
        self.misses += 1
        with self._lock:
            self._items[(topic, key)] = (generation, body)
            self._items.move_to_end((topic, key))
            while len(self._items) > self.size:
                self._items.popitem(last=False)
        return json_response(body)


async def _cache(request: Request) -> ResponseCache:
    return request.app.state.response_cache


CacheDep = Annotated[ResponseCache, Depends(_cache)]
"""The app's response cache, as a route argument (async: no worker thread is used for it)."""

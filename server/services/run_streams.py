"""Following runs as Server-Sent Events: one broadcaster per run, streams served from memory.

Every client that follows a run (``GET /api/runs/{id}/events``) reads the same broadcaster:
the first client of a run makes it (one store read of the run and its last :data:`WINDOW`
events, in a worker thread), the last one to leave drops it. The broadcaster hears the runner's
updates on the dispatcher thread and hands them to the event loop in batches (at most one
hand-over per :data:`COALESCE_S`), encodes each progress event once, keeps the last
:data:`WINDOW` of them and wakes its streams once per batch, :data:`WAKE_GROUP` of them
per turn of the event loop (so that other requests are read between groups). A stream behind
the window (a client resuming from an early ``Last-Event-ID``, or the history of a long run)
reads it in pages of :data:`PAGE` events, read and encoded in a worker thread and shared by
the streams at the same place (a few recent pages are kept), then joins the live window. So
the event loop never waits on SQLite, memory per run is bounded by the window and the pages
kept whatever the run's length, and N clients of a run cost N writes per batch, not N store
reads per event.

At most ``Settings.max_open_streams`` streams are open at once; one more gets
:class:`TooManyStreams` (HTTP 429) before it starts. An idle stream sends a comment every
:data:`KEEPALIVE_S` seconds.
"""

from __future__ import annotations

import asyncio
import itertools
import json
import threading
import time
from collections import deque
from collections.abc import AsyncGenerator, AsyncIterator, Callable

from fastapi.sse import format_sse_event
from starlette.concurrency import run_in_threadpool

from core.errors import ApprenticeError
from core.jsonsafe import jsonable
from server.runs import TERMINAL, RunUpdate
from server.services import runs
from server.services.context import Context
from server.store import RunEvent

__all__ = ["RunStreams", "TooManyStreams", "WINDOW", "PAGE", "COALESCE_S", "KEEPALIVE_S",
           "WAKE_GROUP"]

WINDOW = 1024  # progress events a broadcaster keeps in memory
PAGE = 1000  # events a stream behind the window reads from the store at once
COALESCE_S = 0.25  # [s] updates arriving within this are handed to the loop together
KEEPALIVE_S = 15.0  # [s] an idle stream sends a comment this often
PAGES_KEPT = 4  # history pages a broadcaster keeps for the streams that read them
WAKE_GROUP = 16  # streams woken in one turn of the event loop
_KEEPALIVE = format_sse_event(comment="keepalive")


class TooManyStreams(ApprenticeError):
    """As many event streams are open as the server allows (HTTP 429)."""


def encode_progress(event: RunEvent) -> bytes:
    """One ``progress`` event on the wire: id = its sequence number, data = step + metrics."""
    data = json.dumps(jsonable({"step": event.step, **event.metrics}))
    return format_sse_event(data_str=data, event="progress", id=str(event.seq))


def encode_end(status: str, error: str | None, events: int) -> bytes:
    """The ``end`` event: the final status, its error, the last event id sent."""
    data = json.dumps({"status": status, "error": error, "events": events})
    return format_sse_event(data_str=data, event="end")


class _Broadcaster:
    """The live state of one followed run (touched on the event loop only, but ``hear``)."""

    def __init__(self, run_id: str, loop: asyncio.AbstractEventLoop) -> None:
        self.run_id = run_id
        self.loop = loop
        self.tail: deque[tuple[int, bytes]] = deque(maxlen=WINDOW)
        self.last_seq = 0
        self.final: tuple[str, str | None] | None = None
        self._waiters: list[asyncio.Future[None]] = []
        self.users = 0
        self.ready: asyncio.Future[None] = loop.create_future()
        self.unsubscribe: Callable[[], None] = lambda: None
        self.pages: dict[int, asyncio.Future[tuple[bytes, int]]] = {}
        self._chunks: dict[int, tuple[bytes, int]] = {}  # after(seen) of this batch, shared
        self._ticker: asyncio.TimerHandle | None = None
        self._heard: list[RunUpdate] = []
        self._lock = threading.Lock()
        self._scheduled = False

    def hear(self, update: RunUpdate) -> None:
        """A runner update (dispatcher thread): keep it, hand the batch over soon."""
        if update.run_id != self.run_id:
            return
        with self._lock:
            self._heard.append(update)
            if self._scheduled:
                return
            self._scheduled = True
        try:
            self.loop.call_soon_threadsafe(self.loop.call_later, COALESCE_S, self._flush)
        except RuntimeError:  # the loop is closed: the server is stopping
            pass

    def load(self, recent: list[tuple[int, bytes]], last_seq: int,
             final: tuple[str, str | None] | None) -> None:
        """What the store held when the broadcaster was made (after it subscribed)."""
        if last_seq > self.last_seq:
            self.tail.clear()
            self.tail.extend(recent)
            self.last_seq = last_seq
        self.final = self.final or final

    def _flush(self) -> None:
        with self._lock:
            heard, self._heard, self._scheduled = self._heard, [], False
        for update in heard:
            self._apply(update)
        self._wake()

    def changed(self) -> asyncio.Future[None]:
        """A future that the next batch (or keepalive tick) completes."""
        waiter = self.loop.create_future()
        self._waiters.append(waiter)
        return waiter

    def _wake(self) -> None:
        """Wake every stream of this run (new events, or the keepalive tick)."""
        self._chunks.clear()
        waiters, self._waiters = self._waiters, []
        self._wake_group(waiters, 0)

    def _wake_group(self, waiters: list[asyncio.Future[None]], first: int) -> None:
        """Wake :data:`WAKE_GROUP` streams, the next group on the loop's next turn.

        Woken all at once, a run's streams would write their chunks in one turn of the loop
        and every other request would wait behind all of them; in groups, the loop reads its
        sockets between groups, so a request waits for one group's writes at most.
        """
        for waiter in waiters[first:first + WAKE_GROUP]:
            if not waiter.done():
                waiter.set_result(None)
        if first + WAKE_GROUP < len(waiters):
            self.loop.call_soon(self._wake_group, waiters, first + WAKE_GROUP)

    def start_ticking(self) -> None:
        """Wake the streams every :data:`KEEPALIVE_S` too, so an idle one can send a comment."""
        self._wake()
        self._ticker = self.loop.call_later(KEEPALIVE_S, self.start_ticking)

    def stop_ticking(self) -> None:
        """Stop the keepalive tick (the last stream has left)."""
        if self._ticker is not None:
            self._ticker.cancel()
            self._ticker = None

    def _apply(self, update: RunUpdate) -> None:
        if update.event is not None and update.event.seq > self.last_seq:
            if update.event.seq != self.last_seq + 1:
                self.tail.clear()  # the window holds consecutive events only
            self.tail.append((update.event.seq, encode_progress(update.event)))
            self.last_seq = update.event.seq
        if update.run is not None and update.run.status in TERMINAL:
            self.final = (update.run.status, update.run.error)

    def after(self, seen: int) -> tuple[bytes, int] | None:
        """The window's events after ``seen`` as one chunk and the last id, if it has them.

        Streams at the same place share the chunk until the next batch.
        """
        if not self.tail or seen >= self.last_seq or seen < self.tail[0][0] - 1:
            return None
        found = self._chunks.get(seen)
        if found is None:
            first = seen - self.tail[0][0] + 1
            found = self._chunks[seen] = (
                b"".join(data for _, data in itertools.islice(self.tail, first, None)),
                self.last_seq)
        return found


class RunStreams:
    """The event streams of every followed run, with a bound on how many are open.

    Args:
        ctx: the server (its store and runner).
        max_open: streams open at once (``Settings.max_open_streams``).
    """

    def __init__(self, ctx: Context, max_open: int) -> None:
        self.ctx = ctx
        self.max_open = max_open
        self.open_count = 0
        self._runs: dict[str, _Broadcaster] = {}
        self._lock = threading.Lock()

    async def open(self, run_id: str, after: int = 0) -> AsyncIterator[bytes]:
        """A stream of a run's events after ``after``, then its ``end`` event.

        Raises (before the first byte):
            TooManyStreams: ``max_open`` streams are open.
            NotFound: no such run.
        """
        with self._lock:
            if self.open_count >= self.max_open:
                raise TooManyStreams(
                    f"{self.open_count} event streams are open (max_open_streams="
                    f"{self.max_open}); close one, or poll GET /api/runs/{run_id}")
            self.open_count += 1
        try:
            broadcaster = await self._join(run_id)
        except BaseException:
            self._close(None)
            raise
        return _Stream(self, broadcaster, after)

    async def _join(self, run_id: str) -> _Broadcaster:
        with self._lock:
            b = self._runs.get(run_id)
            made = b is None
            if b is None:
                b = self._runs[run_id] = _Broadcaster(run_id, asyncio.get_running_loop())
            b.users += 1
        if made:
            try:
                await self._load(b)
            except BaseException as exc:
                self._leave(b)
                b.ready.set_exception(exc)
                b.ready.exception()  # retrieved: the waiters below re-raise it
                raise
            b.ready.set_result(None)
            return b
        try:
            await asyncio.shield(b.ready)
        except BaseException:
            self._leave(b)
            raise
        return b

    async def _load(self, b: _Broadcaster) -> None:
        b.unsubscribe = runs.subscribe(self.ctx, b.hear)  # before the read: nothing is missed
        b.start_ticking()

        def read() -> tuple[list[tuple[int, bytes]], int, tuple[str, str | None] | None]:
            # Status first: progress is stored before a final status, so once the status read
            # here is final, the events counted next are all there will be.
            row = runs.get_run(self.ctx, b.run_id)
            count, _ = runs.event_summary(self.ctx, b.run_id)
            recent = runs.events(self.ctx, b.run_id, max(count - WINDOW, 0), WINDOW)
            recent = [e for e in recent if e.seq <= count]
            final = (row.status, row.error) if row.status in TERMINAL else None
            return [(e.seq, encode_progress(e)) for e in recent], count, final

        b.load(*await run_in_threadpool(read))

    async def _page(self, b: _Broadcaster, seen: int) -> tuple[bytes, int]:
        """The encoded events after ``seen`` (one page) and the last id; shared, kept a while."""
        page = b.pages.get(seen)
        if page is None:
            page = b.pages[seen] = asyncio.get_running_loop().create_future()
            while len(b.pages) > PAGES_KEPT:
                b.pages.pop(next(iter(b.pages)))

            def read() -> tuple[bytes, int]:
                events = runs.events(self.ctx, b.run_id, seen, PAGE)
                return b"".join(encode_progress(e) for e in events), (
                    events[-1].seq if events else seen)

            try:
                page.set_result(await run_in_threadpool(read))
            except BaseException as exc:
                b.pages.pop(seen, None)
                page.set_exception(exc)
                page.exception()
                raise
        return await asyncio.shield(page)

    def _leave(self, b: _Broadcaster) -> None:
        with self._lock:
            b.users -= 1
            last = b.users == 0 and self._runs.get(b.run_id) is b
            if last:
                del self._runs[b.run_id]
        if last:
            b.unsubscribe()
            b.stop_ticking()

    def _close(self, b: _Broadcaster | None) -> None:
        with self._lock:
            self.open_count -= 1
        if b is not None:
            self._leave(b)

    async def follow(self, b: _Broadcaster, seen: int) -> AsyncGenerator[bytes, None]:
        """The bytes of one stream: the history from the store, the window, then ``end``."""
        while True:
            if seen < b.last_seq and b.after(seen) is None:
                chunk, last = await self._page(b, seen)
                if last > seen:
                    seen = last
                    yield chunk
                    continue
            live = b.after(seen)
            if live is not None:
                chunk, seen = live
                yield chunk
                continue
            if b.final is not None and seen >= b.last_seq:
                yield encode_end(*b.final, max(seen, b.last_seq))
                return
            quiet_since = time.monotonic()
            await b.changed()  # a batch, or the keepalive tick
            if time.monotonic() - quiet_since >= KEEPALIVE_S * 0.99:
                yield _KEEPALIVE


class _Stream:
    """One open stream: :meth:`RunStreams.follow`, its slot given back however it ends.

    Finished, the client gone, or never started (the object is dropped): the slot comes back.
    """

    def __init__(self, hub: RunStreams, b: _Broadcaster, after: int) -> None:
        self._hub, self._b = hub, b
        self._body = hub.follow(b, after)
        self._closed = False

    def __aiter__(self) -> _Stream:
        return self

    async def __anext__(self) -> bytes:
        try:
            return await self._body.__anext__()
        except BaseException:
            self.close()
            raise

    async def aclose(self) -> None:
        """Stop the stream and give its slot back."""
        await self._body.aclose()
        self.close()

    def close(self) -> None:
        """Give the stream's slot back (once)."""
        if not self._closed:
            self._closed = True
            self._hub._close(self._b)

    def __del__(self) -> None:
        self.close()

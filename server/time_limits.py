"""Request time limits: an answer not started in time becomes HTTP 503 with a message.

Every HTTP request gets ``Settings.request_timeout_s`` from its first byte to the start of its
answer; uploads (``multipart/form-data`` bodies) get ``Settings.upload_timeout_s`` instead, since
a large recording takes a while to send. Server-Sent Event streams (``.../events``) and
websockets (the studio) are long-lived by design and have no limit. The clock covers receiving
the body too, so a client that trickles its body is cut off as well.

A write (POST, PUT, PATCH, DELETE) is timed until its body has arrived, not until its answer:
once it runs it may commit, and a client told 503 after a commit would retry a write that
happened. Its work is bounded by the server's budgets instead (sizes checked before the work).

A read that runs in a worker thread cannot be interrupted: past the limit the client gets its
503 and the connection is free, while the thread finishes its work and its answer is dropped.
"""

from __future__ import annotations

import asyncio
import json

from starlette.types import ASGIApp, Message, Receive, Scope, Send

__all__ = ["TimeLimitMiddleware", "is_stream"]

_WRITES = frozenset({"POST", "PUT", "PATCH", "DELETE"})


def is_stream(scope: Scope) -> bool:
    """Tell whether a request opens a long-lived stream (SSE) that has no time limit."""
    return scope["method"] == "GET" and scope["path"].rstrip("/").endswith("/events")


def _has_body(scope: Scope) -> bool:
    for name, value in scope.get("headers", []):
        if name == b"transfer-encoding" or (name == b"content-length" and value.strip() != b"0"):
            return True
    return False


def _is_upload(scope: Scope) -> bool:
    for name, value in scope.get("headers", []):
        if name == b"content-type":
            return value.lower().startswith(b"multipart/form-data")
    return False


class TimeLimitMiddleware:
    """Answer 503 when a request has not started its answer within its time limit.

    Args:
        app: the wrapped ASGI app.
        limit_s: limit of ordinary requests [s].
        upload_limit_s: limit of multipart uploads [s].
    """

    def __init__(self, app: ASGIApp, limit_s: float, upload_limit_s: float) -> None:
        self.app = app
        self.limit_s = limit_s
        self.upload_limit_s = upload_limit_s

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Run the request under its limit (streams and websockets without one)."""
        if scope["type"] != "http" or is_stream(scope):
            await self.app(scope, receive, send)
            return
        upload = _is_upload(scope)
        limit, name = ((self.upload_limit_s, "upload_timeout_s") if upload
                       else (self.limit_s, "request_timeout_s"))
        started = answered = False
        write = scope["method"] in _WRITES
        body_done = not _has_body(scope)  # nothing to receive: the body is already here

        async def timed_receive() -> Message:
            nonlocal body_done
            message = await receive()
            if message["type"] == "http.request" and not message.get("more_body", False):
                body_done = True
            return message

        async def guarded_send(message: Message) -> None:
            nonlocal started
            if answered:  # the 503 went out: what the route sends later is dropped
                return
            started = started or message["type"] == "http.response.start"
            await send(message)

        task = asyncio.ensure_future(self.app(scope, timed_receive, guarded_send))
        try:
            await asyncio.wait({task}, timeout=limit)
        except BaseException:  # the server cancels this request (shutdown): the route too
            task.cancel()
            raise
        if task.done() or started or (write and body_done):  # in time, under way, or a write
            await task  # that has its body: it runs to its own answer
            return
        answered = True
        task.add_done_callback(_forget)
        task.cancel()  # a route in a worker thread still runs to its end
        await _too_slow(send, limit, name, upload)


def _forget(task: asyncio.Future) -> None:
    """Retrieve the outcome of an abandoned request, so that asyncio does not report it."""
    if not task.cancelled():
        task.exception()


async def _too_slow(send: Send, limit: float, name: str, upload: bool) -> None:
    what = "the upload" if upload else "the request"
    detail = (f"{what} took longer than the {limit:g} s limit ({name}); "
              f"{'send it faster or in smaller parts' if upload else 'try again later'}")
    body = json.dumps({"detail": detail}).encode()
    await send({"type": "http.response.start", "status": 503,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode()),
                            (b"retry-after", b"5"), (b"connection", b"close")]})
    await send({"type": "http.response.body", "body": body})

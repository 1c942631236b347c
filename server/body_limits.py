"""Request bodies other than uploads: a size budget, and JSON sized before anyone parses it.

A multipart upload has its own budget (``Settings.max_upload_bytes``, FastAPI's
``max_body_size``) and is streamed to disk. Every other body is small by nature (a label list,
a model's parameters, a run's config), so it may hold at most ``Settings.max_body_bytes``
(1 MiB by default): a ``Content-Length`` over it is answered 413 before a byte is read, and a
body without one is counted as it arrives and cut off at the limit.

A JSON body (or one without a content type, which FastAPI reads as JSON) is then measured
before it reaches the parser: its nesting depth (brackets outside strings) must stay within
``Settings.max_json_depth`` and no number may have more than :data:`MAX_DIGITS` digits in a
row. Deep nesting would otherwise exhaust the recursion of the parser or of the code that
walks the value, and a number of thousands of digits costs quadratic time to convert (Python
refuses beyond 4300 digits). Both are answered 422 with a message. The measuring is one pass
of array operations over the bytes (:func:`json_extent`), with no parse.
"""

from __future__ import annotations

import json

import numpy as np
from starlette.types import ASGIApp, Message, Receive, Scope, Send

__all__ = ["BodyLimitMiddleware", "json_extent", "MAX_DIGITS"]

MAX_DIGITS = 64
"""Longest run of digits a JSON body may hold (a float64 needs 17 significant digits)."""

_WRITE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})


def json_extent(body: bytes) -> tuple[int, int]:
    """The nesting depth of a JSON text and its longest run of digits, strings left out.

    A quote opens or closes a string unless an odd number of backslashes precedes it; brackets
    and digits inside strings do not count. Invalid JSON gets some answer (the parser refuses
    it afterwards).

    Args:
        body: the JSON text as bytes.

    Returns:
        (depth, digits): the deepest bracket nesting and the longest run of digits.
    """
    b = np.frombuffer(body, dtype=np.uint8)
    if b.size == 0:
        return 0, 0
    idx = np.arange(b.size, dtype=np.int64)
    backslashes = _run_ending_at(b == 0x5C, idx)  # consecutive backslashes ending at i
    escaped = np.zeros(b.size, dtype=bool)
    escaped[1:] = backslashes[:-1] % 2 == 1
    quote = (b == 0x22) & ~escaped
    opened = np.cumsum(quote, dtype=np.int64)
    outside = (opened % 2 == 0) & ~quote  # not in a string (an opening quote makes it odd)
    del backslashes, escaped, opened
    step = np.zeros(b.size, dtype=np.int8)
    step[outside & ((b == 0x5B) | (b == 0x7B))] = 1
    step[outside & ((b == 0x5D) | (b == 0x7D))] = -1
    depth = int(np.cumsum(step, dtype=np.int64).max(initial=0))
    digits = int(_run_ending_at(outside & (b >= 0x30) & (b <= 0x39), idx).max(initial=0))
    return depth, digits


def _run_ending_at(mask: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """For each i, how many consecutive True values of ``mask`` end at i (0 where False)."""
    last_false = np.maximum.accumulate(np.where(mask, -1, idx))
    return idx - last_false


class BodyLimitMiddleware:
    """Answer 413 to bodies over the budget and 422 to JSON nested or numbered past it.

    Args:
        app: the wrapped ASGI app.
        max_bytes: largest body other than a multipart upload [bytes].
        max_depth: deepest JSON nesting.
    """

    def __init__(self, app: ASGIApp, max_bytes: int, max_depth: int) -> None:
        self.app = app
        self.max_bytes = max_bytes
        self.max_depth = max_depth

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Measure the body of a write, then hand it on whole (or answer the problem)."""
        if scope["type"] != "http" or scope["method"] not in _WRITE_METHODS or _is_upload(scope):
            await self.app(scope, receive, send)
            return
        declared = _content_length(scope)
        if declared is not None and declared > self.max_bytes:
            await _answer(send, 413, self._too_large(declared))
            return
        body, more = await self._read(receive)
        if more:
            await _answer(send, 413, self._too_large(None))
            return
        problem = self._json_problem(scope, body)
        if problem is not None:
            await _answer(send, 422, problem)
            return
        await self.app(scope, _replay(body, receive), send)

    async def _read(self, receive: Receive) -> tuple[bytes, bool]:
        """The body, and whether it went on past the budget (then reading stopped)."""
        parts: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] != "http.request":
                return b"".join(parts), False  # the client left; the app sees an empty body
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_bytes:
                return b"", True
            parts.append(chunk)
            if not message.get("more_body", False):
                return b"".join(parts), False

    def _json_problem(self, scope: Scope, body: bytes) -> str | None:
        if not body or not _is_json(scope):
            return None
        depth, digits = json_extent(body)
        if depth > self.max_depth:
            return (f"the JSON body is nested {depth} levels deep; at most {self.max_depth} "
                    "are allowed (max_json_depth)")
        if digits > MAX_DIGITS:
            return (f"the JSON body holds a number of {digits} digits; at most {MAX_DIGITS} "
                    "are allowed")
        return None

    def _too_large(self, declared: int | None) -> str:
        size = f"of {declared} bytes " if declared is not None else ""
        return (f"the request body {size}is over the limit of {self.max_bytes} bytes "
                "(max_body_bytes); uploads go as multipart/form-data to POST /api/recordings")


def _header(scope: Scope, name: bytes) -> bytes | None:
    for key, value in scope.get("headers", []):
        if key == name:
            return value
    return None


def _is_upload(scope: Scope) -> bool:
    value = _header(scope, b"content-type")
    return value is not None and value.lower().startswith(b"multipart/form-data")


def _is_json(scope: Scope) -> bool:
    value = _header(scope, b"content-type")
    if value is None:
        return True  # FastAPI parses a body without a content type as JSON
    kind = value.split(b";", 1)[0].strip().lower()
    return kind == b"application/json" or kind.endswith(b"+json")


def _content_length(scope: Scope) -> int | None:
    value = _header(scope, b"content-length")
    if value is None:
        return None
    try:
        return int(value)
    except ValueError:
        return None  # the server refuses a malformed length itself


def _replay(body: bytes, receive: Receive) -> Receive:
    """A ``receive`` that first gives the whole body, then waits on the client as before."""
    sent = False

    async def replay() -> Message:
        nonlocal sent
        if not sent:
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}
        return await receive()

    return replay


async def _answer(send: Send, status: int, detail: str) -> None:
    body = json.dumps({"detail": detail}).encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode()),
                            (b"connection", b"close")]})
    await send({"type": "http.response.body", "body": body})

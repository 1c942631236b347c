"""Access tokens: required on every request when the server listens beyond loopback.

A client sends the token as ``Authorization: Bearer <token>``, as ``X-Apprentice-Token``, as
the ``token`` query parameter (for links and ``EventSource``, which cannot set headers), or as
the ``apprentice_token`` cookie. An HTTP request that brings the token in its query gets that
cookie (HttpOnly, SameSite=Strict), so one link such as ``/?token=<token>`` or
``/studio/?token=<token>`` logs a browser in: the page's styles, its REST calls and the
studio's websocket (which cannot carry headers) then carry the cookie. Websockets are checked
like HTTP requests; one that offers the token only as a cookie must also come from a page of
the same origin (no cross-site websocket). Bound to a loopback address (the default), no token
is asked for. The comparison is constant in time.

A token in a query string would land in the access log (uvicorn logs each request's path with
its query): :func:`redact_token_in_logs` puts a filter on the server's loggers that replaces
every ``token=<value>`` by ``token=<redacted>`` before a record is written.
"""

from __future__ import annotations

import hmac
import logging
import re
from http.cookies import CookieError, SimpleCookie
from urllib.parse import unquote_to_bytes, urlsplit

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from server.config import is_loopback

__all__ = ["TokenMiddleware", "token_required", "TOKEN_COOKIE", "RedactToken",
           "redact_token_in_logs", "redact"]

TOKEN_COOKIE = "apprentice_token"
_DETAIL = b'{"detail":"an access token is required (Authorization: Bearer <token>)"}'
_HEADERS = [(b"content-type", b"application/json"), (b"www-authenticate", b"Bearer")]
_COOKIE_ATTRIBUTES = b"; HttpOnly; SameSite=Strict; Path=/"


class TokenMiddleware:
    """Answer 401 to HTTP requests and websockets without the right token.

    Args:
        app: the wrapped ASGI app.
        token: the expected token; ``None`` disables the check.
    """

    def __init__(self, app: ASGIApp, token: str | None) -> None:
        self.app = app
        self.token = token.encode() if token else None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Check the token of an HTTP request or a websocket, then pass it on."""
        kind = scope["type"]
        if kind not in ("http", "websocket") or self.token is None:
            await self.app(scope, receive, send)
        elif self._allowed(scope):
            login = kind == "http" and self._by_query(scope) and not self._by_cookie(scope)
            await self.app(scope, receive, self._with_cookie(send) if login else send)
        elif kind == "http":
            await send({"type": "http.response.start", "status": 401, "headers": _HEADERS})
            await send({"type": "http.response.body", "body": _DETAIL})
        else:
            await _refuse_websocket(scope, receive, send)

    def _allowed(self, scope: Scope) -> bool:
        return any(self._is_token(o) for o in _offered(scope))

    def _is_token(self, offered: bytes) -> bool:
        assert self.token is not None
        return hmac.compare_digest(offered, self.token)

    def _by_query(self, scope: Scope) -> bool:
        return any(self._is_token(o) for o in _from_query(scope))

    def _by_cookie(self, scope: Scope) -> bool:
        cookie = _cookie(dict(scope.get("headers", [])).get(b"cookie", b""))
        return cookie is not None and self._is_token(cookie)

    def _with_cookie(self, send: Send) -> Send:
        """``send`` that adds the token cookie to the answer's headers."""
        assert self.token is not None
        header = (b"set-cookie", TOKEN_COOKIE.encode() + b"=" + self.token + _COOKIE_ATTRIBUTES)

        async def sender(message: Message) -> None:
            if message["type"] == "http.response.start":
                message = {**message, "headers": [*message.get("headers", []), header]}
            await send(message)

        return sender


def _offered(scope: Scope) -> list[bytes]:
    """Every token the request offers (headers, query, and the cookie where it may count)."""
    headers = dict(scope.get("headers", []))
    offered = []
    auth = headers.get(b"authorization", b"")
    if auth.lower().startswith(b"bearer "):
        offered.append(auth[7:].strip())
    if b"x-apprentice-token" in headers:
        offered.append(headers[b"x-apprentice-token"])
    offered += _from_query(scope)
    cookie = _cookie(headers.get(b"cookie", b""))
    if cookie is not None and (scope["type"] == "http" or _same_origin(headers)):
        offered.append(cookie)
    return offered


def _from_query(scope: Scope) -> list[bytes]:
    parts = scope.get("query_string", b"").split(b"&")
    return [unquote_to_bytes(p[6:]) for p in parts if p.startswith(b"token=")]


def _cookie(header: bytes) -> bytes | None:
    try:
        jar = SimpleCookie(header.decode("latin-1"))
    except CookieError:
        return None
    morsel = jar.get(TOKEN_COOKIE)
    return morsel.value.encode() if morsel is not None else None


def _same_origin(headers: dict[bytes, bytes]) -> bool:
    """A websocket opened by a page of this server (browsers always send Origin)."""
    origin = headers.get(b"origin")
    host = headers.get(b"host")
    if origin is None or host is None:
        return False
    return urlsplit(origin.decode("latin-1")).netloc.lower() == host.decode("latin-1").lower()


async def _refuse_websocket(scope: Scope, receive: Receive, send: Send) -> None:
    """Answer the websocket handshake 401 (or close it where the server cannot answer)."""
    await receive()  # websocket.connect
    if "websocket.http.response" in scope.get("extensions", {}):
        await send({"type": "websocket.http.response.start", "status": 401,
                    "headers": _HEADERS})
        await send({"type": "websocket.http.response.body", "body": _DETAIL})
    else:
        await send({"type": "websocket.close", "code": 1008})


def token_required(host: str, token: str | None) -> str | None:
    """The token to enforce: the configured one when ``host`` is not loopback."""
    return None if is_loopback(host) else token


_TOKEN_IN_QUERY = re.compile(r"([?&;](?:token|apprentice_token)=)[^&#\s\"']*", re.IGNORECASE)
LOGGERS = ("uvicorn.access", "uvicorn.error", "uvicorn")
"""The loggers that write request lines (the access log) and server errors."""


def redact(text: str) -> str:
    """``text`` with the value of every ``token=`` query parameter replaced by ``<redacted>``."""
    return _TOKEN_IN_QUERY.sub(r"\1<redacted>", text)


class RedactToken(logging.Filter):
    """A logging filter that redacts tokens in a record's message and its string arguments."""

    def filter(self, record: logging.LogRecord) -> bool:
        """Redact the record in place; always keep it."""
        if isinstance(record.msg, str):
            record.msg = redact(record.msg)
        if isinstance(record.args, tuple):
            record.args = tuple(redact(a) if isinstance(a, str) else a for a in record.args)
        return True


def redact_token_in_logs(names: tuple[str, ...] = LOGGERS) -> None:
    """Put a :class:`RedactToken` filter on each named logger (once)."""
    for name in names:
        logger = logging.getLogger(name)
        if not any(isinstance(f, RedactToken) for f in logger.filters):
            logger.addFilter(RedactToken())

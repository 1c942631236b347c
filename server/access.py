"""Access tokens: required on every request when the server listens beyond loopback.

A client sends the token as ``Authorization: Bearer <token>``, as ``X-Apprentice-Token``, as
the ``token`` query parameter (for links and ``EventSource``, which cannot set headers), or as
the ``apprentice_token`` cookie that a visit to ``/studio/?token=<token>`` sets (for the
studio's websocket, which cannot carry headers either). Websockets are checked like HTTP
requests; one that offers the token only as a cookie must also come from a page of the same
origin (no cross-site websocket). Bound to a loopback address (the default), no token is asked
for. The comparison is constant in time.
"""

from __future__ import annotations

import hmac
from http.cookies import CookieError, SimpleCookie
from urllib.parse import unquote_to_bytes, urlsplit

from starlette.types import ASGIApp, Receive, Scope, Send

from server.config import is_loopback

__all__ = ["TokenMiddleware", "token_required", "TOKEN_COOKIE"]

TOKEN_COOKIE = "apprentice_token"
_DETAIL = b'{"detail":"an access token is required (Authorization: Bearer <token>)"}'
_HEADERS = [(b"content-type", b"application/json"), (b"www-authenticate", b"Bearer")]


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
        if kind not in ("http", "websocket") or self.token is None or self._allowed(scope):
            await self.app(scope, receive, send)
        elif kind == "http":
            await send({"type": "http.response.start", "status": 401, "headers": _HEADERS})
            await send({"type": "http.response.body", "body": _DETAIL})
        else:
            await _refuse_websocket(scope, receive, send)

    def _allowed(self, scope: Scope) -> bool:
        return any(hmac.compare_digest(o, self.token) for o in _offered(scope))


def _offered(scope: Scope) -> list[bytes]:
    """Every token the request offers (headers, query, and the cookie where it may count)."""
    headers = dict(scope.get("headers", []))
    offered = []
    auth = headers.get(b"authorization", b"")
    if auth.lower().startswith(b"bearer "):
        offered.append(auth[7:].strip())
    if b"x-apprentice-token" in headers:
        offered.append(headers[b"x-apprentice-token"])
    for part in scope.get("query_string", b"").split(b"&"):
        if part.startswith(b"token="):
            offered.append(unquote_to_bytes(part[6:]))
    cookie = _cookie(headers.get(b"cookie", b""))
    if cookie is not None and (scope["type"] == "http" or _same_origin(headers)):
        offered.append(cookie)
    return offered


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

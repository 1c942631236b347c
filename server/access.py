"""Access tokens: required on every request when the server listens beyond loopback.

A client sends the token as ``Authorization: Bearer <token>``, as ``X-Apprentice-Token``, or
(for links and ``EventSource``, which cannot set headers) as the ``token`` query parameter.
Bound to a loopback address (the default), no token is asked for. The comparison is constant
in time.
"""

from __future__ import annotations

import hmac

from starlette.types import ASGIApp, Receive, Scope, Send

from server.config import is_loopback

__all__ = ["TokenMiddleware", "token_required"]


class TokenMiddleware:
    """Answer 401 to HTTP requests without the right token.

    Args:
        app: the wrapped ASGI app.
        token: the expected token; ``None`` disables the check.
    """

    def __init__(self, app: ASGIApp, token: str | None) -> None:
        self.app = app
        self.token = token.encode() if token else None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Check the token of an HTTP request, then pass it on."""
        if scope["type"] != "http" or self.token is None or self._allowed(scope):
            await self.app(scope, receive, send)
            return
        body = b'{"detail":"an access token is required (Authorization: Bearer <token>)"}'
        await send({"type": "http.response.start", "status": 401,
                    "headers": [(b"content-type", b"application/json"),
                                (b"www-authenticate", b"Bearer")]})
        await send({"type": "http.response.body", "body": body})

    def _allowed(self, scope: Scope) -> bool:
        headers = dict(scope.get("headers", []))
        offered = []
        auth = headers.get(b"authorization", b"")
        if auth.lower().startswith(b"bearer "):
            offered.append(auth[7:].strip())
        if b"x-apprentice-token" in headers:
            offered.append(headers[b"x-apprentice-token"])
        for part in scope.get("query_string", b"").split(b"&"):
            if part.startswith(b"token="):
                offered.append(part[6:])
        return any(hmac.compare_digest(o, self.token) for o in offered)


def token_required(host: str, token: str | None) -> str | None:
    """The token to enforce: the configured one when ``host`` is not loopback."""
    return None if is_loopback(host) else token

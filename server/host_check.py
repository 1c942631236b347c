"""Loopback is not an open door: Host names on loopback, and no cross-site writes.

Bound to loopback (the default, no token), the server trusts whoever can reach it, so two
browser attacks must be stopped here:

- DNS rebinding: a page of ``evil.example`` whose name is re-pointed at 127.0.0.1 would talk to
  the API as a page of its own origin, reading and deleting data. Its requests carry
  ``Host: evil.example``; on loopback only the loopback names (``localhost`` and names under
  it, 127.0.0.0/8, ``[::1]``) and the name the server is bound to are served, anything else gets
  HTTP 400.
- Cross-site writes: any page may send a form POST (an upload) to 127.0.0.1. A browser names
  the page that sent a request in ``Origin``; a write (POST, PUT, PATCH, DELETE) or a websocket
  whose ``Origin`` is not this server's own origin is refused with HTTP 403, as is one that a
  browser marks ``Sec-Fetch-Site: cross-site``. Clients that are not browsers send no Origin and
  are served; so are the server's own pages (the landing page, the proxied studio).

The Origin rule holds beyond loopback too (a token in a cookie would otherwise ride along with
a cross-site request); the Host rule only on loopback, where the names are known.
"""

from __future__ import annotations

import ipaddress
import json
from urllib.parse import urlsplit

from starlette.types import ASGIApp, Receive, Scope, Send

__all__ = ["HostCheckMiddleware", "loopback_name", "host_name", "same_origin"]

_WRITES = frozenset({"POST", "PUT", "PATCH", "DELETE"})


def host_name(host: str) -> str:
    """The name part of a ``Host`` header (``[::1]:8000`` -> ``::1``, ``a:80`` -> ``a``)."""
    host = host.strip().lower()
    if host.startswith("["):
        return host[1:].partition("]")[0]
    return host.rpartition(":")[0] if host.count(":") == 1 else host


def loopback_name(name: str) -> bool:
    """Whether a host name can only mean this machine (``localhost``, 127/8, ``::1``)."""
    name = name.rstrip(".")
    if name == "localhost" or name.endswith(".localhost"):
        return True  # RFC 6761: browsers resolve these to loopback themselves
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


def same_origin(origin: str, host: str) -> bool:
    """Whether an ``Origin`` header names the server that the ``Host`` header addresses."""
    if origin == "null":
        return False
    parts = urlsplit(origin)
    return parts.scheme in ("http", "https") and parts.netloc.lower() == host.strip().lower()


class HostCheckMiddleware:
    """Refuse foreign Host names on loopback (400) and cross-site writes everywhere (403).

    Args:
        app: the wrapped ASGI app.
        check_host: apply the Host rule (the server is bound to loopback).
    """

    def __init__(self, app: ASGIApp, check_host: bool) -> None:
        self.app = app
        self.check_host = check_host

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Check the request's Host and Origin, then pass it on."""
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = {k.lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
        problem = self._host_problem(scope, headers) or _origin_problem(scope, headers)
        if problem is None:
            await self.app(scope, receive, send)
        else:
            await _refuse(scope, receive, send, *problem)

    def _host_problem(self, scope: Scope, headers: dict[bytes, str]) -> tuple[int, str] | None:
        host = headers.get(b"host")
        if not self.check_host or host is None:
            return None
        name = host_name(host)
        bound = (scope.get("server") or ("",))[0] or ""
        if loopback_name(name) or name == str(bound).lower():
            return None
        return 400, (f"Host {host[:100]!r} is not served here: on loopback this server answers "
                     "only to localhost, 127.0.0.1 and [::1] (a foreign name is how DNS "
                     "rebinding reaches a local server)")


def _origin_problem(scope: Scope, headers: dict[bytes, str]) -> tuple[int, str] | None:
    if scope["type"] == "http" and scope["method"] not in _WRITES:
        return None
    host = headers.get(b"host", "")
    origin = headers.get(b"origin")
    what = "websocket" if scope["type"] == "websocket" else f"{scope['method']} request"
    if origin is not None and not same_origin(origin, host):
        return 403, (f"cross-site {what} refused: Origin {origin[:100]!r} is not this "
                     f"server's origin ({host[:100]!r}); writes come from its own pages or "
                     "from clients that send no Origin")
    if origin is None and headers.get(b"sec-fetch-site") == "cross-site":
        return 403, f"cross-site {what} refused (Sec-Fetch-Site: cross-site)"
    return None


async def _refuse(scope: Scope, receive: Receive, send: Send, status: int, detail: str) -> None:
    body = json.dumps({"detail": detail}).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length",
                                                        str(len(body)).encode())]
    if scope["type"] == "http":
        await send({"type": "http.response.start", "status": status, "headers": headers})
        await send({"type": "http.response.body", "body": body})
        return
    await receive()  # websocket.connect
    if "websocket.http.response" in scope.get("extensions", {}):
        await send({"type": "websocket.http.response.start", "status": status,
                    "headers": headers})
        await send({"type": "websocket.http.response.body", "body": body})
    else:
        await send({"type": "websocket.close", "code": 1008})

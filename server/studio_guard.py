"""viser's own port held to the API's rules: loopback Host names, no cross-site websocket.

viser listens on loopback and accepts every websocket, and a browser lets any page open a
websocket to any address: a page of another site (or one reached by DNS rebinding) could drive
the studio, whose buttons upload, delete and start runs. viser has no hook for checking a
handshake, so :func:`guard_studio` puts a first connect callback on its websocket server that
reads the handshake of each new connection and closes it (code 1008) unless its ``Host`` is a
loopback name and its ``Origin``, when a browser sends one, is the page's own origin (the
studio served by viser itself). viser sends nothing before its connect callbacks have run, so
a refused client receives none of the studio's state. The proxied studio (``/studio/`` on the
API port) is checked by :class:`server.host_check.HostCheckMiddleware`; the proxy's own
connection to viser sends no Origin and a loopback Host.

The page itself (viser's client bundle, the same for everyone) is served to any Host: it holds
no data, and the websocket it would open is refused.
"""

from __future__ import annotations

from typing import Any

import viser

from server.host_check import host_name, loopback_name, same_origin

__all__ = ["guard_studio", "studio_handshake_problem"]


def studio_handshake_problem(host: str | None, origin: str | None) -> str | None:
    """Why a websocket handshake with these headers is refused, or None if it is not."""
    if host is None or not loopback_name(host_name(host)):
        return f"Host {host!r} is not a loopback name"
    if origin is not None and not same_origin(origin, host):
        return f"cross-site websocket from Origin {origin[:60]!r}"
    return None


def guard_studio(server: viser.ViserServer) -> None:
    """Close every websocket of ``server`` whose handshake breaks the rules above."""
    websock: Any = server._websock_server  # viser 1.x keeps its websocket server here

    async def check(client: Any) -> None:
        connection = websock._live_connections.get(client.client_id)
        if connection is None or connection.request is None:
            return
        headers = connection.request.headers
        problem = studio_handshake_problem(headers.get("Host"), headers.get("Origin"))
        if problem is not None:
            await connection.close(1008, problem[:120])

    websock._client_connect_cb.insert(0, check)  # before viser's own callbacks

"""The studio through the API's port: a reverse proxy in front of viser, behind the token check.

viser has no hook to check a token: its HTTP server hands its page to anyone and its websocket
accepts anyone. So when the API listens beyond loopback (and a token is required), viser binds
to 127.0.0.1 only and a browser elsewhere reaches the studio at ``/studio/`` on the API port,
where :class:`server.access.TokenMiddleware` guards every request, the websocket included.

viser's client needs no change to live under a path: it opens its websocket at the page's own
URL with the query and the last slash stripped (``ws://host:8000/studio`` for a page at
``http://host:8000/studio/``), and the page is one self-contained ``index.html``. So the proxy
forwards ``GET /studio/<path>`` to viser's ``/<path>`` and pipes the websocket ``/studio``
to viser's, message for message, with viser's subprotocol (``viser-v<version>``).

A link ``/studio/?token=<token>`` logs a browser in: the token middleware sets its cookie on
the answer, a redirect to ``/studio/`` (the token leaves the address bar), and the page's
websocket then carries the cookie (browsers cannot set headers on a websocket).
"""

from __future__ import annotations

import asyncio
import contextlib

import httpx
import websockets
from fastapi import APIRouter, Request, WebSocket
from fastapi.responses import JSONResponse, RedirectResponse, Response
from starlette.websockets import WebSocketDisconnect

from server.access import token_required

__all__ = ["router", "studio_url", "STUDIO_PATH"]

STUDIO_PATH = "/studio"
_FORWARDED = ("content-type", "content-encoding", "cache-control", "last-modified", "etag")
_MAX_MESSAGE = 64 * 1024 * 1024  # viser allows 50 MB messages

router = APIRouter(include_in_schema=False)


def studio_url(request: Request) -> str | None:
    """Where a browser opens the studio: viser's own port, or ``/studio/`` when it is proxied.

    Returns:
        The URL, or None when the studio is switched off.
    """
    studio = request.app.state.studio
    if studio is None or studio.server is None:
        return None
    if _proxied(request):
        return f"{str(request.base_url).rstrip('/')}{STUDIO_PATH}/"
    return studio.url


def _proxied(request: Request | WebSocket) -> bool:
    settings = request.app.state.settings
    return token_required(settings.host, settings.token) is not None


@router.get(STUDIO_PATH, response_model=None)
def studio_redirect(request: Request) -> Response:
    """Send a browser to the studio (the proxied page when a token is required)."""
    url = studio_url(request)
    if url is None:
        return JSONResponse({"detail": "the studio is switched off"}, status_code=404)
    return RedirectResponse(url)


@router.get(STUDIO_PATH + "/{path:path}", response_model=None)
async def studio_page(path: str, request: Request) -> Response:
    """The studio's page and files, fetched from viser on loopback."""
    studio = request.app.state.studio
    if studio is None or studio.server is None:
        return JSONResponse({"detail": "the studio is switched off"}, status_code=404)
    if not _plain_path(path):
        return JSONResponse({"detail": f"no studio file {path[:80]!r}"}, status_code=404)
    if "token" in request.query_params and _proxied(request):  # valid: the middleware checked
        return RedirectResponse(f"{STUDIO_PATH}/{path}", status_code=303)  # and set the cookie
    headers = {"accept-encoding": request.headers.get("accept-encoding", "identity")}
    client = _client(request)
    try:
        upstream = await client.send(client.build_request("GET", f"{studio.url}/{path}",
                                                          headers=headers), stream=True)
        try:
            body = b"".join([chunk async for chunk in upstream.aiter_raw()])
        finally:
            await upstream.aclose()
    except httpx.InvalidURL:
        return JSONResponse({"detail": f"no studio file {path[:80]!r}"}, status_code=404)
    except httpx.HTTPError as exc:
        return JSONResponse({"detail": f"the studio does not answer: {exc}"}, status_code=502)
    if upstream.status_code == 404:
        return JSONResponse({"detail": f"no studio file {path[:80]!r}"}, status_code=404)
    kept = {k: v for k, v in upstream.headers.items() if k.lower() in _FORWARDED}
    return Response(body, status_code=upstream.status_code, headers=kept)


def _plain_path(path: str) -> bool:
    """A file path viser could serve: printable, not too long, no control characters."""
    return len(path) <= 512 and all(" " < c < "\x7f" for c in path)


def _client(request: Request) -> httpx.AsyncClient:
    """One HTTP client for the app's life (closed with the app's lifespan)."""
    state = request.app.state
    if getattr(state, "studio_client", None) is None:
        state.studio_client = httpx.AsyncClient(timeout=30)
    return state.studio_client


@router.websocket(STUDIO_PATH)
async def studio_socket(socket: WebSocket) -> None:
    """Pipe a browser's websocket to viser's, both ways, until either side closes."""
    studio = socket.app.state.studio
    if studio is None or studio.server is None:
        await socket.close(code=1013, reason="the studio is switched off")
        return
    offered = socket.scope.get("subprotocols", [])
    try:
        upstream = await websockets.connect(
            studio.url.replace("http://", "ws://", 1), subprotocols=offered or None,
            max_size=_MAX_MESSAGE, compression=None, open_timeout=10)
    except (OSError, TimeoutError, websockets.WebSocketException):
        await socket.close(code=1011, reason="the studio does not answer")
        return
    await socket.accept(subprotocol=upstream.subprotocol)
    tasks = [asyncio.ensure_future(_to_browser(upstream, socket)),
             asyncio.ensure_future(_to_studio(socket, upstream))]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        await upstream.close()
        with contextlib.suppress(RuntimeError, WebSocketDisconnect):
            await socket.close()


async def _to_browser(upstream: websockets.ClientConnection, socket: WebSocket) -> None:
    with contextlib.suppress(websockets.ConnectionClosed, WebSocketDisconnect, RuntimeError):
        async for message in upstream:
            if isinstance(message, bytes):
                await socket.send_bytes(message)
            else:
                await socket.send_text(message)


async def _to_studio(socket: WebSocket, upstream: websockets.ClientConnection) -> None:
    with contextlib.suppress(websockets.ConnectionClosed, WebSocketDisconnect):
        while True:
            message = await socket.receive()
            if message["type"] == "websocket.disconnect":
                return
            if message.get("bytes") is not None:
                await upstream.send(message["bytes"])
            elif message.get("text") is not None:
                await upstream.send(message["text"])

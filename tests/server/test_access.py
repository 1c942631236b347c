from __future__ import annotations

import httpx
import pytest
import viser
from fastapi.testclient import TestClient
from websockets.exceptions import InvalidStatus
from websockets.sync import client as ws_sync

from core.errors import InvalidParameter
from server.app import create_app
from tests.server.live_server import live_server


def test_non_loopback_server_needs_the_token(settings) -> None:
    app = create_app(settings.replace(host="0.0.0.0", token="s3cret", studio=False))
    with TestClient(app) as client:
        r = client.get("/api/health")
        assert r.status_code == 401 and "token" in r.json()["detail"]
        assert client.get("/api/recordings", headers={"Authorization": "Bearer wrong"}
                          ).status_code == 401
        assert client.get("/api/health", headers={"Authorization": "Bearer s3cret"}
                          ).status_code == 200
        assert client.get("/api/health", headers={"X-Apprentice-Token": "s3cret"}
                          ).status_code == 200
        assert client.get("/").status_code == 401
        assert client.get("/api/health?token=s3cret").status_code == 200


def test_a_link_with_the_token_logs_a_browser_in(settings) -> None:
    app = create_app(settings.replace(host="0.0.0.0", token="s3cret", studio=False))
    with TestClient(app) as client:
        assert client.get("/static/style.css").status_code == 401
        landing = client.get("/?token=s3cret")
        assert landing.status_code == 200
        cookie = landing.headers["set-cookie"]
        assert cookie.startswith("apprentice_token=s3cret;")
        assert "HttpOnly" in cookie and "SameSite=Strict" in cookie and "Path=/" in cookie
        # The page's styles and its REST calls now carry the cookie (TestClient keeps it).
        assert client.get("/static/style.css").status_code == 200
        again = client.get("/api/health")
        assert again.status_code == 200 and "set-cookie" not in again.headers
        client.cookies.clear()
        client.cookies.set("apprentice_token", "wrong")
        assert client.get("/api/health").status_code == 401
        assert client.get("/api/health?token=wrong").status_code == 401


def test_loopback_server_asks_for_no_token(settings) -> None:
    with TestClient(create_app(settings.replace(token="s3cret", studio=False))) as client:
        assert client.get("/api/health").status_code == 200


def _viser_protocol() -> str:
    return f"viser-v{viser.__version__}"


def _connect(base: str, **headers: str):
    url = base.replace("http://", "ws://") + "/studio"
    return ws_sync.connect(url, subprotocols=[_viser_protocol()], additional_headers=headers,
                           open_timeout=10, max_size=None)


@pytest.fixture
def public_studio(settings):
    """A server that believes it is public (host 0.0.0.0, a token), on a loopback socket."""
    app = create_app(settings.replace(host="0.0.0.0", token="s3cret"))
    with live_server(app) as base:
        yield app, base


def test_a_public_server_keeps_viser_on_loopback(public_studio) -> None:
    app, base = public_studio
    assert app.state.studio.server.get_host() == "127.0.0.1"
    health = httpx.get(f"{base}/api/health", headers={"Authorization": "Bearer s3cret"}).json()
    assert health["studio_url"] == f"{base}/studio/"


def test_the_proxied_studio_page_needs_the_token(public_studio) -> None:
    _, base = public_studio
    assert httpx.get(f"{base}/studio/").status_code == 401
    assert httpx.get(f"{base}/studio/?token=wrong").status_code == 401
    login = httpx.get(f"{base}/studio/?token=s3cret")
    assert login.status_code == 303 and login.headers["location"] == "/studio/"
    cookie = login.headers["set-cookie"]
    assert "apprentice_token=s3cret" in cookie and "HttpOnly" in cookie
    assert "SameSite=Strict" in cookie
    page = httpx.get(f"{base}/studio/", cookies={"apprentice_token": "s3cret"})
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    direct = httpx.get(app_studio_url(public_studio))
    assert page.content == direct.content  # the page viser serves, byte for byte
    assert httpx.get(f"{base}/studio/", cookies={"apprentice_token": "nope"}).status_code == 401


def app_studio_url(public_studio) -> str:
    app, _ = public_studio
    return app.state.studio.url + "/"


def test_the_proxied_studio_websocket_needs_the_token(public_studio) -> None:
    _, base = public_studio
    with pytest.raises(InvalidStatus) as refused:
        _connect(base)
    assert refused.value.response.status_code == 401
    host = base.removeprefix("http://")
    with pytest.raises(InvalidStatus):  # the cookie, from a page of another site
        _connect(base, Cookie="apprentice_token=s3cret", Origin="http://evil.example")
    with _connect(base, Cookie="apprentice_token=s3cret", Origin=f"http://{host}") as ws:
        assert ws.subprotocol == _viser_protocol()
        first = ws.recv(timeout=10)  # viser greets each client with the scene's messages
        assert isinstance(first, bytes) and len(first) > 0
    with _connect(base, Authorization="Bearer s3cret") as ws:
        assert isinstance(ws.recv(timeout=10), bytes)


def test_viser_is_never_bound_beyond_loopback(settings) -> None:
    with pytest.raises(InvalidParameter, match="studio_host='0.0.0.0'.*/studio/"):
        settings.replace(studio_host="0.0.0.0")
    assert settings.replace(host="0.0.0.0", token="t").studio_bind == "127.0.0.1"

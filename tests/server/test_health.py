from __future__ import annotations

import socket

import mujoco
import pinocchio
import viser
from fastapi.testclient import TestClient

import core
from server.app import create_app


def _accepts(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.5)
        return s.connect_ex(("127.0.0.1", port)) == 0


def test_health_reports_versions_and_a_live_studio(settings) -> None:
    app = create_app(settings)
    with TestClient(app) as client:
        body = client.get("/api/health").json()
        assert body["status"] == "ok"
        assert body["versions"] == {"apprentice": core.__version__, "mujoco": mujoco.__version__,
                                    "pinocchio": pinocchio.__version__,
                                    "viser": viser.__version__}
        studio_port = app.state.studio.port
        assert body["studio_url"] == f"http://127.0.0.1:{studio_port}"
        assert _accepts(studio_port)  # the lifespan started viser
        page = client.get("/")
        assert page.status_code == 200 and "Apprentice" in page.text and "/docs" in page.text
        assert client.get("/docs").status_code == 200
    assert not _accepts(studio_port)  # and stopped it


def test_studio_moves_to_the_next_port_when_taken(settings) -> None:
    with socket.socket() as blocker:
        blocker.bind(("127.0.0.1", settings.studio_port))
        blocker.listen()
        app = create_app(settings)
        with TestClient(app) as client:
            url = client.get("/api/health").json()["studio_url"]
            assert app.state.studio.port != settings.studio_port
            assert url.endswith(f":{app.state.studio.port}")


def test_studio_binds_loopback_only(settings) -> None:
    app = create_app(settings)
    with TestClient(app):
        assert app.state.studio.server.get_host() == "127.0.0.1"


def test_unknown_route_is_a_json_404(settings) -> None:
    with TestClient(create_app(settings.replace(studio=False))) as client:
        r = client.get("/api/nothing-here")
        assert r.status_code == 404 and "detail" in r.json()

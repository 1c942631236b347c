from __future__ import annotations

from fastapi.testclient import TestClient

from server.app import create_app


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
        assert client.get("/api/health?token=s3cret").status_code == 200
        assert client.get("/").status_code == 401


def test_loopback_server_asks_for_no_token(settings) -> None:
    with TestClient(create_app(settings.replace(token="s3cret", studio=False))) as client:
        assert client.get("/api/health").status_code == 200

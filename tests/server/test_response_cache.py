from __future__ import annotations

import time

from fastapi.testclient import TestClient

from server.routes.recordings import recording_out
from server.schemas import RecordingPage


def _page(client: TestClient, **params) -> dict:
    r = client.get("/api/recordings", params=params)
    assert r.status_code == 200 and r.headers["content-type"] == "application/json"
    return r.json()


def test_cached_listing_equals_the_listing_built_from_the_store(client: TestClient) -> None:
    first = _page(client, task="milk", limit=2)
    store = client.app.state.store
    rows, total = store.list_recordings("milk", None, 2, 0)
    labelled = store.labelled_ids()
    reference = RecordingPage(items=[recording_out(r, r.id in labelled) for r in rows],
                              total=total, offset=0, limit=2).model_dump(mode="json")
    assert first == reference
    assert _page(client, task="milk", limit=2) == reference
    assert client.app.state.response_cache.hits >= 1


def test_a_label_edit_or_a_delete_is_seen_by_the_next_listing(client: TestClient) -> None:
    before = {r["id"]: r for r in _page(client)["items"]}
    assert before["milk-00"]["labelled"] is True
    assert client.get("/api/recordings/milk-00").json()["labelled"] is True
    assert client.put("/api/recordings/milk-00/labels", json={"segments": []}).status_code == 200
    assert {r["id"]: r for r in _page(client)["items"]}["milk-00"]["labelled"] is False
    assert client.get("/api/recordings/milk-00").json()["labelled"] is False
    assert client.delete("/api/recordings/milk-01").status_code == 204
    after = _page(client)
    assert after["total"] == len(before) - 1
    assert "milk-01" not in {r["id"] for r in after["items"]}
    assert client.get("/api/recordings/milk-01").status_code == 404


def test_a_cached_run_follows_its_status(client: TestClient) -> None:
    run_id = client.post("/api/runs", json={"experiment": "count",
                                            "config": {"steps": 2}}).json()["id"]
    store = client.app.state.store
    deadline = time.monotonic() + 60
    while client.get(f"/api/runs/{run_id}").json()["status"] in ("queued", "running"):
        assert time.monotonic() < deadline, "the run did not finish"
        time.sleep(0.05)
    assert store.get_run(run_id).status in ("done", "failed")  # what the runner stored last
    store.update_run(run_id, status="interrupted", error="set by the test")
    seen = client.get(f"/api/runs/{run_id}").json()
    assert seen["status"] == "interrupted" and seen["error"] == "set by the test"
    assert client.get("/api/runs/nope").status_code == 404

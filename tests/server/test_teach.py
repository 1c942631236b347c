"""Teach it over REST: a person's own upload becomes a learning run's demonstration."""

from __future__ import annotations

import io

import pytest
from fastapi.testclient import TestClient

from tests.server.motion_files import standing_bvh
from tests.server.test_runs_api import _sse

SMALL_HUMANOID = {"learner": {"iterations": 2, "rollouts": 2, "n_best": 2}}


@pytest.mark.slow
def test_an_uploaded_bvh_drives_a_humanoid_run_to_done(client: TestClient) -> None:
    r = client.post("/api/recordings", files={"files": ("stand.bvh",
                                                        io.BytesIO(standing_bvh().encode()))},
                    data={"task": "other", "unit": "cm", "up_axis": "y"})
    assert r.status_code == 201, r.text
    rid = r.json()["id"]
    assert "skeleton.npz" in r.json()["files"]
    frames = r.json()["frames"]
    run = client.post("/api/runs", json={"experiment": "humanoid", "config": {
        **SMALL_HUMANOID, "demonstration": {"recording": rid, "start": 0, "end": frames}}})
    assert run.status_code == 202, run.text
    events = _sse(client, run.json()["id"])
    assert events[-1]["data"]["status"] == "done", events[-1]
    result = client.get(f"/api/runs/{run.json()['id']}").json()["result"]
    motions = result["motions"]
    assert len(motions) == 1 and rid in motions[0]["source"]
    assert motions[0]["rollouts"] > 2 and motions[0]["stance"]["demonstrator"][0] > 0.2


def test_a_humanoid_run_on_a_recording_without_a_skeleton_is_a_422(client: TestClient) -> None:
    r = client.post("/api/runs", json={"experiment": "humanoid", "config": {
        "demonstration": {"recording": "milk-00"}}})
    assert r.status_code == 422 and "skeleton" in r.json()["detail"]
    missing = client.post("/api/runs", json={"experiment": "humanoid", "config": {
        "demonstration": {"recording": "nope"}}})
    assert missing.status_code == 404
    assert client.get("/api/runs").json() == []

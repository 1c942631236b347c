"""POST /api/recordings with motion files: a BVH becomes a recording with its skeleton."""

from __future__ import annotations

import json

import numpy as np
from fastapi.testclient import TestClient

from core.io import load_recording
from core.motion import parse_bvh
from tests.motion.samples import body_bvh
from tests.server.conftest import files_on_disk


def _uploads(settings) -> set[str]:
    """Every file of the data folder but the database (uploads, staging)."""
    return {f for f in files_on_disk(settings.data_dir) if not f.startswith("apprentice.sqlite3")}


def test_upload_a_bvh_and_get_it_back_with_its_skeleton(client: TestClient, settings) -> None:
    text = body_bvh()
    r = client.post("/api/recordings", data={"task": "other", "unit": "cm"},
                    files={"files": ("walk.bvh", text.encode())})
    assert r.status_code == 201, r.text
    rid = r.json()["id"]
    got = client.get(f"/api/recordings/{rid}").json()
    assert got["files"] == ["trajectory.npz", "skeleton.npz"] and got["has_trajectory"]
    assert got["fps"] == 120.0 and got["frames"] == 60
    rec = load_recording(settings.data_dir / "uploads" / rid)
    want = parse_bvh(text, unit="cm")
    assert rec.skeleton.joints == want.joints
    np.testing.assert_allclose(rec.skeleton.positions, want.positions, atol=1e-15)


def test_a_bad_bvh_is_422_naming_the_problem_and_leaves_nothing(client: TestClient,
                                                                settings) -> None:
    before = _uploads(settings)
    for data, text, words in (
            ({"task": "other", "unit": "cm"}, body_bvh(nan_at=3), "frame 3 has nan or inf"),
            ({"task": "other", "unit": "cm"}, body_bvh().replace("RightFoot", "RFoot"),
             "joint 'r_ankle' is missing"),
            ({"task": "other"}, body_bvh(), "needs ['unit']")):
        r = client.post("/api/recordings", data=data, files={"files": ("m.bvh", text.encode())})
        assert r.status_code == 422, r.text
        assert words in json.dumps(r.json()).lower().replace('\\"', '"')
    r = client.post("/api/recordings", data={"task": "other", "unit": "feet"},
                    files={"files": ("m.bvh", body_bvh().encode())})
    assert r.status_code == 422 and "unit" in r.text
    assert client.get("/api/recordings").json()["total"] == 4
    assert _uploads(settings) == before

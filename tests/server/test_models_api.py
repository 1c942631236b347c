from __future__ import annotations

import numpy as np
import pytest
from fastapi.testclient import TestClient

from core.io import load_recording
from core.semantic.psm import PSM, log_likelihood, train_psm
from core.trajectory import DMP


def test_train_a_psm_and_read_its_b_matrix(client: TestClient, embedded) -> None:
    ids = ["milk-00", "milk-01", "milk-02"]
    r = client.post("/api/models", json={"kind": "psm", "action": "pour", "recordings": ids,
                                         "params": {"n_states": 4, "phase": "uniform"}})
    assert r.status_code == 201, r.text
    model = client.get(f"/api/models/{r.json()['id']}").json()
    # The same PSM trained directly from the same segments (labels: third of 60 frames).
    seqs = [load_recording(embedded / i).events[20:40] for i in ids]
    expected = train_psm(seqs, 4)
    got = PSM.from_dict(model["body"]["psm"])
    np.testing.assert_array_equal(got.counts, expected.counts)
    assert got.n_examples == 3
    listed = client.get("/api/models", params={"kind": "psm"}).json()
    assert [m["id"] for m in listed] == [model["id"]] and listed[0]["body"] is None


def test_recognize_scores_the_recording(client: TestClient, embedded) -> None:
    mid = client.post("/api/models", json={"kind": "psm", "action": "pour",
                                           "recordings": ["milk-00", "milk-01"],
                                           "params": {"n_states": 4, "phase": "uniform"}
                                           }).json()["id"]
    out = client.post(f"/api/models/{mid}/recognize", json={"recording": "milk-02", "top": 3,
                                                             "min_length": 10,
                                                             "max_length": 30}).json()
    psm = PSM.from_dict(client.get(f"/api/models/{mid}").json()["body"]["psm"])
    events = load_recording(embedded / "milk-02").events
    assert out["log_likelihood"] == pytest.approx(log_likelihood(psm, events))
    best = out["segments"][0]
    assert 10 <= best["end"] - best["start"] <= 30
    assert best["log_likelihood"] == pytest.approx(
        log_likelihood(psm, events[best["start"]:best["end"]]))
    scores = [s["log_likelihood"] for s in out["segments"]]
    assert scores == sorted(scores, reverse=True)


def test_train_a_dmp_that_reproduces_the_segment(client: TestClient, embedded) -> None:
    r = client.post("/api/models", json={"kind": "dmp", "action": "reach",
                                         "recordings": ["milk-01"], "params": {"n_basis": 20}})
    assert r.status_code == 201, r.text
    dmp = DMP.from_dict(client.get(f"/api/models/{r.json()['id']}").json()["body"]["dmp"])
    rec = load_recording(embedded / "milk-01")
    np.testing.assert_allclose(dmp.goal, rec.position[rec.t < 20 / 30.0 - 1e-9][-1])


@pytest.mark.parametrize(("body", "status", "reason"), [
    ({"kind": "psm", "action": "juggle", "recordings": ["milk-00"]}, 404, "juggle"),
    ({"kind": "psm", "action": "pour", "recordings": ["nope"]}, 404, "nope"),
    ({"kind": "psm", "action": "pour", "recordings": ["milk-00"], "params": {"nstates": 3}},
     422, "nstates"),
    ({"kind": "svm", "action": "pour", "recordings": ["milk-00"]}, 422, "kind"),
    ({"kind": "psm", "action": "pour", "recordings": ["milk-00"], "params": {"n_states": 0}},
     422, "n_states must be >= 1"),
])
def test_bad_training_requests(client: TestClient, body, status, reason) -> None:
    r = client.post("/api/models", json=body)
    assert r.status_code == status and reason in str(r.json()["detail"])
    assert client.get("/api/models").json() == []

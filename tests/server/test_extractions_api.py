"""Finding one's own actions over REST: a task "pour tea", its models, an extraction job."""

from __future__ import annotations

import numpy as np
import pytest
from fastapi.testclient import TestClient

from core.recognition import recording_accuracy
from tests.server import tea


@pytest.fixture
def taught(client: TestClient):
    """A task of one's own taught over REST, and a fourth recording (:func:`tea.teach`)."""
    return tea.teach(client)


def test_found_segments_match_the_planted_ones(client: TestClient, taught) -> None:
    test_id, truth, frames, _ = taught
    r = client.post("/api/extractions", json={"recording": test_id,
                                              "actions": ["lift", "pour"], "wait_s": 20})
    assert r.status_code == 202, r.text
    job = r.json()
    assert job["status"] == "done", job
    assert r.headers["location"] == f"/api/extractions/{job['id']}"
    result = job["result"]
    assert result["theta_estimated"] is True
    found = {s["action"]: (s["start"], s["end"]) for s in result["segments"]}
    planted = {s["action"]: (s["start"], s["end"]) for s in truth}
    assert recording_accuracy(found, planted, frames) >= 0.9, (found, planted)
    for seg in result["segments"]:
        assert np.isfinite(seg["psm_log_likelihood"]) and np.isfinite(seg["phmm_log_likelihood"])
    again = client.get(f"/api/extractions/{job['id']}").json()
    assert again["result"] == result and again["progress"]["done"] == 2


def test_theta_is_estimated_near_the_planted_one(client: TestClient, taught) -> None:
    test_id, _, _, _ = taught
    job = client.post("/api/extractions", json={"recording": test_id, "actions": ["lift"],
                                                "wait_s": 20}).json()
    (lift,) = job["result"]["segments"]
    assert np.abs(np.array(lift["theta"]) - tea.PLANTED).max() < 0.02  # [m]; teapots 4-12 cm apart


def test_models_by_id_give_the_same_segments(client: TestClient, taught) -> None:
    test_id, _, _, models = taught
    by_name = client.post("/api/extractions", json={"recording": test_id, "actions": ["pour"],
                                                    "wait_s": 20}).json()
    ids = [models[("pour", "psm")], models[("pour", "phmm")]]
    by_id = client.post("/api/extractions", json={"recording": test_id, "models": ids,
                                                  "wait_s": 20}).json()
    assert by_id["models"] == {"pour": {"psm": ids[0], "phmm": ids[1]}}
    assert by_id["result"]["segments"] == by_name["result"]["segments"]


def test_progress_events_then_the_end(client: TestClient, taught) -> None:
    test_id, _, _, _ = taught
    job = client.post("/api/extractions", json={"recording": test_id,
                                                "actions": ["lift", "pour"]}).json()
    with client.stream("GET", f"/api/extractions/{job['id']}/events") as stream:
        text = "".join(stream.iter_text())
    assert text.count("event: progress") == 3 and "event: end" in text
    assert '"status":"done"' in text.replace(" ", "")


@pytest.mark.parametrize(("body", "status", "names"), [
    ({"recording": "nope", "actions": ["lift"]}, 404, "nope"),
    ({"actions": ["juggle"]}, 404, "juggle"),
    ({"actions": ["lift"], "models": ["x"]}, 422, "one of the two"),
    ({"actions": ["lift"], "options": {"n_hypotheses": 0}}, 422, "n_hypotheses"),
    ({"actions": ["lift"], "options": {"selection": "best"}}, 422, "selection"),
    ({"actions": ["lift"], "options": {"refine": True, "wobble": 1}}, 422, "wobble"),
])
def test_bad_requests_name_the_problem(client: TestClient, taught, body, status, names) -> None:
    test_id = taught[0]
    r = client.post("/api/extractions", json={"recording": test_id, **body})
    assert r.status_code == status, r.text
    assert names in r.text
    assert client.get("/api/extractions").json() == []  # nothing was queued


def test_an_action_without_both_models_is_refused(client: TestClient, taught) -> None:
    test_id, _, _, models = taught
    r = client.post("/api/extractions", json={"recording": test_id,
                                              "models": [models[("lift", "psm")]]})
    assert r.status_code == 422 and "phmm missing" in r.json()["detail"]
    r = client.get("/api/extractions/0123456789ab")
    assert r.status_code == 404

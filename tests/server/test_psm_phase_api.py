"""A PSM's phase over REST: one's own recordings with hand paths give an arc-length PSM (the
stated default), recognition uses it; arc length asked for without a trajectory is a 422; a PSM
stored before the phase existed reads back and recognises as uniform."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fastapi.testclient import TestClient

from core.recognition import recording_accuracy
from core.semantic import PSM, uniform_state_index
from server.store import ModelRow
from server.studio.models_tab import _models_markdown
from tests.semantic import arc_reference as ref
from tests.server import tea

TOP = 100


def _own(client: TestClient, count: int, seed: int) -> list[tuple[str, tuple]]:
    """Upload and label ``count`` tea demonstrations; their ids with (events, t, path, labels)."""
    rng = np.random.default_rng(seed)
    out = []
    for theta in tea.THETAS[:count]:
        data = tea.demonstration(theta, rng)
        rid = tea.upload(client, *data[:3])
        r = client.put(f"/api/recordings/{rid}/labels", json={"segments": data[3]})
        assert r.status_code == 200, r.text
        out.append((rid, data))
    return out


def _pieces(data, action):
    events, t, path, labels = data
    for s in labels:
        if s["action"] == action:
            yield events[s["start"]:s["end"]], ref.frame_path(t, path, tea.FPS, s["start"],
                                                              s["end"])


def _uniform(events, n_states: int) -> list[int]:
    obs = [0] * n_states
    for k in np.flatnonzero(events):
        obs[uniform_state_index(len(events), n_states)[k]] = 1
    return obs


def test_a_psm_of_ones_own_paths_is_arc_length_and_recognize_uses_it(client) -> None:
    own = _own(client, 3, seed=0)
    r = client.post("/api/models", json={"kind": "psm", "action": "pour",
                                         "recordings": [rid for rid, _ in own[:2]]})
    assert r.status_code == 201, r.text
    model = r.json()
    assert model["params"]["phase"] == "arc_length" and model["params"]["n_states"] == 25
    assert "every training segment" in model["summary"]["phase_chosen"]
    assert model["body"]["psm"]["phase"] == "arc_length"
    obs = [ref.arc_observations(e, y, 25) for _, d in own[:2] for e, y in _pieces(d, "pour")]
    np.testing.assert_array_equal(model["body"]["psm"]["counts"], np.sum(obs, axis=0))
    p = ref.p_event(obs, 0.01)
    rid, (events, t, path, _) = own[2]
    n = max(40, len(events) - TOP + 1)  # one length: every window comes back
    out = client.post(f"/api/models/{model['id']}/recognize",
                      json={"recording": rid, "top": TOP, "min_length": n, "max_length": n})
    assert out.status_code == 200, out.text
    out = out.json()
    assert out["phase"] == "arc_length"
    whole = ref.frame_path(t, path, tea.FPS, 0, len(events))
    assert out["log_likelihood"] == pytest.approx(
        ref.log_likelihood(p, ref.arc_observations(events, whole, 25)), abs=1e-9)
    got = {(seg["start"], seg["end"]): seg["log_likelihood"] for seg in out["segments"]}
    assert sorted(got) == [(s, s + n) for s in range(len(events) - n + 1)]
    differ = 0
    for (s, e), v in got.items():
        arc = ref.arc_observations(events[s:e], whole[s:e], 25)
        assert v == pytest.approx(ref.log_likelihood(p, arc), abs=1e-9)
        differ += ref.log_likelihood(p, _uniform(events[s:e], 25)) != pytest.approx(v)
    assert differ > len(got) // 4  # the uniform phase would score them otherwise
    scores = [seg["log_likelihood"] for seg in out["segments"]]
    assert scores == sorted(scores, reverse=True)
    assert "phase=arc_length" in _models_markdown(
        [ModelRow(**{k: model[k] for k in ("id", "kind", "action", "recordings", "params")},
                  body=model["body"])])


def test_arc_length_without_a_trajectory_is_a_422_naming_the_recording(client) -> None:
    own = _own(client, 1, seed=1)
    events, _, _, labels = own[0][1]
    r = client.post("/api/recordings", data={"task": "pour tea", "fps": "30"},
                    files={"files": ("events.json", json.dumps(events.tolist()).encode())})
    assert r.status_code == 201, r.text
    bare = r.json()["id"]
    assert client.put(f"/api/recordings/{bare}/labels",
                      json={"segments": labels}).status_code == 200
    ids = [own[0][0], bare]
    r = client.post("/api/models", json={"kind": "psm", "action": "pour", "recordings": ids,
                                         "params": {"phase": "arc_length"}})
    assert r.status_code == 422 and bare in r.text and own[0][0] not in r.text, r.text
    assert "phase='arc_length' needs the hand's path" in r.text
    r = client.post("/api/models", json={"kind": "psm", "action": "pour", "recordings": ids})
    assert r.status_code == 201, r.text
    assert (r.json()["params"]["phase"], r.json()["params"]["n_states"]) == ("uniform", 10)
    arc = client.post("/api/models", json={"kind": "psm", "action": "pour",
                                           "recordings": ids[:1]}).json()
    r = client.post(f"/api/models/{arc['id']}/recognize", json={"recording": bare})
    assert r.status_code == 422 and bare in r.text and "trajectory" in r.text, r.text


def test_a_psm_stored_before_the_phase_existed_is_uniform(app_client_store) -> None:
    client, store, events = app_client_store
    old = {"schema": "psm/1", "n_states": 4, "n_examples": 3, "eps": 0.01,
           "counts": [3, 0, 1, 2]}
    store.add_model(ModelRow(id="old000000000", kind="psm", action="pour",
                             recordings=["milk-00"], params={"n_states": 4, "eps": 0.01},
                             body={"psm": old, "lengths": [20, 20, 20],
                                   "summary": {"segment_lengths": [20, 20]}}))
    got = client.get("/api/models/old000000000")
    assert got.status_code == 200 and PSM.from_dict(got.json()["body"]["psm"]).phase == "uniform"
    out = client.post("/api/models/old000000000/recognize", json={"recording": "milk-01"})
    assert out.status_code == 200, out.text
    p = np.clip(np.array(old["counts"]) / 3, 0.01, 0.99).tolist()
    assert (out.json()["phase"], out.json()["log_likelihood"]) == (
        "uniform", pytest.approx(ref.log_likelihood(p, _uniform(events, 4)), abs=1e-12))


@pytest.fixture
def app_client_store(settings, embedded):
    from core.io import load_recording
    from server.app import create_app

    app = create_app(settings.replace(studio=False, recordings_dir=embedded))
    with TestClient(app) as c:
        yield c, app.state.context.store, load_recording(embedded / "milk-01").events


def test_extraction_takes_psms_of_either_phase(client) -> None:
    test_id, truth, frames, models = tea.teach(client)  # default phase: arc length
    s = tea.segments(tea.PLANTED, np.random.default_rng(100))  # the test recording, again
    events, t, path, _ = tea.assemble([s["rest0"], s["pour"], s["lift"], s["rest3"]])
    whole = ref.frame_path(t, path, tea.FPS, 0, len(events))
    ids = [rid for rid in client.get("/api/models", params={"kind": "psm"}).json()[0]
           ["recordings"]]
    for phase in ("arc_length", "uniform"):
        pairs = []
        for action in tea.ACTIONS:
            r = client.post("/api/models", json={"kind": "psm", "action": action,
                                                 "recordings": ids,
                                                 "params": {"n_states": 5, "phase": phase}})
            assert r.status_code == 201, r.text
            pairs += [r.json()["id"], models[(action, "phmm")]]
        job = client.post("/api/extractions", json={"recording": test_id, "models": pairs,
                                                    "wait_s": 20}).json()
        assert job["status"] == "done", job
        found = {g["action"]: (g["start"], g["end"]) for g in job["result"]["segments"]}
        planted = {g["action"]: (g["start"], g["end"]) for g in truth}
        assert recording_accuracy(found, planted, frames) >= 0.9, (phase, found, planted)
        for g, psm_id in zip(job["result"]["segments"], pairs[::2], strict=True):
            p = PSM.from_dict(client.get(f"/api/models/{psm_id}").json()["body"]["psm"])
            assert p.phase == phase
            a, b = g["start"], g["end"]
            obs = (ref.arc_observations(events[a:b], whole[a:b], 5) if phase == "arc_length"
                   else _uniform(events[a:b], 5))
            assert g["psm_log_likelihood"] == pytest.approx(
                ref.log_likelihood(p.p_event.tolist(), obs), abs=1e-9)

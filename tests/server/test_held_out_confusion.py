"""The Models tab's confusion matrix is scored on recordings its PSMs were not trained on.

Six recordings are labelled reach / pour / withdraw with events of a pattern of each action's
own (reach: early in the segment, pour: dense, withdraw: late) and noise. PSMs are trained
over REST; the held-out confusion must (1) split the labelled recordings into two disjoint
parts, (2) equal a confusion computed here from the split alone (PSMs of the stored ones'
settings, their phase included: uniform, or the arc length of the segment's path, by the loop
references of tests/semantic/arc_reference.py, on the training part's segments, each
held-out segment given to the PSM with the highest Eq. (15)-(16) log-likelihood), and (3)
leave out an action that only held-out recordings have: no PSM can be trained on it.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from fastapi.testclient import TestClient

from core.errors import InvalidData, InvalidParameter
from core.io import Segment, save_recording
from core.semantic import observations
from server.app import create_app
from server.services import models
from tests.semantic import arc_reference as ref
from tests.server.conftest import make_recording

ACTIONS = ("reach", "pour", "withdraw")
FRAMES = 90


def _recording(i: int):
    rng = np.random.default_rng(100 + i)
    rec = make_recording(f"milk-{i:02d}", "milk", frames=FRAMES, seed=i, video=False)
    cuts = np.sort(rng.choice(np.arange(20, 70), size=2, replace=False))
    bounds = [0, int(cuts[0]), int(cuts[1]) if cuts[1] - cuts[0] >= 12 else int(cuts[0]) + 12,
              FRAMES]
    events = (rng.random(FRAMES) < 0.05).astype(np.uint8)
    for k, action in enumerate(ACTIONS):
        s, e = bounds[k], bounds[k + 1]
        part = np.linspace(0, 1, e - s, endpoint=False)
        where = {"reach": part < 0.3, "pour": rng.random(e - s) < 0.6, "withdraw": part > 0.7}
        events[s:e] |= where[action].astype(np.uint8)
    labels = tuple(Segment(a, bounds[k], bounds[k + 1]) for k, a in enumerate(ACTIONS))
    u = 3.0 * (rec.t / rec.t[-1]) ** 3  # a hand that speeds up: arc length is not time
    position = np.stack([np.sin(u), np.cos(u), 0.1 * u], axis=1)
    return replace(rec, events=events, labels=labels, position=position)


@pytest.fixture
def app_client(settings, tmp_path):
    root = tmp_path / "recordings"
    for i in range(6):
        save_recording(root, _recording(i))
    app = create_app(settings.replace(studio=False, recordings_dir=root))
    with TestClient(app) as client:
        yield app, client


def _train_over_rest(client, n_states: int = 6, phase: str = "uniform") -> None:
    ids = [f"milk-{i:02d}" for i in range(6)]
    for action in ACTIONS:
        r = client.post("/api/models", json={"kind": "psm", "action": action, "recordings": ids,
                                             "params": {"n_states": n_states, "phase": phase}})
        assert r.status_code == 201, r.text
        assert r.json()["params"]["phase"] == phase


def _independent(client, train, test, n_states, phase):
    def segments(rid):
        return client.get(f"/api/recordings/{rid}/labels").json()["segments"]

    def obs(rid, s):  # O of the segment, uniform (Eq. (3)) or by its path's arc length
        rec = _recording(int(rid[-2:]))
        e = rec.events[s["start"]:s["end"]]
        if phase == "uniform":
            return observations(e, n_states)
        return ref.arc_observations(e, ref.frame_path(rec.t, rec.position, rec.fps,
                                                      s["start"], s["end"]), n_states)

    p = {a: ref.p_event([obs(r, s) for r in train for s in segments(r) if s["action"] == a],
                        0.01) for a in ACTIONS}
    counts = np.zeros((3, 3), np.int64)
    for rid in test:
        for s in segments(rid):
            ll = [ref.log_likelihood(p[a], list(obs(rid, s))) for a in ACTIONS]
            counts[ACTIONS.index(s["action"]), int(np.argmax(ll))] += 1
    return counts


@pytest.mark.parametrize("phase", ["uniform", "arc_length"])
def test_the_matrix_scores_held_out_recordings_with_psms_trained_on_the_rest(app_client, phase
                                                                            ) -> None:
    app, client = app_client
    _train_over_rest(client, phase=phase)
    ctx = app.state.context
    result = models.psm_held_out_confusion(ctx, np.random.default_rng(0))
    labelled = {f"milk-{i:02d}" for i in range(6)}
    assert set(result.train_ids).isdisjoint(result.test_ids)
    assert set(result.train_ids) | set(result.test_ids) == labelled
    assert len(result.test_ids) == 2  # ceil(0.3 * 6)
    assert result.actions == tuple(sorted(ACTIONS))
    want = _independent(client, result.train_ids, result.test_ids, 6, phase)
    order = [ACTIONS.index(a) for a in result.actions]
    np.testing.assert_array_equal(result.counts, want[np.ix_(order, order)])
    assert result.counts.sum() == 3 * len(result.test_ids)
    other = models.psm_held_out_confusion(ctx, np.random.default_rng(1))
    assert other.test_ids != result.test_ids  # the split is drawn by the generator given


def test_an_action_only_held_out_recordings_have_gets_no_psm(app_client) -> None:
    app, client = app_client
    _train_over_rest(client)
    ctx = app.state.context
    split = models.psm_held_out_confusion(ctx, np.random.default_rng(0))
    for rid in split.test_ids:  # "stir" only in the held-out part: there is nothing to train on
        segs = client.get(f"/api/recordings/{rid}/labels").json()["segments"]
        segs[0] = {**segs[0], "action": "stir"}
        assert client.put(f"/api/recordings/{rid}/labels", json={"segments": segs}).status_code \
            == 200
    ids = list(split.train_ids + split.test_ids)
    assert client.post("/api/models", json={"kind": "psm", "action": "stir", "recordings": ids,
                                            "params": {"n_states": 6}}).status_code == 201
    result = models.psm_held_out_confusion(ctx, np.random.default_rng(0))
    assert result.test_ids == split.test_ids
    assert "stir" not in result.actions
    assert any(x.startswith("stir: ") for x in result.left_out), result.left_out


def test_a_held_out_confusion_needs_psms_two_recordings_and_a_share_in_0_1(app_client) -> None:
    app, client = app_client
    ctx = app.state.context
    with pytest.raises(InvalidData, match="no PSM"):
        models.psm_held_out_confusion(ctx, np.random.default_rng(0))
    _train_over_rest(client)
    for bad in (0.0, 1.0, float("nan")):
        with pytest.raises(InvalidParameter, match="held_out"):
            models.psm_held_out_confusion(ctx, np.random.default_rng(0), held_out=bad)

"""Labels exported and imported over REST (JSON and CSV) through the labels service."""

from __future__ import annotations

import pytest

from server.services import labels

SEGMENTS = [{"action": "pour", "start": 3, "end": 20}, {"action": "pour", "start": 30, "end": 40},
            {"action": "reach", "start": 0, "end": 9}]


def _stored(client, rid: str) -> list[dict]:
    return client.get(f"/api/recordings/{rid}/labels").json()["segments"]


@pytest.mark.parametrize("fmt", ["json", "csv"])
def test_export_then_import_round_trips_the_labels(client, fmt: str) -> None:
    client.put("/api/recordings/milk-00/labels", json={"segments": SEGMENTS})
    before = _stored(client, "milk-00")
    exported = client.get(f"/api/recordings/milk-00/labels/file?format={fmt}")
    assert exported.status_code == 200, exported.text
    assert f"milk-00-labels.{fmt}" in exported.headers["content-disposition"]
    client.put("/api/recordings/milk-01/labels", json={"segments": []})
    r = client.put(f"/api/recordings/milk-01/labels/file?format={fmt}",
                   files={"file": (f"x.{fmt}", exported.content)})
    assert r.status_code == 200, r.text
    assert _stored(client, "milk-01") == before == sorted(
        SEGMENTS, key=lambda s: (s["start"], s["action"]))


def test_a_bad_import_is_a_422_naming_the_row_and_changes_nothing(client) -> None:
    client.put("/api/recordings/milk-00/labels", json={"segments": SEGMENTS})
    before = _stored(client, "milk-00")
    for body, message in ((b"action,start,end\npour,3,x\n", "line 2"),
                          (b"action,start,end\npour,3,999\n", "999")):
        r = client.put("/api/recordings/milk-00/labels/file?format=csv",
                       files={"file": ("x.csv", body)})
        assert r.status_code == 422 and message in r.text, r.text
    assert _stored(client, "milk-00") == before
    r = client.put("/api/recordings/nope/labels/file?format=csv",
                   files={"file": ("x.csv", b"action,start,end\n")})
    assert r.status_code == 404
    assert client.get("/api/recordings/milk-00/labels/file?format=xlsx").status_code == 422


def test_segments_shorter_than_a_model_needs_are_named() -> None:
    from core.io import Segment
    from core.semantic.events import min_sequence_length
    from core.semantic.psm import DEFAULT_STATES

    # a PSM needs max(2, N_s) event samples (Eq. (1)); the default N_s is never below 10
    need = max(2, DEFAULT_STATES["uniform"])
    assert labels.MIN_MODEL_FRAMES == need == min_sequence_length(DEFAULT_STATES["uniform"])
    segs = [Segment("pour", 0, need - 1), Segment("pour", 20, 20 + need)]
    assert labels.too_short(segs) == segs[:1]

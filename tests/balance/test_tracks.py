import json

import numpy as np
import pytest

from core.balance.skeleton import demonstrate
from core.balance.tracks import (
    PARTS,
    tracks_from_csv,
    tracks_from_json,
    tracks_to_csv,
    tracks_to_json,
    validate_tracks,
)
from core.errors import InvalidParameter, RecordingFormatError


@pytest.fixture(scope="module")
def tracks():
    return demonstrate("boxing", np.random.default_rng(0))


def test_demonstrations_are_30hz_unit_quaternion_tracks_of_every_part(tracks):
    assert tracks.fps == 30.0 and tracks.parts == PARTS
    np.testing.assert_allclose(np.linalg.norm(tracks.orientation, axis=-1), 1.0)
    assert tracks.frames == tracks.position.shape[0] > 100


def test_tracker_noise_has_the_requested_size():
    clean = demonstrate("waving_squat", np.random.default_rng(1), 0.0, 0.0)
    noisy = demonstrate("waving_squat", np.random.default_rng(1), 0.02, 0.0)
    assert np.std(noisy.position - clean.position) == pytest.approx(0.02, rel=0.05)
    with pytest.raises(InvalidParameter, match="motion"):
        demonstrate("dance", np.random.default_rng(0))


def test_json_and_csv_round_trip(tracks):
    for back in (tracks_from_json(tracks_to_json(tracks)), tracks_from_csv(tracks_to_csv(tracks))):
        assert back.parts == tracks.parts and back.fps == pytest.approx(tracks.fps)
        np.testing.assert_allclose(back.position, tracks.position, atol=1e-12)
        np.testing.assert_allclose(back.orientation, tracks.orientation, atol=1e-12)


def _doc(tracks) -> dict:
    return json.loads(tracks_to_json(tracks))


@pytest.mark.parametrize("change, message", [
    (lambda d: d.pop("fps"), "lacks"),
    (lambda d: d.update(fps=-1), "fps"),
    (lambda d: d.update(colour="red"), "unknown"),
    (lambda d: d.update(parts=d["parts"][1:]), "missing|shape"),
    (lambda d: d["position"][0][0].__setitem__(0, float("nan")), "finite"),
    (lambda d: d["orientation"][0][0].__setitem__(0, 5.0), "unit norm"),
])
def test_bad_json_uploads_are_rejected_with_a_named_reason(tracks, change, message):
    doc = _doc(tracks)
    change(doc)
    with pytest.raises(RecordingFormatError, match=message):
        tracks_from_json(json.dumps(doc))


def test_bad_csv_uploads_are_rejected(tracks):
    text = tracks_to_csv(tracks)
    lines = text.splitlines()
    with pytest.raises(RecordingFormatError, match="header"):
        tracks_from_csv("x,y\n1,2\n3,4\n")
    uneven = [lines[0], lines[1], lines[3], lines[4]]
    with pytest.raises(RecordingFormatError, match="even"):
        tracks_from_csv("\n".join(uneven))
    with pytest.raises(RecordingFormatError, match="numeric"):
        tracks_from_csv("\n".join([lines[0], lines[1].replace(",", ",abc", 1), lines[2]]))
    with pytest.raises(RecordingFormatError, match="JSON"):
        tracks_from_json("{not json")
    with pytest.raises(RecordingFormatError, match="missing"):
        validate_tracks(30.0, ["pelvis"], np.zeros((2, 1, 3)), np.zeros((2, 1, 4)))

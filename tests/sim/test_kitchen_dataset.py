import numpy as np
import pytest

import core.sim.kitchen_dataset as kd
from core.errors import InvalidParameter, RecordingFormatError
from core.io import load_recording, read_depth, read_rgb, validate_recording
from core.sim.kitchen import ACTIONS


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("kitchen")
    progress = []
    paths = kd.generate_kitchen(out, seed=7, tasks=("box",), count=1,
                                on_progress=lambda s, m: progress.append((s, dict(m))))
    return out, paths, progress


def test_generated_recording_validates_and_has_three_actions(built):
    out, paths, progress = built
    assert [p.name for p in paths] == ["box-000"]
    assert progress == [(1, {"done": 1.0, "total": 1.0})]
    validate_recording(paths[0])
    rec = load_recording(paths[0])
    assert tuple(s.action for s in rec.labels) == ACTIONS["box"]
    assert rec.labels[0].start == 0 and rec.labels[-1].end == rec.frame_count
    assert read_rgb(rec).shape == (rec.frame_count, 240, 320, 3)
    assert rec.t[-1] >= (rec.frame_count - 1) / rec.fps - 0.01  # 100 Hz path spans the video
    assert rec.gt_contacts.shape[0] == rec.events.shape[0] == rec.frame_count


def test_generation_is_deterministic_from_the_seed(built):
    _, paths, _ = built
    disk = load_recording(paths[0])
    again = kd.make_recording("box", 0, seed=7)
    for name in ("t", "position", "object_position", "events", "relations", "gt_contacts"):
        np.testing.assert_array_equal(getattr(again, name), getattr(disk, name), err_msg=name)
    np.testing.assert_array_equal(again.depth, read_depth(disk))
    other = kd.make_recording("box", 0, seed=8)
    assert other.frame_count != disk.frame_count or not np.array_equal(other.position,
                                                                      disk.position)


def test_second_run_skips_valid_recordings(built, monkeypatch):
    out, paths, _ = built

    def boom(*a, **k):
        raise AssertionError("regenerated a cached recording")

    monkeypatch.setattr(kd, "make_recording", boom)
    assert kd.generate_kitchen(out, seed=7, tasks=("box",), count=1) == paths


def test_corrupted_recording_fails_validation_and_is_rebuilt(built, monkeypatch):
    out, paths, _ = built
    depth = paths[0] / "depth.npz"
    original = depth.read_bytes()
    depth.write_bytes(original[:1000])
    with pytest.raises(RecordingFormatError, match="depth.npz"):
        validate_recording(paths[0])
    calls = []
    real = kd.make_recording

    def counting(*a, **k):
        calls.append(a)
        return real(*a, **k)

    monkeypatch.setattr(kd, "make_recording", counting)
    kd.generate_kitchen(out, seed=7, tasks=("box",), count=1)
    assert calls == [("box", 0, 7)]
    validate_recording(paths[0])
    assert depth.read_bytes() == original  # rebuilt identically


def test_bad_arguments_are_refused(tmp_path):
    with pytest.raises(InvalidParameter, match="tasks"):
        kd.generate_kitchen(tmp_path, tasks=("laundry",))
    with pytest.raises(InvalidParameter, match="unknown"):
        kd.make_recording("laundry", 0)


def test_counts_follow_the_thesis():
    assert kd.KITCHEN_COUNTS == {"milk": 20, "cereal": 23, "box": 21, "bottle": 20, "peg": 12}

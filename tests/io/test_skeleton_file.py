from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from core.errors import InvalidData, NotFound, RecordingFormatError
from core.io import (
    Recording,
    RecordingLimits,
    Segment,
    check_recording,
    load_recording,
    save_recording,
    segment_skeleton,
)
from core.motion import REQUIRED_JOINTS, SkeletonStream

RATE, FPS = 120.0, 30.0


def _stream(seconds=3.0, rate=RATE, with_q=True, seed=0):
    t = np.arange(int(seconds * rate) + 1) / rate
    rng = np.random.default_rng(seed)
    pos = rng.normal(size=(len(t), len(REQUIRED_JOINTS), 3))
    q = rng.normal(size=(len(t), len(REQUIRED_JOINTS), 4)) if with_q else None
    if q is not None:
        q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return SkeletonStream(t, pos, REQUIRED_JOINTS, q)


def _rec(stream, rid="motion-000"):
    frames = int(np.floor(stream.t[-1] * FPS + 1e-9)) + 1
    return Recording(id=rid, task="other", source="uploaded", fps=FPS, frame_count=frames,
                     skeleton=stream)


def test_a_skeleton_is_saved_and_loaded_as_it_was(tmp_path) -> None:
    stream = _stream()
    folder = save_recording(tmp_path, _rec(stream))
    meta = json.loads((folder / "recording.json").read_text())
    assert meta["files"] == ["skeleton.npz"]
    rec = load_recording(folder)
    assert rec.skeleton is not None and rec.skeleton.joints == REQUIRED_JOINTS
    np.testing.assert_array_equal(rec.skeleton.t, stream.t)
    np.testing.assert_array_equal(rec.skeleton.positions, stream.positions)
    np.testing.assert_allclose(rec.skeleton.orientations, stream.orientations, atol=1e-15)
    assert load_recording(save_recording(tmp_path, _rec(_stream(with_q=False), "m1"))
                          ).skeleton.orientations is None


def test_a_segment_maps_frames_of_the_frame_clock_onto_the_streams_own_times(tmp_path) -> None:
    rec = load_recording(save_recording(tmp_path, _rec(_stream())))
    part = segment_skeleton(rec, Segment("other", 30, 60))  # frames 30..59: [1.0, 2.0) s
    assert part.frames == 120 and part.t[0] == pytest.approx(1.0)
    assert part.t[-1] == pytest.approx(2.0 - 1 / RATE)
    np.testing.assert_array_equal(part.positions, rec.skeleton.positions[120:240])
    slow = load_recording(save_recording(tmp_path, _rec(_stream(rate=20.0), "slow")))
    with pytest.raises(InvalidData, match="holds 1 skeleton samples"):
        segment_skeleton(slow, Segment("other", 1, 2))  # [1/30, 2/30) s: the sample at 0.05 s
    bare = Recording(id="x", task="other", source="uploaded", fps=FPS, frame_count=3)
    with pytest.raises(NotFound, match="has no skeleton"):
        segment_skeleton(bare, Segment("other", 0, 2))


def _write(folder: Path, **arrays):
    np.savez(folder / "skeleton.npz", **arrays)


@pytest.mark.parametrize(("change", "words"), [
    (lambda a: a["positions"].__setitem__((7, 2, 1), np.nan),
     "positions has NaN or inf at sample 7, joint 'l_wrist'"),
    (lambda a: a.__setitem__("joints", np.array(["hips"] + list(a["joints"][1:]))),
     "not canonical"),
    (lambda a: a.__setitem__("t", a["t"] / 10.0), "over 1000 Hz"),
    (lambda a: a.__setitem__("t", a["t"] * 0.5), "covers"),
    (lambda a: a.__setitem__("orientations", a["orientations"][:, :3]),
     "orientations must be"),
    (lambda a: a.__setitem__("positions", a["positions"].astype(np.int64)),
     "must be floats"),
    (lambda a: a.__setitem__("extra", np.zeros(3)), "arrays"),
])
def test_bad_skeleton_files_are_refused_naming_the_problem(tmp_path, change, words) -> None:
    folder = save_recording(tmp_path, _rec(_stream()))
    with np.load(folder / "skeleton.npz") as f:
        arrays = dict(f)
    change(arrays)
    _write(folder, **arrays)
    with pytest.raises(RecordingFormatError, match=words):
        check_recording(folder)


def test_the_declared_size_is_checked_before_reading(tmp_path) -> None:
    folder = save_recording(tmp_path, _rec(_stream()))
    with pytest.raises(RecordingFormatError, match="uncompressed size"):
        check_recording(folder, limits=RecordingLimits(max_uncompressed_bytes=10_000))


def test_a_bad_skeleton_is_not_saved(tmp_path) -> None:
    s = _stream()
    pos = s.positions.copy()
    pos[3, 0, 0] = np.inf
    bad = SkeletonStream(s.t, pos, s.joints, s.orientations)
    with pytest.raises(RecordingFormatError):
        save_recording(tmp_path, _rec(bad))
    assert list(tmp_path.iterdir()) == []

import json
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import core.io as cio
from core.errors import NotFound, RecordingFormatError, StoreError
from core.io import (
    CameraIntrinsics,
    Recording,
    RecordingLimits,
    Segment,
    frame_to_sample,
    list_recordings,
    load_recording,
    read_depth,
    read_frame,
    read_rgb,
    save_recording,
    segment_samples,
    validate_recording,
)

T, H, W = 24, 48, 64


def _smooth_video(rng: np.random.Generator) -> np.ndarray:
    """A video that a lossy codec keeps well: smooth gradients moving over frames."""
    y, x = np.mgrid[0:H, 0:W]
    frames = []
    for k in range(T):
        r = 128 + 100 * np.sin((x + 2 * k) / 9.0)
        g = 128 + 100 * np.cos((y - k) / 7.0)
        b = np.full_like(r, 60 + 4 * k)
        frames.append(np.stack([r, g, b], axis=-1))
    return np.clip(np.stack(frames), 0, 255).astype(np.uint8)


def _rec(rng: np.random.Generator, **kw) -> Recording:
    t = np.arange(0, (T - 1) / 30 + 0.011, 0.01)
    base = dict(
        id="demo-1", task="milk", source="uploaded", fps=30.0, frame_count=T,
        labels=(Segment("reach", 0, 8), Segment("pour", 8, 18), Segment("withdraw", 18, T)),
        label_source="user", t=t, position=rng.normal(size=(len(t), 3)),
        object_position=np.array([0.1, 0.2, 0.0]),
        events=(rng.random(T) < 0.2).astype(np.uint8),
        relations=rng.choice(np.array([1, 2, 9], np.int8), size=(T, 3)),
        pairs=np.array([[1, 2], [1, 3], [2, 3]], np.int32),
        gt_contacts=(rng.random((T, 2)) < 0.5).astype(np.uint8),
        gt_pairs=np.array([["hand", "box"], ["box", "table"]]),
        camera=CameraIntrinsics.from_fovy(W, H, 45.0),
        rgb=_smooth_video(rng), depth=rng.uniform(0.5, 2.0, (T, H, W)).astype(np.float32),
    )
    base.update(kw)
    return Recording(**base)


@pytest.fixture
def rng():
    return np.random.default_rng(0)


def test_all_names_exist():
    for name in cio.__all__:
        assert hasattr(cio, name), name


def test_round_trip_keeps_arrays_labels_and_camera(tmp_path, rng):
    rec = _rec(rng)
    path = save_recording(tmp_path, rec)
    back = load_recording(path)
    for name in ("t", "position", "object_position", "events", "relations", "pairs",
                 "gt_contacts"):
        np.testing.assert_array_equal(getattr(back, name), getattr(rec, name), err_msg=name)
    np.testing.assert_array_equal(back.gt_pairs, rec.gt_pairs)
    assert back.labels == rec.labels and back.camera == rec.camera
    assert set(back.files) == {"trajectory.npz", "events.npz", "rgb.mp4", "depth.npz",
                               "gt_contacts.npz"}


def test_depth_is_stored_in_millimetres(tmp_path, rng):
    rec = _rec(rng)
    back = load_recording(save_recording(tmp_path, rec))
    d = read_depth(back)
    assert d.dtype == np.float32
    assert np.abs(d - rec.depth).max() <= 0.0005 + 1e-6


def test_mp4_reads_back_with_opencv_within_codec_loss(tmp_path, rng):
    rec = _rec(rng)
    back = load_recording(save_recording(tmp_path, rec))
    frames = read_rgb(back)
    assert frames.shape == rec.rgb.shape and frames.dtype == np.uint8
    mse = np.mean((frames.astype(float) - rec.rgb.astype(float)) ** 2)
    assert 10 * np.log10(255.0**2 / mse) > 25.0  # PSNR [dB]


def test_read_frame_equals_sequential_decoding(tmp_path, rng):
    back = load_recording(save_recording(tmp_path, _rec(rng)))
    frames = read_rgb(back)
    for k in (0, 7, T - 1):
        np.testing.assert_array_equal(read_frame(back, k), frames[k])
    with pytest.raises(NotFound, match="frame 24"):
        read_frame(back, T)


def test_npz_video_format_is_lossless(tmp_path, rng):
    rec = _rec(rng)
    back = load_recording(save_recording(tmp_path, rec, video_format="npz"))
    np.testing.assert_array_equal(read_rgb(back), rec.rgb)
    np.testing.assert_array_equal(read_depth(back), rec.depth)


def test_labels_map_to_trajectory_samples_on_the_shared_clock(rng):
    rec = _rec(rng)
    seg = rec.labels[1]
    sl = segment_samples(rec, seg)
    assert np.all(rec.t[sl] >= seg.start / rec.fps - 1e-9)
    assert np.all(rec.t[sl] < seg.end / rec.fps)
    k = np.arange(T)
    idx = frame_to_sample(rec, k)
    assert np.all(np.abs(rec.t[idx] - k / rec.fps) <= 0.005 + 1e-9)


def test_existing_recording_is_not_overwritten_silently(tmp_path, rng):
    rec = _rec(rng)
    save_recording(tmp_path, rec)
    with pytest.raises(StoreError, match="exists"):
        save_recording(tmp_path, rec)
    save_recording(tmp_path, replace(rec, task="cereal"), overwrite=True)
    assert load_recording(tmp_path / rec.id).task == "cereal"


def test_invalid_recording_leaves_nothing_behind(tmp_path, rng):
    bad = _rec(rng, events=np.zeros(T + 1, np.uint8))
    with pytest.raises(RecordingFormatError, match=r"events.npz\['events'\]"):
        save_recording(tmp_path, bad)
    assert list(tmp_path.iterdir()) == []


def test_list_recordings_skips_hidden_and_foreign_folders(tmp_path, rng):
    save_recording(tmp_path, _rec(rng))
    (tmp_path / ".tmp-half").mkdir()
    (tmp_path / "notes").mkdir()
    assert [p.name for p in list_recordings(tmp_path)] == ["demo-1"]
    assert list_recordings(tmp_path / "missing") == []


def test_loose_files_validate_like_a_folder(tmp_path, rng):
    folder = save_recording(tmp_path / "store", _rec(rng))
    staged = tmp_path / "upload"
    staged.mkdir()
    files = {}
    for p in folder.iterdir():
        dst = staged / f"part-{p.name}.bin"  # uploads keep their own temporary names
        shutil.copy(p, dst)
        files[p.name] = dst
    assert validate_recording(files)["id"] == "demo-1"
    with pytest.raises(RecordingFormatError, match="unknown file"):
        validate_recording({**files, "evil.npy": staged / "x"})


# ----------------------------------------------------------------------------- failures


@pytest.fixture
def saved(tmp_path, rng) -> Path:
    return save_recording(tmp_path, _rec(rng))


def _edit_meta(path: Path, **changes) -> None:
    meta = json.loads((path / "recording.json").read_text())
    meta.update(changes)
    (path / "recording.json").write_text(json.dumps(meta))


def test_truncated_npz_fails_naming_the_file(saved):
    data = (saved / "trajectory.npz").read_bytes()
    (saved / "trajectory.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(RecordingFormatError, match="trajectory.npz"):
        validate_recording(saved)


def test_truncated_video_fails_on_frame_count(saved):
    data = (saved / "rgb.mp4").read_bytes()
    (saved / "rgb.mp4").write_bytes(data[: len(data) // 3])
    with pytest.raises(RecordingFormatError, match="rgb.mp4"):
        validate_recording(saved)


@pytest.mark.parametrize(
    ("labels", "message"),
    [
        ([{"action": "reach", "start": 0, "end": 25}], r"0 <= start < end <= 24"),
        ([{"action": "reach", "start": 5, "end": 5}], r"0 <= start < end"),
        ([{"action": "reach", "start": 0, "end": 10}, {"action": "reach", "start": 9, "end": 12}],
         "overlap"),
        ([{"action": "reach", "start": 0}], r"\{action, start, end\}"),
        ([{"action": "reach", "start": 0.5, "end": 3}], "integer"),
    ],
)
def test_bad_labels_fail_with_the_reason(saved, labels, message):
    _edit_meta(saved, labels=labels)
    with pytest.raises(RecordingFormatError, match=message):
        validate_recording(saved)


def test_labels_of_different_actions_may_overlap(saved):
    labels = [{"action": "reach", "start": 0, "end": 10},
              {"action": "grasp", "start": 5, "end": 12}]
    _edit_meta(saved, labels=labels)
    assert validate_recording(saved)["labels"] == labels


def test_any_task_that_follows_the_name_rule_is_valid(saved):
    _edit_meta(saved, task="pour tea")
    assert validate_recording(saved)["task"] == "pour tea"
    with pytest.raises(RecordingFormatError, match="pour tea.*known tasks"):
        validate_recording(saved, tasks=("milk",))  # a caller may still close the list
    _edit_meta(saved, task="pour  tea")
    with pytest.raises(RecordingFormatError, match="not a valid name"):
        validate_recording(saved)


def test_frame_count_disagreement_fails(saved):
    _edit_meta(saved, frame_count=T - 1, labels=[])
    with pytest.raises(RecordingFormatError, match="24 frames but frame_count is 23|'events'"):
        validate_recording(saved)


def test_nan_in_trajectory_fails(saved):
    with np.load(saved / "trajectory.npz") as z:
        arrays = dict(z)
    arrays["position"][3, 1] = np.nan
    np.savez(saved / "trajectory.npz", **arrays)
    with pytest.raises(RecordingFormatError, match=r"position.*NaN"):
        validate_recording(saved)


def test_pickled_object_arrays_are_refused(saved):
    np.savez(saved / "events.npz", events=np.array([None] * T, dtype=object))
    with pytest.raises(RecordingFormatError, match="events.npz"):
        validate_recording(saved)


def test_bad_relation_codes_fail(saved):
    with np.load(saved / "events.npz") as z:
        arrays = dict(z)
    arrays["relations"][0, 0] = 3
    np.savez(saved / "events.npz", **arrays)
    with pytest.raises(RecordingFormatError, match="codes must be in"):
        validate_recording(saved)


def test_unlisted_and_missing_files_fail(saved):
    meta = json.loads((saved / "recording.json").read_text())
    _edit_meta(saved, files=[f for f in meta["files"] if f != "events.npz"])
    with pytest.raises(RecordingFormatError, match="events.npz: present but not listed"):
        validate_recording(saved)
    _edit_meta(saved, files=meta["files"])
    (saved / "events.npz").unlink()
    with pytest.raises(RecordingFormatError, match="events.npz: listed .* but missing"):
        validate_recording(saved)


def test_size_limits_are_parameters(saved):
    with pytest.raises(RecordingFormatError, match="exceeds the limit"):
        validate_recording(saved, limits=RecordingLimits(max_file_bytes=100))
    with pytest.raises(RecordingFormatError, match="frame_count"):
        validate_recording(saved, limits=RecordingLimits(max_frames=10))


def test_depth_needs_camera_intrinsics(saved):
    meta = json.loads((saved / "recording.json").read_text())
    del meta["camera"]
    (saved / "recording.json").write_text(json.dumps(meta))
    with pytest.raises(RecordingFormatError, match="camera intrinsics are required"):
        validate_recording(saved)


def test_not_json_fails(saved):
    (saved / "recording.json").write_text("{not json")
    with pytest.raises(RecordingFormatError, match="recording.json: not valid"):
        validate_recording(saved)

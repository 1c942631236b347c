"""core.io.video: the streamed decode equals OpenCV's own, single frames equal the full decode."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from core.errors import InvalidParameter, NotFound, RecordingFormatError
from core.io import (
    CameraIntrinsics,
    FrameReader,
    Recording,
    RecordingLimits,
    iter_rgb,
    iter_video,
    load_recording,
    read_frame,
    read_rgb,
    save_recording,
    scan_video,
    validate_recording,
    write_mp4,
)

T, H, W = 20, 40, 56


def _frames() -> np.ndarray:
    y, x = np.mgrid[0:H, 0:W]
    out = [np.stack([128 + 100 * np.sin((x + 3 * k) / 8.0), 128 + 90 * np.cos((y - k) / 6.0),
                     np.full_like(x, 40.0 + 9 * k)], axis=-1) for k in range(T)]
    return np.clip(np.stack(out), 0, 255).astype(np.uint8)


def _plain_decode(path: Path) -> list[np.ndarray]:
    """The reference: OpenCV's capture read to the end, BGR turned to RGB."""
    cap = cv2.VideoCapture(str(path))
    frames = []
    ok, bgr = cap.read()
    while ok:
        frames.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
        ok, bgr = cap.read()
    cap.release()
    return frames


def _write_avi(path: Path, rgb: np.ndarray) -> Path:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (W, H))
    for frame in rgb:
        writer.write(np.ascontiguousarray(frame[:, :, ::-1]))
    writer.release()
    return path


@pytest.fixture(params=["mp4", "avi"])
def video(request, tmp_path: Path) -> Path:
    if request.param == "mp4":
        path = tmp_path / "v.mp4"
        write_mp4(path, _frames(), 30.0)
        return path
    return _write_avi(tmp_path / "v.avi", _frames())


def test_iter_video_equals_a_plain_opencv_decode(video: Path) -> None:
    reference = _plain_decode(video)
    streamed = list(iter_video(video))
    assert len(streamed) == len(reference) == T
    for k, (a, b) in enumerate(zip(streamed, reference, strict=True)):
        np.testing.assert_array_equal(a, b, err_msg=f"frame {k}")


def test_scan_counts_and_measures_like_the_decode(video: Path) -> None:
    info = scan_video(video)
    assert (info.frames, info.height, info.width) == (T, H, W)


def test_frame_limit_is_checked_while_streaming(video: Path) -> None:
    got = []
    with pytest.raises(RecordingFormatError, match="more than 5 frames"):
        for frame in iter_video(video, limits=RecordingLimits(max_frames=5)):
            got.append(frame)
    assert len(got) == 5  # the first five arrived before the sixth was refused
    with pytest.raises(RecordingFormatError, match="more than 5 frames"):
        scan_video(video, limits=RecordingLimits(max_frames=5))


def test_frame_size_limit_names_the_size(video: Path) -> None:
    with pytest.raises(RecordingFormatError, match=f"frame size {W}x{H} exceeds 32x1080"):
        scan_video(video, name="clip", limits=RecordingLimits(max_width=32))
    with pytest.raises(RecordingFormatError, match="exceeds 32x1080"):
        next(iter_video(video, limits=RecordingLimits(max_width=32)))


def test_garbage_is_not_a_video(tmp_path: Path) -> None:
    path = tmp_path / "x.mp4"
    path.write_bytes(b"\x00\x00\x00 ftypisom" + b"x" * 300)
    with pytest.raises(RecordingFormatError, match="x.mp4: cannot be opened as a video"):
        scan_video(path)


def _rec(rid: str = "v-1") -> Recording:
    rng = np.random.default_rng(3)
    return Recording(id=rid, task="milk", source="generated", fps=30.0, frame_count=T,
                     events=np.zeros(T, np.uint8), camera=CameraIntrinsics.from_fovy(W, H, 45.0),
                     rgb=_frames(), depth=rng.uniform(0.5, 2.0, (T, H, W)).astype(np.float32))


@pytest.mark.parametrize("video_format", ["mp4", "npz"])
def test_single_frames_equal_the_full_decode(tmp_path: Path, video_format: str) -> None:
    back = load_recording(save_recording(tmp_path, _rec(), video_format=video_format))
    if video_format == "npz":  # the reference is the array as numpy loads it
        with np.load(back.path / "rgbd.npz") as z:
            full = z["rgb"]
    else:
        full = np.stack(_plain_decode(back.path / "rgb.mp4"))
    np.testing.assert_array_equal(read_rgb(back), full)
    np.testing.assert_array_equal(np.stack(list(iter_rgb(back))), full)
    for k in (0, 1, 9, T - 1):
        np.testing.assert_array_equal(read_frame(back, k), full[k], err_msg=f"frame {k}")
    with FrameReader(back) as reader:  # on, back, on, a jump: the cursor's moves
        for k in (4, 5, 6, 2, 3, T - 1, 0):
            np.testing.assert_array_equal(reader.frame(k), full[k], err_msg=f"frame {k}")
    with pytest.raises(NotFound, match=f"frame {T} does not exist"):
        read_frame(back, T)


def test_a_recording_may_hold_an_avi(tmp_path: Path) -> None:
    folder = save_recording(tmp_path, Recording(id="a-1", task="milk", source="uploaded",
                                                fps=30.0, frame_count=T,
                                                events=np.zeros(T, np.uint8)))
    _write_avi(folder / "rgb.avi", _frames())
    meta = json.loads((folder / "recording.json").read_text())
    meta["files"].append("rgb.avi")
    (folder / "recording.json").write_text(json.dumps(meta))
    rec = load_recording(folder)
    assert rec.video_file == "rgb.avi" and rec.has_video
    reference = np.stack(_plain_decode(folder / "rgb.avi"))
    np.testing.assert_array_equal(read_rgb(rec), reference)
    np.testing.assert_array_equal(read_frame(rec, 7), reference[7])
    write_mp4(folder / "rgb.mp4", _frames(), 30.0)
    meta["files"].append("rgb.mp4")
    (folder / "recording.json").write_text(json.dumps(meta))
    with pytest.raises(RecordingFormatError, match="two videos"):
        validate_recording(folder)


def test_mp4_refuses_odd_frame_sizes_instead_of_cropping(tmp_path: Path) -> None:
    with pytest.raises(InvalidParameter, match="33x25: mp4v needs an even width and height"):
        write_mp4(tmp_path / "odd.mp4", np.zeros((3, 25, 33, 3), np.uint8), 30.0)
    assert not (tmp_path / "odd.mp4").exists()

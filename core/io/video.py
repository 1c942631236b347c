"""Video and depth frames: the one place a video file is opened (OpenCV).

A video is decoded as a stream: :func:`iter_video` yields one RGB frame at a time and checks the
frame size and the frame count against :class:`RecordingLimits` as it goes, so no more than one
frame is held and an oversized video fails early; :func:`scan_video` counts and measures a video
without keeping its frames (validation, uploads); :class:`VideoReader` reads frames by index,
seeking only when the index is not the next one (playback, single frames). :func:`write_mp4`
encodes frames as MPEG-4 part 2 (``mp4v``).

The colour frames of a recording come from memory, from ``rgbd.npz`` (streamed row by row,
:func:`core.io.npz.iter_npz_rows`) or from its video file (:data:`VIDEO_FILES`):
:func:`iter_rgb`, :func:`read_rgb`, :func:`read_frame` and :class:`FrameReader` hide which.
Frames are (H, W, 3) uint8 RGB; depth frames (H, W) float32 metres, 0 = no measurement.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidParameter, NotFound, RecordingFormatError, StoreError
from core.io.format import Recording, RecordingLimits
from core.io.npz import NpzRows, iter_npz_rows, read_format_npz

__all__ = [
    "VideoInfo",
    "iter_video",
    "scan_video",
    "read_video",
    "read_video_frame",
    "VideoReader",
    "write_mp4",
    "iter_rgb",
    "read_rgb",
    "read_frame",
    "FrameReader",
    "read_depth",
    "depth_to_mm",
]


@dataclass(frozen=True)
class VideoInfo:
    """What a scan of a video found.

    Attributes:
        frames: T, frames decoded.
        width: frame width [px].
        height: frame height [px].
    """

    frames: int
    width: int
    height: int


def _open(path: Path, name: str) -> cv2.VideoCapture:
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        cap.release()
        raise RecordingFormatError(f"{name}: cannot be opened as a video")
    return cap


def _check_frame(name: str, count: int, shape: tuple[int, ...],
                 limits: RecordingLimits | None) -> None:
    if limits is None:
        return
    h, w = shape[:2]
    if w > limits.max_width or h > limits.max_height:
        raise RecordingFormatError(
            f"{name}: frame size {w}x{h} exceeds {limits.max_width}x{limits.max_height}")
    if count > limits.max_frames:
        raise RecordingFormatError(f"{name}: more than {limits.max_frames} frames")


def _rgb(bgr: np.ndarray) -> NDArray[np.uint8]:
    return np.asarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8)


def iter_video(path: Path, *, name: str | None = None,
               limits: RecordingLimits | None = None) -> Iterator[NDArray[np.uint8]]:
    """The frames of a video file, decoded one at a time, as (H, W, 3) uint8 RGB.

    Args:
        path: the video (any container and codec OpenCV's FFmpeg reads).
        name: what the file is called in messages (default its file name).
        limits: if given, each frame's size and the running count are checked against
            ``max_width``, ``max_height`` and ``max_frames``.

    Raises:
        RecordingFormatError: the file cannot be opened, or a frame breaks a limit.
    """
    name = path.name if name is None else name
    cap = _open(path, name)
    try:
        count = 0
        ok, bgr = cap.read()
        while ok:
            count += 1
            _check_frame(name, count, bgr.shape, limits)
            yield _rgb(bgr)
            ok, bgr = cap.read()
    finally:
        cap.release()


def scan_video(path: Path, *, name: str | None = None,
               limits: RecordingLimits = RecordingLimits()) -> VideoInfo:
    """Count a video's frames and measure them, decoding each once and keeping none.

    The size is that of the first decoded frame (a video has one frame size); the count stops
    with an error as soon as it passes ``limits.max_frames``.

    Raises:
        RecordingFormatError: the file cannot be opened, or it breaks a limit.
    """
    name = path.name if name is None else name
    cap = _open(path, name)
    try:
        ok, bgr = cap.read()
        if not ok:
            return VideoInfo(0, int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)),
                             int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
        count = 1
        _check_frame(name, count, bgr.shape, limits)
        while cap.grab():
            count += 1
            _check_frame(name, count, bgr.shape, limits)
    finally:
        cap.release()
    return VideoInfo(count, int(bgr.shape[1]), int(bgr.shape[0]))


def read_video(path: Path, *, name: str | None = None,
               limits: RecordingLimits | None = None) -> NDArray[np.uint8]:
    """All frames of a video, (T, H, W, 3) uint8 RGB (:func:`iter_video`, stacked).

    Raises:
        RecordingFormatError: as :func:`iter_video`, or no frame decodes.
    """
    frames = list(iter_video(path, name=name, limits=limits))
    if not frames:
        raise RecordingFormatError(f"{path.name if name is None else name}: no frame could be "
                                   "decoded")
    return np.stack(frames)


class VideoReader:
    """Frames of one video file by index; the next index reads on, any other one seeks.

    Thread-unsafe (a :class:`FrameReader` serialises its calls). Use as a context manager or
    call :meth:`close`.

    Args:
        path: the video file.
        name: what the video is called in messages.
    """

    def __init__(self, path: Path, name: str | None = None) -> None:
        self.path = Path(path)
        self.name = self.path.name if name is None else name
        self._cap: cv2.VideoCapture | None = None
        self._next = 0

    def __enter__(self) -> VideoReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def frame(self, k: int) -> NDArray[np.uint8]:
        """Frame ``k`` as (H, W, 3) uint8 RGB.

        A failed sequential read is retried once on a fresh capture seeked to ``k``.

        Raises:
            NotFound: the video cannot be opened or frame ``k`` cannot be decoded.
        """
        fresh = self._cap is None
        ok, bgr = self._read(k)
        if not ok and not fresh:
            self.close()
            ok, bgr = self._read(k)
        if not ok:
            self._next = -1
            raise NotFound(f"frame {k} of {self.name} cannot be decoded")
        self._next = k + 1
        return _rgb(bgr)

    def _read(self, k: int) -> tuple[bool, np.ndarray]:
        if self._cap is None:
            try:
                self._cap = _open(self.path, self.name)
            except RecordingFormatError as exc:
                raise NotFound(f"frame {k} of {self.name} cannot be decoded ({exc})") from exc
            self._next = 0
        if k != self._next:
            self._cap.set(cv2.CAP_PROP_POS_FRAMES, k)
        ok, bgr = self._cap.read()
        return bool(ok), np.asarray(bgr)

    def close(self) -> None:
        """Release the capture (a later :meth:`frame` opens it again)."""
        if self._cap is not None:
            self._cap.release()
            self._cap = None


def read_video_frame(path: Path, k: int, *, name: str | None = None) -> NDArray[np.uint8]:
    """Frame ``k`` of a video file as (H, W, 3) uint8 RGB, seeking to it.

    Raises:
        NotFound: the frame cannot be decoded.
    """
    with VideoReader(path, name) as reader:
        return reader.frame(k)


def write_mp4(path: Path, rgb: NDArray[np.uint8], fps: float) -> None:
    """Write RGB frames (T, H, W, 3) uint8 as an MPEG-4 part 2 (mp4v) video at ``fps``.

    Raises:
        InvalidParameter: ``rgb`` is not (T, H, W, 3) uint8, or W or H is odd (the encoder
            would crop the frames to even sizes).
        StoreError: OpenCV cannot write ``path``.
    """
    if rgb.ndim != 4 or rgb.shape[3] != 3 or rgb.dtype != np.uint8:
        raise InvalidParameter(f"rgb must be (T, H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
    h, w = rgb.shape[1:3]
    if h % 2 or w % 2:
        raise InvalidParameter(f"frame size {w}x{h}: mp4v needs an even width and height")
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), float(fps), (w, h))
    if not writer.isOpened():
        raise StoreError(f"cv2.VideoWriter cannot write {path} (mp4v)")
    try:
        for frame in rgb:
            writer.write(np.ascontiguousarray(frame[:, :, ::-1]))
    finally:
        writer.release()


# ----------------------------------------------------------------------------- recordings


def _no_video(rec: Recording) -> NotFound:
    return NotFound(f"recording {rec.id!r} has no video (files: {rec.files})")


def iter_rgb(rec: Recording) -> Iterator[NDArray[np.uint8]]:
    """The colour frames of a recording, one at a time, (H, W, 3) uint8 RGB.

    Raises:
        NotFound: the recording has no video.
    """
    if rec.rgb is not None:
        yield from rec.rgb
    elif "rgbd.npz" in rec.files:
        for row in iter_npz_rows("rgbd.npz", rec.folder() / "rgbd.npz", "rgb"):
            yield np.asarray(row, dtype=np.uint8)
    elif rec.video_file is not None:
        yield from iter_video(rec.folder() / rec.video_file, name=rec.video_file)
    else:
        raise _no_video(rec)


def read_rgb(rec: Recording) -> NDArray[np.uint8]:
    """All colour frames (T, H, W, 3) uint8 RGB, from memory or decoded from disk.

    Raises:
        NotFound: if the recording has no video.
    """
    if rec.rgb is not None:
        return rec.rgb
    if "rgbd.npz" in rec.files:
        path = rec.folder() / "rgbd.npz"
        return read_format_npz("rgbd.npz", path, RecordingLimits(), load=("rgb",))["rgb"]
    if rec.video_file is None:
        raise _no_video(rec)
    return read_video(rec.folder() / rec.video_file, name=rec.video_file)


def read_depth(rec: Recording) -> NDArray[np.float32]:
    """All depth frames (T, H, W) float32 metres (0 = no measurement).

    Raises:
        NotFound: if the recording has no depth.
    """
    if rec.depth is not None:
        return rec.depth
    if "rgbd.npz" in rec.files:
        path = rec.folder() / "rgbd.npz"
        return read_format_npz("rgbd.npz", path, RecordingLimits(), load=("depth",))["depth"]
    if "depth.npz" not in rec.files:
        raise NotFound(f"recording {rec.id!r} has no depth (files: {rec.files})")
    path = rec.folder() / "depth.npz"
    mm = read_format_npz("depth.npz", path, RecordingLimits())["depth_mm"]
    return mm.astype(np.float32) * np.float32(1e-3)


def depth_to_mm(depth: NDArray[np.floating]) -> NDArray[np.uint16]:
    """Metres (0 or non-finite = no measurement) to uint16 millimetres (0 = no measurement)."""
    d = np.nan_to_num(np.asarray(depth, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    return np.clip(np.rint(d * 1000.0), 0, 65535).astype(np.uint16)


def read_frame(rec: Recording, k: int) -> NDArray[np.uint8]:
    """Colour frame k as (H, W, 3) uint8 RGB, without decoding the frames after it.

    Raises:
        NotFound: if k is outside [0, frame_count) or the recording has no video.
    """
    with FrameReader(rec) as reader:
        return reader.frame(k)


class FrameReader:
    """The colour frames of one recording by index, cheap when the indices run on.

    From memory, from ``rgbd.npz`` (a stored archive: frame k read at its offset, one frame of
    work; a compressed one: rows streamed, an earlier index starts the stream again) or from
    the video file (a :class:`VideoReader`). Safe to call from several threads.

    Args:
        rec: the recording.
    """

    def __init__(self, rec: Recording) -> None:
        self.rec = rec
        self._lock = threading.Lock()
        self._video: VideoReader | None = None
        self._rows: NpzRows | None = None  # rgbd.npz's rgb rows

    def __enter__(self) -> FrameReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def frame(self, k: int) -> NDArray[np.uint8]:
        """Frame ``k`` as (H, W, 3) uint8 RGB.

        Raises:
            NotFound: if k is outside [0, frame_count) or the recording has no video.
        """
        rec = self.rec
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or not (
                0 <= k < rec.frame_count):
            raise NotFound(f"frame {k!r} does not exist; frames are 0..{rec.frame_count - 1}")
        k = int(k)
        with self._lock:
            if rec.rgb is not None:
                return rec.rgb[k]
            if "rgbd.npz" in rec.files:
                return self._rgbd_frame(k)
            if rec.video_file is None:
                raise _no_video(rec)
            if self._video is None:
                self._video = VideoReader(rec.folder() / rec.video_file, repr(rec.id))
            return self._video.frame(k)

    def _rgbd_frame(self, k: int) -> NDArray[np.uint8]:
        if self._rows is None:
            self._rows = NpzRows("rgbd.npz", self.rec.folder() / "rgbd.npz", "rgb")
        return np.asarray(self._rows.row(k), dtype=np.uint8)

    def close(self) -> None:
        """Release the open video or archive."""
        with self._lock:
            if self._rows is not None:
                self._rows.close()
            if self._video is not None:
                self._video.close()
                self._video = None

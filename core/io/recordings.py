"""The on-disk recording format: one folder per demonstration (DESIGN.md "Data").

This module is the single implementation of the format; the generator, the server's upload
validation and every reader use it. The schema is written out in ``recordings/README.md``.

A recording is a folder ``<root>/<id>/`` holding:

- ``recording.json``: metadata (see :data:`SCHEMA_VERSION`, :class:`Recording`).
- ``trajectory.npz``: ``t`` (N,) s, ``position`` (N, D) m, optional ``object_position`` (D_theta,).
- ``events.npz``: ``events`` (T,) 0/1 and optionally ``relations`` (T, P) int8 with codes
  1 touching, 2 not touching, 9 absent, and ``pairs`` (P, 2) int32 segment (track) ids.
- ``rgb.mp4`` (MPEG-4 part 2, ``mp4v``) and/or ``depth.npz`` (``depth_mm`` (T, H, W) uint16
  millimetres, 0 = no measurement), or ``rgbd.npz`` (``rgb`` (T, H, W, 3) uint8, ``depth``
  (T, H, W) float32 metres, 0 = no measurement).
- ``gt_contacts.npz``: ground-truth contacts of a simulation, ``contacts`` (T, Q) uint8 0/1 and
  ``pairs`` (Q, 2) body names. Used only to evaluate vision, never for learning.

Two clocks. The *frame clock* runs at ``fps``: video frame k, event sample k and label
frame k are all at time k / fps seconds. The trajectory has its own sample times ``t`` in
seconds on the same clock (same start, t = 0 at frame 0 for generated data, typically 100 Hz).
Labels are action segments ``{action, start, end}`` in frames, half-open [start, end);
:func:`frame_to_sample` and :func:`segment_samples` map them onto trajectory samples.

Arrays are always read with ``np.load(..., allow_pickle=False)``. Writes are atomic: a recording
is assembled in a hidden temporary sibling folder, fsynced, validated and renamed into place.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import tempfile
import zipfile
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from core.errors import (
    InvalidData,
    InvalidParameter,
    NotFound,
    RecordingFormatError,
    StoreError,
)
from core.io.labels import Segment, check_name, check_segments, is_valid_name, segment_from_json

__all__ = [
    "SCHEMA_VERSION",
    "KITCHEN_TASKS",
    "KNOWN_TASKS",
    "SOURCES",
    "DATA_FILES",
    "CameraIntrinsics",
    "Segment",
    "RecordingLimits",
    "Recording",
    "save_recording",
    "adopt_recording",
    "load_recording",
    "validate_recording",
    "list_recordings",
    "read_frame",
    "read_rgb",
    "read_depth",
    "depth_to_mm",
    "write_mp4",
    "frame_to_sample",
    "segment_samples",
]

SCHEMA_VERSION = 1
KITCHEN_TASKS: tuple[str, ...] = ("milk", "cereal", "box", "bottle", "peg")
KNOWN_TASKS: tuple[str, ...] = KITCHEN_TASKS + (
    "boxing",
    "waving",
    "via_point",
    "liquid",
    "pick_place",
    "other",
)
SOURCES: tuple[str, ...] = ("generated", "uploaded")
LABEL_SOURCES: tuple[str, ...] = ("ground_truth", "user", "none")
META_FILE = "recording.json"
DATA_FILES: tuple[str, ...] = (
    "trajectory.npz",
    "events.npz",
    "rgb.mp4",
    "depth.npz",
    "rgbd.npz",
    "gt_contacts.npz",
)
RELATION_CODES = (1, 2, 9)
UNITS = {"t": "s", "position": "m", "object_position": "m", "depth": "m", "fps": "1/s"}
_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.\-]{0,127}$")
_NPZ_KEYS: dict[str, tuple[set[str], set[str]]] = {  # file -> (required, optional)
    "trajectory.npz": ({"t", "position"}, {"object_position"}),
    "events.npz": ({"events"}, {"relations", "pairs"}),
    "depth.npz": ({"depth_mm"}, set()),
    "rgbd.npz": ({"rgb", "depth"}, set()),
    "gt_contacts.npz": ({"contacts", "pairs"}, set()),
}


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of the RGB-D camera (depth registered to the colour image).

    A pixel (u, v) (column, row, integer indices, origin top left) with depth z [m] (distance
    along the optical axis) back-projects to X = (u - cx) z / fx, Y = (v - cy) z / fy, Z = z in
    the camera frame (x right, y down, z forward).

    Attributes:
        width: image width [px].
        height: image height [px].
        fx: focal length along x [px].
        fy: focal length along y [px].
        cx: principal point column [px].
        cy: principal point row [px].
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_fovy(cls, width: int, height: int, fovy_deg: float) -> CameraIntrinsics:
        """Intrinsics of an ideal camera with square pixels and vertical field of view [deg]."""
        f = 0.5 * height / math.tan(math.radians(fovy_deg) / 2.0)
        return cls(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0)

    def to_json(self) -> dict[str, float | int]:
        """The intrinsics as a JSON-ready dict."""
        return {k: getattr(self, k) for k in ("width", "height", "fx", "fy", "cx", "cy")}


@dataclass(frozen=True)
class RecordingLimits:
    """Size limits that validation enforces (the server passes its own).

    Attributes:
        max_frames: most frames on the frame clock.
        max_samples: most trajectory samples.
        max_dims: most trajectory dimensions D (and object parameter dimensions).
        max_width: widest image [px].
        max_height: tallest image [px].
        max_pairs: most relation or contact pairs.
        max_labels: most labelled segments.
        max_file_bytes: largest single file on disk [bytes].
        max_uncompressed_bytes: largest total uncompressed size of one npz [bytes].
    """

    max_frames: int = 108_000
    max_samples: int = 1_000_000
    max_dims: int = 256
    max_width: int = 1920
    max_height: int = 1080
    max_pairs: int = 20_000
    max_labels: int = 10_000
    max_file_bytes: int = 4 * 1024**3
    max_uncompressed_bytes: int = 8 * 1024**3


@dataclass(frozen=True)
class Recording:
    """A demonstration: metadata plus arrays; the video is read lazily from ``path``.

    Attributes:
        id: folder name, ``[A-Za-z0-9][A-Za-z0-9_.-]*``.
        task: task name (one of :data:`KNOWN_TASKS` unless validation is told otherwise).
        source: ``"generated"`` or ``"uploaded"``.
        fps: rate of the frame clock (video, events, labels) [1/s].
        frame_count: T, number of frames on the frame clock.
        labels: action segments in frames, half-open.
        label_source: ``"ground_truth"``, ``"user"`` or ``"none"``.
        t: trajectory sample times (N,) [s], or None.
        position: hand (or marker) positions (N, D) [m], or None.
        object_position: the object parameter (D_theta,) [m], or None.
        events: E(t) (T,) uint8 0/1, or None.
        relations: SEC relation table (T, P) int8 codes 1/2/9, or None.
        pairs: (P, 2) int32 track ids of the relation rows, or None.
        gt_contacts: (T, Q) uint8 ground-truth contacts, or None.
        gt_pairs: (Q, 2) body names of the contact columns, or None.
        camera: intrinsics, required when depth is present.
        rgb: in-memory video (T, H, W, 3) uint8 RGB, or None (then read from ``path``).
        depth: in-memory depth (T, H, W) float32 [m], 0 = no measurement, or None.
        path: folder the recording was loaded from, or None.
        files: data files present on disk (filled by load and save).
        extra: free JSON metadata (generator seed and version, notes).
    """

    id: str
    task: str
    source: str
    fps: float
    frame_count: int
    labels: tuple[Segment, ...] = ()
    label_source: str = "none"
    t: NDArray[np.float64] | None = None
    position: NDArray[np.float64] | None = None
    object_position: NDArray[np.float64] | None = None
    events: NDArray[np.uint8] | None = None
    relations: NDArray[np.int8] | None = None
    pairs: NDArray[np.int32] | None = None
    gt_contacts: NDArray[np.uint8] | None = None
    gt_pairs: NDArray[np.str_] | None = None
    camera: CameraIntrinsics | None = None
    rgb: NDArray[np.uint8] | None = field(default=None, repr=False)
    depth: NDArray[np.float32] | None = field(default=None, repr=False)
    path: Path | None = None
    files: tuple[str, ...] = ()
    extra: Mapping[str, Any] = field(default_factory=dict)

    @property
    def has_video(self) -> bool:
        """Whether colour frames exist (in memory or on disk)."""
        return self.rgb is not None or "rgb.mp4" in self.files or "rgbd.npz" in self.files

    @property
    def has_depth(self) -> bool:
        """Whether depth frames exist (in memory or on disk)."""
        return self.depth is not None or "depth.npz" in self.files or "rgbd.npz" in self.files


# ----------------------------------------------------------------------------- validation


def _fail(where: str, problem: str) -> RecordingFormatError:
    return RecordingFormatError(f"{where}: {problem}")


def _resolve_files(path_or_files: str | os.PathLike | Mapping[str, str | os.PathLike]) -> dict:
    """Map file names to paths, for a recording folder or a mapping of loose files."""
    if isinstance(path_or_files, Mapping):
        files = {str(k): Path(v) for k, v in path_or_files.items()}
        unknown = sorted(set(files) - set(DATA_FILES) - {META_FILE})
        if unknown:
            raise _fail(unknown[0], f"unknown file; allowed: {(META_FILE,) + DATA_FILES}")
        return files
    folder = Path(path_or_files)
    if not folder.is_dir():
        raise RecordingFormatError(f"{folder}: not a recording folder (no such directory)")
    return {p.name: p for p in folder.iterdir() if p.name in DATA_FILES or p.name == META_FILE}


def _check_size(name: str, path: Path, limits: RecordingLimits) -> None:
    if not path.is_file():
        raise _fail(name, "listed in recording.json but missing")
    size = path.stat().st_size
    if size > limits.max_file_bytes:
        raise _fail(name, f"{size} bytes exceeds the limit of {limits.max_file_bytes}")


def _read_meta(files: dict[str, Path], limits: RecordingLimits) -> dict[str, Any]:
    if META_FILE not in files:
        raise _fail(META_FILE, "missing")
    _check_size(META_FILE, files[META_FILE], limits)
    try:
        meta = json.loads(files[META_FILE].read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise _fail(META_FILE, f"not valid UTF-8 JSON ({exc})") from exc
    if not isinstance(meta, dict):
        raise _fail(META_FILE, f"top level must be an object, got {type(meta).__name__}")
    return meta


def _get(meta: dict, key: str, kind: type | tuple[type, ...], optional: bool = False) -> Any:
    if key not in meta:
        if optional:
            return None
        raise _fail(META_FILE, f"field {key!r} is missing")
    value = meta[key]
    if isinstance(value, bool) and kind is not bool or not isinstance(value, kind):
        raise _fail(META_FILE, f"field {key!r} must be {kind}, got {value!r}")
    return value


def _check_meta_fields(meta: dict, tasks: Collection[str] | None, limits: RecordingLimits) -> None:
    version = _get(meta, "schema_version", int)
    if version != SCHEMA_VERSION:
        raise _fail(META_FILE, f"schema_version {version} is not supported (only {SCHEMA_VERSION})")
    rid = _get(meta, "id", str)
    if not _ID_RE.match(rid):
        raise _fail(META_FILE, f"id {rid!r} must match {_ID_RE.pattern}")
    task = _get(meta, "task", str)
    if tasks is not None and task not in tasks:
        raise _fail(META_FILE, f"task {task!r} is unknown; known tasks: {sorted(tasks)}")
    if tasks is None and not is_valid_name(task):
        try:
            check_name(task, "task")
        except InvalidData as exc:
            raise _fail(META_FILE, str(exc)) from exc
    source = _get(meta, "source", str)
    if source not in SOURCES:
        raise _fail(META_FILE, f"source {source!r} must be one of {SOURCES}")
    fps = _get(meta, "fps", (int, float))
    if not (math.isfinite(fps) and 0 < fps <= 1000):
        raise _fail(META_FILE, f"fps {fps!r} must be a finite number in (0, 1000]")
    n = _get(meta, "frame_count", int)
    if not 1 <= n <= limits.max_frames:
        raise _fail(META_FILE, f"frame_count {n} must be in [1, {limits.max_frames}]")
    label_source = _get(meta, "label_source", str)
    if label_source not in LABEL_SOURCES:
        raise _fail(META_FILE, f"label_source {label_source!r} must be one of {LABEL_SOURCES}")
    _get(meta, "units", dict)
    _get(meta, "extra", dict, optional=True)


def _parse_labels(meta: dict, n_frames: int, limits: RecordingLimits) -> tuple[Segment, ...]:
    raw = _get(meta, "labels", list)
    if len(raw) > limits.max_labels:
        raise _fail(META_FILE, f"{len(raw)} labels exceed the limit of {limits.max_labels}")
    try:
        segments = [segment_from_json(item, f"labels[{i}]") for i, item in enumerate(raw)]
        check_segments(segments, n_frames, where="label")
    except InvalidData as exc:
        raise _fail(META_FILE, str(exc)) from exc
    return tuple(segments)


def _parse_camera(meta: dict, limits: RecordingLimits) -> CameraIntrinsics | None:
    cam = _get(meta, "camera", dict, optional=True)
    if cam is None:
        return None
    keys = {"width", "height", "fx", "fy", "cx", "cy"}
    if set(cam) != keys:
        raise _fail(META_FILE, f"camera must have exactly the fields {sorted(keys)}, got {cam!r}")
    w, h = cam["width"], cam["height"]
    if not all(isinstance(v, int) and not isinstance(v, bool) for v in (w, h)):
        raise _fail(META_FILE, f"camera width/height must be integers, got {w!r}, {h!r}")
    if not (1 <= w <= limits.max_width and 1 <= h <= limits.max_height):
        limit = f"{limits.max_width}x{limits.max_height}"
        raise _fail(META_FILE, f"camera size {w}x{h} exceeds {limit}")
    vals = [cam[k] for k in ("fx", "fy", "cx", "cy")]
    if not all(isinstance(v, int | float) and math.isfinite(v) for v in vals) or min(vals[:2]) <= 0:
        raise _fail(META_FILE, f"camera fx, fy must be finite and > 0, cx, cy finite: {cam!r}")
    return CameraIntrinsics(w, h, *(float(v) for v in vals))


def _check_files_field(meta: dict, files: dict[str, Path], limits: RecordingLimits) -> tuple:
    listed = _get(meta, "files", list)
    bad = [f for f in listed if f not in DATA_FILES]
    if bad:
        raise _fail(META_FILE, f"files lists unknown {bad[0]!r}; allowed: {DATA_FILES}")
    if len(set(listed)) != len(listed):
        raise _fail(META_FILE, f"files lists a file twice: {listed}")
    present = {f for f in files if f in DATA_FILES}
    if present - set(listed):
        raise _fail(sorted(present - set(listed))[0], "present but not listed in recording.json")
    for name in listed:
        _check_size(name, files.get(name, Path("/nonexistent")), limits)
    if not listed:
        raise _fail(META_FILE, f"files is empty; at least one of {DATA_FILES[:5]} is needed")
    if "rgbd.npz" in listed and ("rgb.mp4" in listed or "depth.npz" in listed):
        raise _fail(META_FILE, "rgbd.npz excludes rgb.mp4 and depth.npz (frames stored twice)")
    return tuple(listed)


def _open_npz(name: str, path: Path, limits: RecordingLimits) -> dict[str, np.ndarray]:
    """Read an npz without pickles after checking its keys and uncompressed size."""
    required, optional = _NPZ_KEYS[name]
    try:
        with zipfile.ZipFile(path) as zf:
            total = sum(info.file_size for info in zf.infolist())
    except (zipfile.BadZipFile, OSError) as exc:
        raise _fail(name, f"not a readable npz archive ({exc})") from exc
    if total > limits.max_uncompressed_bytes:
        raise _fail(name, f"uncompressed size {total} exceeds {limits.max_uncompressed_bytes}")
    try:
        with np.load(path, allow_pickle=False) as npz:
            keys = set(npz.files)
            missing, unknown = required - keys, keys - required - optional
            if missing or unknown:
                raise _fail(
                    name,
                    f"arrays {sorted(keys)}; required {sorted(required)}, "
                    f"optional {sorted(optional)}",
                )
            return {k: npz[k] for k in keys}
    except RecordingFormatError:
        raise
    except (ValueError, OSError, zipfile.BadZipFile, EOFError) as exc:
        raise _fail(name, f"cannot be read without pickles ({exc})") from exc


def _check_array(
    name: str,
    key: str,
    a: np.ndarray,
    ndim: int,
    kinds: str,
    shape: tuple[int | None, ...] | None = None,
) -> None:
    where = f"{name}[{key!r}]"
    if a.ndim != ndim:
        raise _fail(where, f"must have {ndim} dimensions, got shape {a.shape}")
    if a.dtype.kind not in kinds:
        raise _fail(where, f"dtype {a.dtype} not allowed (kinds {kinds!r})")
    if shape is not None:
        for axis, (got, want) in enumerate(zip(a.shape, shape, strict=True)):
            if want is not None and got != want:
                raise _fail(where, f"shape {a.shape}: axis {axis} must be {want}, got {got}")
    if a.dtype.kind == "f" and not np.isfinite(a).all():
        raise _fail(where, f"{int((~np.isfinite(a)).sum())} values are NaN or inf")


def _check_trajectory(arrays: dict, n_frames: int, fps: float, limits: RecordingLimits) -> None:
    name = "trajectory.npz"
    t, pos = arrays["t"], arrays["position"]
    _check_array(name, "t", t, 1, "f")
    n = t.shape[0]
    if not 2 <= n <= limits.max_samples:
        raise _fail(f"{name}['t']", f"{n} samples; allowed [2, {limits.max_samples}]")
    if not (np.diff(t) > 0).all():
        raise _fail(f"{name}['t']", "sample times must be strictly increasing")
    _check_array(name, "position", pos, 2, "f", (n, None))
    if not 1 <= pos.shape[1] <= limits.max_dims:
        raise _fail(f"{name}['position']", f"D = {pos.shape[1]}; allowed [1, {limits.max_dims}]")
    if "object_position" in arrays:
        obj = arrays["object_position"]
        _check_array(name, "object_position", obj, 1, "f")
        if not 1 <= obj.shape[0] <= limits.max_dims:
            raise _fail(f"{name}['object_position']", f"length {obj.shape[0]} not allowed")
    span, frames_span = float(t[-1]), (n_frames - 1) / fps
    if n_frames > 1 and (t[0] > 2.0 / fps or span < frames_span - 2.0 / fps):
        raise _fail(
            f"{name}['t']",
            f"covers [{t[0]:.3f}, {span:.3f}] s but the frame clock needs [0, {frames_span:.3f}] s "
            "(within 2 frames)",
        )


def _check_events(arrays: dict, n_frames: int, limits: RecordingLimits) -> None:
    name = "events.npz"
    ev = arrays["events"]
    _check_array(name, "events", ev, 1, "iub", (n_frames,))
    if not np.isin(ev, (0, 1)).all():
        raise _fail(f"{name}['events']", "values must be 0 or 1")
    if ("relations" in arrays) != ("pairs" in arrays):
        raise _fail(name, "relations and pairs go together (one is missing)")
    if "relations" in arrays:
        rel, pairs = arrays["relations"], arrays["pairs"]
        _check_array(name, "relations", rel, 2, "iu", (n_frames, None))
        if rel.shape[1] > limits.max_pairs:
            raise _fail(f"{name}['relations']", f"{rel.shape[1]} pairs exceed {limits.max_pairs}")
        if not np.isin(rel, RELATION_CODES).all():
            raise _fail(f"{name}['relations']", f"codes must be in {RELATION_CODES}")
        _check_array(name, "pairs", pairs, 2, "iu", (rel.shape[1], 2))


def _check_gt(arrays: dict, n_frames: int, limits: RecordingLimits) -> None:
    name = "gt_contacts.npz"
    c, pairs = arrays["contacts"], arrays["pairs"]
    _check_array(name, "contacts", c, 2, "iub", (n_frames, None))
    if c.shape[1] > limits.max_pairs or not np.isin(c, (0, 1)).all():
        raise _fail(f"{name}['contacts']", f"values must be 0/1 and <= {limits.max_pairs} pairs")
    _check_array(name, "pairs", pairs, 2, "U", (c.shape[1], 2))


def _check_frames_shape(where: str, shape: tuple, n_frames: int, cam, limits) -> None:
    t, h, w = shape[:3]
    if t != n_frames:
        raise _fail(where, f"{t} frames but frame_count is {n_frames}")
    if not (1 <= w <= limits.max_width and 1 <= h <= limits.max_height):
        raise _fail(where, f"frame size {w}x{h} exceeds {limits.max_width}x{limits.max_height}")
    if cam is not None and (cam.width, cam.height) != (w, h):
        raise _fail(where, f"frame size {w}x{h} differs from camera {cam.width}x{cam.height}")


def _check_depth(arrays: dict, n_frames: int, cam, limits: RecordingLimits) -> None:
    d = arrays["depth_mm"]
    _check_array("depth.npz", "depth_mm", d, 3, "u")
    if d.dtype != np.uint16:
        raise _fail("depth.npz['depth_mm']", f"dtype must be uint16 millimetres, got {d.dtype}")
    _check_frames_shape("depth.npz['depth_mm']", d.shape, n_frames, cam, limits)


def _check_rgbd(arrays: dict, n_frames: int, cam, limits: RecordingLimits) -> None:
    rgb, d = arrays["rgb"], arrays["depth"]
    _check_array("rgbd.npz", "rgb", rgb, 4, "u")
    if rgb.dtype != np.uint8 or rgb.shape[3] != 3:
        raise _fail("rgbd.npz['rgb']", f"must be (T, H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
    _check_frames_shape("rgbd.npz['rgb']", rgb.shape, n_frames, cam, limits)
    _check_array("rgbd.npz", "depth", d, 3, "f", rgb.shape[:3])
    if d.dtype != np.float32 or (d < 0).any():
        raise _fail("rgbd.npz['depth']", "must be float32 metres >= 0 (0 = no measurement)")


def _check_video(path: Path, n_frames: int, cam, limits: RecordingLimits) -> None:
    cap = cv2.VideoCapture(str(path))
    try:
        if not cap.isOpened():
            raise _fail("rgb.mp4", "cannot be opened as a video")
        w = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        h = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        count = 0
        while count <= limits.max_frames and cap.grab():
            count += 1
    finally:
        cap.release()
    _check_frames_shape("rgb.mp4", (count, h, w), n_frames, cam, limits)


def validate_recording(
    path_or_files: str | os.PathLike | Mapping[str, str | os.PathLike],
    *,
    limits: RecordingLimits = RecordingLimits(),
    tasks: Collection[str] | None = KNOWN_TASKS,
) -> dict[str, Any]:
    """Check a recording against the format, file by file.

    Args:
        path_or_files: a recording folder, or a mapping ``{file name: path}`` of loose files (an
            upload staged anywhere): ``recording.json`` plus the data files it lists.
        limits: size limits.
        tasks: allowed task names; None accepts any name matching ``[a-z0-9][a-z0-9_-]*``.

    Returns:
        The parsed ``recording.json`` (a dict).

    Raises:
        RecordingFormatError: naming the file, the field or array, and the problem (missing,
            wrong shape or dtype, NaN, frame counts that disagree, labels outside [0, T) or
            overlapping within one action, unknown task, over a size limit).
    """
    files = _resolve_files(path_or_files)
    meta = _read_meta(files, limits)
    _check_meta_fields(meta, tasks, limits)
    n, fps = meta["frame_count"], float(meta["fps"])
    _parse_labels(meta, n, limits)
    cam = _parse_camera(meta, limits)
    listed = _check_files_field(meta, files, limits)
    if ("depth.npz" in listed or "rgbd.npz" in listed) and cam is None:
        raise _fail(META_FILE, "camera intrinsics are required when depth is present")
    for name in listed:
        _validate_file(name, files[name], n, fps, cam, limits)
    return meta


def _validate_file(name: str, path: Path, n: int, fps: float, cam, limits) -> None:
    if name == "rgb.mp4":
        _check_video(path, n, cam, limits)
        return
    arrays = _open_npz(name, path, limits)
    if name == "trajectory.npz":
        _check_trajectory(arrays, n, fps, limits)
    elif name == "events.npz":
        _check_events(arrays, n, limits)
    elif name == "depth.npz":
        _check_depth(arrays, n, cam, limits)
    elif name == "rgbd.npz":
        _check_rgbd(arrays, n, cam, limits)
    else:
        _check_gt(arrays, n, limits)


# ----------------------------------------------------------------------------- load


def load_recording(path: str | os.PathLike, *, validate: bool = True) -> Recording:
    """Load a recording folder; arrays are read eagerly, video and depth lazily.

    Args:
        path: the recording folder.
        validate: run :func:`validate_recording` first (recommended for anything uploaded).

    Raises:
        NotFound: if the folder or its recording.json does not exist.
        RecordingFormatError: if validation fails.
    """
    folder = Path(path)
    if not (folder / META_FILE).is_file():
        raise NotFound(f"no recording at {folder} (no {META_FILE})")
    if validate:
        meta = validate_recording(folder, tasks=None)
    else:
        meta = json.loads((folder / META_FILE).read_text(encoding="utf-8"))
    files = tuple(meta["files"])
    arrays: dict[str, np.ndarray] = {}
    for name in ("trajectory.npz", "events.npz", "gt_contacts.npz"):
        if name in files:
            loaded = _open_npz(name, folder / name, RecordingLimits())
            arrays.update({f"{name}:{k}": v for k, v in loaded.items()})
    return Recording(
        id=meta["id"],
        task=meta["task"],
        source=meta["source"],
        fps=float(meta["fps"]),
        frame_count=int(meta["frame_count"]),
        labels=tuple(Segment(**s) for s in meta["labels"]),
        label_source=meta["label_source"],
        t=_f64(arrays.get("trajectory.npz:t")),
        position=_f64(arrays.get("trajectory.npz:position")),
        object_position=_f64(arrays.get("trajectory.npz:object_position")),
        events=_as(arrays.get("events.npz:events"), np.uint8),
        relations=_as(arrays.get("events.npz:relations"), np.int8),
        pairs=_as(arrays.get("events.npz:pairs"), np.int32),
        gt_contacts=_as(arrays.get("gt_contacts.npz:contacts"), np.uint8),
        gt_pairs=arrays.get("gt_contacts.npz:pairs"),
        camera=_parse_camera(meta, RecordingLimits()),
        path=folder,
        files=files,
        extra=meta.get("extra", {}),
    )


def _f64(a: np.ndarray | None) -> NDArray[np.float64] | None:
    return None if a is None else np.asarray(a, dtype=np.float64)


def _as(a: np.ndarray | None, dtype: type) -> np.ndarray | None:
    return None if a is None else np.asarray(a, dtype=dtype)


def list_recordings(root: str | os.PathLike) -> list[Path]:
    """Recording folders directly under ``root`` (those with a recording.json), sorted by name.

    Hidden folders (temporary writes in progress) are skipped; a missing root gives [].
    """
    root = Path(root)
    if not root.is_dir():
        return []
    return sorted(
        p for p in root.iterdir()
        if p.is_dir() and not p.name.startswith(".") and (p / META_FILE).is_file()
    )


# ----------------------------------------------------------------------------- frames


def read_rgb(rec: Recording) -> NDArray[np.uint8]:
    """All colour frames (T, H, W, 3) uint8 RGB, from memory or decoded from disk.

    Raises:
        NotFound: if the recording has no video.
    """
    if rec.rgb is not None:
        return rec.rgb
    folder = _folder(rec)
    if "rgbd.npz" in rec.files:
        return _open_npz("rgbd.npz", folder / "rgbd.npz", RecordingLimits())["rgb"]
    if "rgb.mp4" not in rec.files:
        raise NotFound(f"recording {rec.id!r} has no video (files: {rec.files})")
    cap = cv2.VideoCapture(str(folder / "rgb.mp4"))
    frames = []
    try:
        ok, bgr = cap.read()
        while ok:
            frames.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
            ok, bgr = cap.read()
    finally:
        cap.release()
    return np.stack(frames)


def read_depth(rec: Recording) -> NDArray[np.float32]:
    """All depth frames (T, H, W) float32 metres (0 = no measurement).

    Raises:
        NotFound: if the recording has no depth.
    """
    if rec.depth is not None:
        return rec.depth
    folder = _folder(rec)
    if "rgbd.npz" in rec.files:
        return _open_npz("rgbd.npz", folder / "rgbd.npz", RecordingLimits())["depth"]
    if "depth.npz" not in rec.files:
        raise NotFound(f"recording {rec.id!r} has no depth (files: {rec.files})")
    mm = _open_npz("depth.npz", folder / "depth.npz", RecordingLimits())["depth_mm"]
    return mm.astype(np.float32) * np.float32(1e-3)


def read_frame(rec: Recording, k: int) -> NDArray[np.uint8]:
    """Colour frame k as (H, W, 3) uint8 RGB.

    Raises:
        NotFound: if k is outside [0, frame_count) or the recording has no video.
    """
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or not 0 <= k < rec.frame_count:
        raise NotFound(f"frame {k!r} does not exist; frames are 0..{rec.frame_count - 1}")
    if rec.rgb is not None or "rgbd.npz" in rec.files:
        return read_rgb(rec)[int(k)]
    if "rgb.mp4" not in rec.files:
        raise NotFound(f"recording {rec.id!r} has no video (files: {rec.files})")
    cap = cv2.VideoCapture(str(_folder(rec) / "rgb.mp4"))
    try:
        cap.set(cv2.CAP_PROP_POS_FRAMES, int(k))
        ok, bgr = cap.read()
    finally:
        cap.release()
    if not ok:
        raise NotFound(f"frame {k} of {rec.id!r} cannot be decoded")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def _folder(rec: Recording) -> Path:
    if rec.path is None:
        raise NotFound(f"recording {rec.id!r} is in memory only and has no frames")
    return rec.path


def frame_to_sample(rec: Recording, k: int | NDArray[np.int64]) -> NDArray[np.int64] | int:
    """Index of the trajectory sample nearest to frame k (time k / fps) on the shared clock.

    Raises:
        NotFound: if the recording has no trajectory.
    """
    if rec.t is None:
        raise NotFound(f"recording {rec.id!r} has no trajectory")
    times = np.asarray(k, dtype=np.float64) / rec.fps
    idx = np.clip(np.searchsorted(rec.t, times), 1, len(rec.t) - 1)
    nearer_left = (times - rec.t[idx - 1]) <= (rec.t[idx] - times)
    out = np.where(nearer_left, idx - 1, idx)
    return int(out) if np.ndim(k) == 0 else out.astype(np.int64)


def segment_samples(rec: Recording, segment: Segment) -> slice:
    """Trajectory samples of a labelled segment: those with t in [start, end) / fps."""
    if rec.t is None:
        raise NotFound(f"recording {rec.id!r} has no trajectory")
    lo = int(np.searchsorted(rec.t, segment.start / rec.fps - 1e-9))
    hi = int(np.searchsorted(rec.t, segment.end / rec.fps - 1e-9))
    return slice(lo, hi)


# ----------------------------------------------------------------------------- save


def _meta_of(rec: Recording, files: list[str]) -> dict[str, Any]:
    meta: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "id": rec.id,
        "task": rec.task,
        "source": rec.source,
        "fps": float(rec.fps),
        "frame_count": int(rec.frame_count),
        "units": UNITS,
        "files": files,
        "labels": [s.to_json() for s in rec.labels],
        "label_source": rec.label_source,
        "extra": dict(rec.extra),
    }
    if rec.camera is not None:
        meta["camera"] = rec.camera.to_json()
    return meta


def _write_arrays(tmp: Path, rec: Recording, video_format: str) -> list[str]:
    files: list[str] = []

    def put(name: str, compress: bool, **arrays: np.ndarray | None) -> None:
        arrays = {k: v for k, v in arrays.items() if v is not None}
        if not arrays:
            return
        (np.savez_compressed if compress else np.savez)(tmp / name, **arrays)
        files.append(name)

    if rec.t is not None or rec.position is not None:
        put("trajectory.npz", False, t=rec.t, position=rec.position,
            object_position=rec.object_position)
    put("events.npz", True, events=rec.events, relations=rec.relations, pairs=rec.pairs)
    if rec.rgb is not None and video_format == "npz":
        depth = rec.depth if rec.depth is not None else None
        if depth is None:
            raise InvalidParameter("video_format='npz' (rgbd.npz) needs depth as well as rgb")
        put("rgbd.npz", True, rgb=rec.rgb, depth=depth.astype(np.float32))
    else:
        if rec.rgb is not None:
            write_mp4(tmp / "rgb.mp4", rec.rgb, rec.fps)
            files.append("rgb.mp4")
        if rec.depth is not None:
            put("depth.npz", True, depth_mm=depth_to_mm(rec.depth))
    put("gt_contacts.npz", True, contacts=rec.gt_contacts, pairs=rec.gt_pairs)
    return files


def depth_to_mm(depth: NDArray[np.floating]) -> NDArray[np.uint16]:
    """Metres (0 or non-finite = no measurement) to uint16 millimetres (0 = no measurement)."""
    d = np.nan_to_num(np.asarray(depth, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    return np.clip(np.rint(d * 1000.0), 0, 65535).astype(np.uint16)


def write_mp4(path: Path, rgb: NDArray[np.uint8], fps: float) -> None:
    """Write RGB frames (T, H, W, 3) uint8 as an MPEG-4 part 2 (mp4v) video at ``fps``."""
    if rgb.ndim != 4 or rgb.shape[3] != 3 or rgb.dtype != np.uint8:
        raise InvalidParameter(f"rgb must be (T, H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
    h, w = rgb.shape[1:3]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), float(fps), (w, h))
    if not writer.isOpened():
        raise StoreError(f"cv2.VideoWriter cannot write {path} (mp4v)")
    try:
        for frame in rgb:
            writer.write(np.ascontiguousarray(frame[:, :, ::-1]))
    finally:
        writer.release()


def _fsync_tree(folder: Path) -> None:
    for p in folder.iterdir():
        with open(p, "rb") as fh:
            os.fsync(fh.fileno())
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def save_recording(
    root: str | os.PathLike,
    rec: Recording,
    *,
    overwrite: bool = False,
    video_format: str = "mp4",
    tasks: Collection[str] | None = KNOWN_TASKS,
) -> Path:
    """Write ``rec`` to ``root/<rec.id>/`` atomically and return that folder.

    Everything is written into a hidden temporary sibling folder, fsynced, validated, then
    renamed into place: a crash or an invalid recording leaves no partial folder behind.

    Args:
        root: the recordings directory (created if missing).
        rec: the recording; in-memory ``rgb``/``depth`` are written as rgb.mp4 + depth.npz
            (depth as uint16 millimetres) or, with ``video_format="npz"``, as rgbd.npz.
        overwrite: replace an existing recording with the same id.
        video_format: ``"mp4"`` or ``"npz"``.
        tasks: allowed task names (as in :func:`validate_recording`).

    Raises:
        InvalidParameter: bad ``video_format`` or id.
        StoreError: the target exists (without ``overwrite``) or cannot be written.
        RecordingFormatError: the assembled recording does not validate.
    """
    if video_format not in ("mp4", "npz"):
        raise InvalidParameter(f"video_format {video_format!r} must be 'mp4' or 'npz'")
    if not _ID_RE.match(rec.id):
        raise InvalidParameter(f"recording id {rec.id!r} must match {_ID_RE.pattern}")
    root = Path(root)
    target = root / rec.id
    if target.exists() and not overwrite:
        raise StoreError(f"recording {target} exists (pass overwrite=True to replace it)")
    try:
        root.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{rec.id}-", dir=root))
    except OSError as exc:
        raise StoreError(f"cannot write under {root}: {exc}") from exc
    try:
        files = _write_arrays(tmp, rec, video_format)
        meta = _meta_of(rec, files)
        (tmp / META_FILE).write_text(json.dumps(meta, indent=1), encoding="utf-8")
        _fsync_tree(tmp)
        validate_recording(tmp, tasks=tasks)
        _swap_into_place(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return target


def _swap_into_place(tmp: Path, target: Path) -> None:
    old = None
    if target.exists():
        old = target.with_name(f".old-{target.name}-{os.getpid()}")
        os.rename(target, old)
    os.rename(tmp, target)
    fd = os.open(target.parent, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def adopt_recording(
    folder: str | os.PathLike,
    root: str | os.PathLike,
    rec_id: str,
    *,
    source: str = "uploaded",
    limits: RecordingLimits = RecordingLimits(),
    tasks: Collection[str] | None = KNOWN_TASKS,
) -> Path:
    """Move a complete recording folder into ``root/<rec_id>`` as it is, atomically.

    For uploads: the files are kept byte for byte (no video re-encoding); only
    ``recording.json`` gets the new id and source. ``folder`` must be on the same filesystem
    as ``root`` (the last step is a rename).

    Raises:
        InvalidParameter: a bad id.
        RecordingFormatError: the folder does not validate (it is left where it was).
        StoreError: the target exists.
    """
    if not _ID_RE.match(rec_id):
        raise InvalidParameter(f"recording id {rec_id!r} must match {_ID_RE.pattern}")
    folder, target = Path(folder), Path(root) / rec_id
    if target.exists():
        raise StoreError(f"recording {target} exists")
    meta = validate_recording(folder, limits=limits, tasks=tasks)
    meta.update(id=rec_id, source=source)
    tmp_meta = folder / f".{META_FILE}.tmp"
    tmp_meta.write_text(json.dumps(meta, indent=1), encoding="utf-8")
    os.replace(tmp_meta, folder / META_FILE)
    _fsync_tree(folder)
    Path(root).mkdir(parents=True, exist_ok=True)
    _swap_into_place(folder, target)
    return target


def with_path(rec: Recording, path: Path, files: tuple[str, ...]) -> Recording:
    """A copy of ``rec`` pointing at its folder on disk, with in-memory frames dropped."""
    return replace(rec, path=path, files=files, rgb=None, depth=None)

"""Validating a recording: a folder, a set of staged files, or contents about to be written.

The checks run in one order: ``recording.json``'s fields, its labels (:mod:`core.io.labels`),
the camera, the list of files, then each data file (:mod:`core.io.data_files`): an npz's
arrays or a video's frame count and size (:func:`core.io.video.scan_video`). Every failure is
a :class:`RecordingFormatError` naming the file, the field or array, and the problem.

Each file is read once: :func:`check_recording` returns what it read
(:class:`RecordingContents`), so a caller that needs the recording builds it from that
(:func:`core.io.load.recording_from`) instead of reading the files again.
:func:`check_contents` runs the same checks on arrays still in memory, before they are written.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from core.errors import InvalidData, InvalidParameter, RecordingFormatError
from core.io.data_files import check_data_file, check_video
from core.io.format import (
    DATA_FILES,
    ID_PATTERN,
    LABEL_SOURCES,
    META_FILE,
    SCHEMA_VERSION,
    SOURCES,
    VIDEO_FILES,
    CameraIntrinsics,
    RecordingLimits,
    check_id,
)
from core.io.labels import Segment, check_name, check_segments, is_valid_name, segment_from_json
from core.io.npz import format_keys, read_format_npz
from core.io.video import VideoInfo, scan_video

__all__ = [
    "EAGER_FILES",
    "MAX_META_BYTES",
    "RecordingContents",
    "check_recording",
    "check_contents",
    "validate_recording",
    "parse_camera",
]

EAGER_FILES: tuple[str, ...] = ("trajectory.npz", "events.npz", "gt_contacts.npz",
                                "skeleton.npz", "scene.npz")
"""The data files whose arrays a :class:`core.io.Recording` holds in memory."""
MAX_META_BYTES = 16 * 1024 * 1024
"""Largest ``recording.json`` read (10 000 labels take under 1 MB)."""

Arrays = Mapping[str, np.ndarray]


@dataclass(frozen=True)
class RecordingContents:
    """What validation read of a recording: enough to build the :class:`Recording`.

    Attributes:
        meta: the parsed ``recording.json``.
        labels: its action segments, in the file's order.
        camera: its intrinsics, or None.
        arrays: the arrays of the listed :data:`EAGER_FILES`, by file name (the frames of a
            video or of ``depth.npz``/``rgbd.npz`` are checked, then dropped).
    """

    meta: dict[str, Any]
    labels: tuple[Segment, ...]
    camera: CameraIntrinsics | None
    arrays: Mapping[str, Arrays]


def _fail(where: str, problem: str) -> RecordingFormatError:
    return RecordingFormatError(f"{where}: {problem}")


def validate_recording(
    path_or_files: str | os.PathLike[str] | Mapping[str, str | os.PathLike[str]],
    *,
    limits: RecordingLimits = RecordingLimits(),
    tasks: Collection[str] | None = None,
) -> dict[str, Any]:
    """Check a recording against the format, file by file.

    Args:
        path_or_files: a recording folder, or a mapping ``{file name: path}`` of loose files (an
            upload staged anywhere): ``recording.json`` plus the data files it lists.
        limits: size limits.
        tasks: allowed task names; None accepts any name that follows the name rule
            (:data:`core.io.labels.NAME_PATTERN`).

    Returns:
        The parsed ``recording.json`` (a dict).

    Raises:
        RecordingFormatError: naming the file, the field or array, and the problem (missing,
            wrong shape or dtype, NaN, frame counts that disagree, labels outside [0, T) or
            overlapping within one action, unknown task, over a size limit).
    """
    return check_recording(path_or_files, limits=limits, tasks=tasks).meta


def check_recording(
    path_or_files: str | os.PathLike[str] | Mapping[str, str | os.PathLike[str]],
    *,
    limits: RecordingLimits = RecordingLimits(),
    tasks: Collection[str] | None = None,
) -> RecordingContents:
    """Validate a recording (as :func:`validate_recording`) and return what was read.

    Each file is read once; the video is decoded once and its frames are not kept.

    Raises:
        RecordingFormatError: as :func:`validate_recording`.
    """
    files = _resolve_files(path_or_files)
    meta = _read_meta(files, limits)
    labels, cam = _check_meta(meta, tasks, limits)

    def check_size(name: str) -> None:
        _check_size(name, files.get(name, Path("/nonexistent")), limits)

    listed = _check_files_field(meta, files, check_size, cam)
    n, fps = meta["frame_count"], float(meta["fps"])
    arrays: dict[str, Arrays] = {}
    for name in listed:
        if name in VIDEO_FILES:
            check_video(name, scan_video(files[name], name=name, limits=limits), n, cam, limits)
            continue
        data = read_format_npz(name, files[name], limits)
        check_data_file(name, data, n, fps, cam, limits)
        if name in EAGER_FILES:
            arrays[name] = data
    return RecordingContents(meta, labels, cam, arrays)


def check_contents(
    meta: dict[str, Any],
    arrays: Mapping[str, Arrays],
    videos: Mapping[str, VideoInfo],
    *,
    limits: RecordingLimits = RecordingLimits(),
    tasks: Collection[str] | None = None,
) -> RecordingContents:
    """Validate a recording that is still in memory, as :func:`check_recording` would on disk.

    For a writer that checks before it writes (so nothing is read back): the same checks on
    ``recording.json``'s dict, each npz file's arrays and each video's scan.

    Args:
        meta: the ``recording.json`` to be written.
        arrays: the arrays of each npz file to be written, by file name.
        videos: the frame count and size of each video file to be written, by file name.
        limits: size limits (an npz's total ``nbytes`` counts as its uncompressed size).
        tasks: allowed task names, as in :func:`validate_recording`.

    Raises:
        RecordingFormatError: as :func:`validate_recording`.
    """
    present = {*arrays, *videos}

    def check_present(name: str) -> None:
        if name not in present:
            raise _fail(name, "listed in recording.json but missing")

    labels, cam = _check_meta(meta, tasks, limits)
    listed = _check_files_field(meta, present, check_present, cam)
    n, fps = meta["frame_count"], float(meta["fps"])
    for name in listed:
        if name in VIDEO_FILES:
            check_video(name, videos[name], n, cam, limits)
            continue
        data = arrays[name]
        format_keys(name)(frozenset(data))
        total = sum(a.nbytes for a in data.values())
        if total > limits.max_uncompressed_bytes:
            raise _fail(name, f"uncompressed size {total} exceeds {limits.max_uncompressed_bytes}")
        check_data_file(name, data, n, fps, cam, limits)
    eager = {name: arrays[name] for name in listed if name in EAGER_FILES}
    return RecordingContents(meta, labels, cam, eager)


# ----------------------------------------------------------------------------- recording.json


def _resolve_files(
    path_or_files: str | os.PathLike[str] | Mapping[str, str | os.PathLike[str]],
) -> dict[str, Path]:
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
    size = files[META_FILE].stat().st_size
    if size > MAX_META_BYTES:
        raise _fail(META_FILE, f"{size} bytes; at most {MAX_META_BYTES} (labels and fields)")
    try:
        meta = json.loads(files[META_FILE].read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise _fail(META_FILE, f"not valid UTF-8 JSON ({exc})") from exc
    except (ValueError, RecursionError) as exc:  # a number of thousands of digits, deep nesting
        raise _fail(META_FILE, f"JSON nested too deeply or a number too long "
                               f"({type(exc).__name__}: {str(exc)[:80]})") from exc
    if not isinstance(meta, dict):
        raise _fail(META_FILE, f"top level must be an object, got {type(meta).__name__}")
    return meta


def _get(meta: dict[str, Any], key: str, kind: type | tuple[type, ...],
         optional: bool = False) -> Any:
    if key not in meta:
        if optional:
            return None
        raise _fail(META_FILE, f"field {key!r} is missing")
    value = meta[key]
    if isinstance(value, bool) and kind is not bool or not isinstance(value, kind):
        raise _fail(META_FILE, f"field {key!r} must be {kind}, got {value!r}")
    return value


def _check_meta(meta: dict[str, Any], tasks: Collection[str] | None, limits: RecordingLimits
                ) -> tuple[tuple[Segment, ...], CameraIntrinsics | None]:
    """The fields, the labels and the camera of ``recording.json``."""
    _check_meta_fields(meta, tasks, limits)
    labels = _parse_labels(meta, meta["frame_count"], limits)
    return labels, parse_camera(meta, limits)


def _check_meta_fields(meta: dict[str, Any], tasks: Collection[str] | None,
                       limits: RecordingLimits) -> None:
    version = _get(meta, "schema_version", int)
    if version != SCHEMA_VERSION:
        raise _fail(META_FILE, f"schema_version {version} is not supported (only {SCHEMA_VERSION})")
    rid = _get(meta, "id", str)
    try:
        check_id(rid)
    except InvalidParameter as exc:
        raise _fail(META_FILE, f"id {rid!r} must match {ID_PATTERN}") from exc
    _check_task(_get(meta, "task", str), tasks)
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


def _check_task(task: str, tasks: Collection[str] | None) -> None:
    if tasks is not None and task not in tasks:
        raise _fail(META_FILE, f"task {task!r} is unknown; known tasks: {sorted(tasks)}")
    if tasks is None and not is_valid_name(task):
        try:
            check_name(task, "task")
        except InvalidData as exc:
            raise _fail(META_FILE, str(exc)) from exc


def _parse_labels(meta: dict[str, Any], n_frames: int,
                  limits: RecordingLimits) -> tuple[Segment, ...]:
    raw = _get(meta, "labels", list)
    if len(raw) > limits.max_labels:
        raise _fail(META_FILE, f"{len(raw)} labels exceed the limit of {limits.max_labels}")
    try:
        segments = [segment_from_json(item, f"labels[{i}]") for i, item in enumerate(raw)]
        check_segments(segments, n_frames, where="label")
    except InvalidData as exc:
        raise _fail(META_FILE, str(exc)) from exc
    return tuple(segments)


def parse_camera(meta: dict[str, Any],
                 limits: RecordingLimits = RecordingLimits()) -> CameraIntrinsics | None:
    """The camera intrinsics of a ``recording.json`` dict, or None if it has none.

    Raises:
        RecordingFormatError: fields missing or extra, sizes over the limits, non-finite or
            non-positive focal lengths.
    """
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


def _check_files_field(meta: dict[str, Any], present: Collection[str],
                       check_size: Callable[[str], None],
                       cam: CameraIntrinsics | None) -> tuple[str, ...]:
    """The ``files`` list against the files present; returns it."""
    listed = _get(meta, "files", list)
    bad = [f for f in listed if f not in DATA_FILES]
    if bad:
        raise _fail(META_FILE, f"files lists unknown {bad[0]!r}; allowed: {DATA_FILES}")
    if len(set(listed)) != len(listed):
        raise _fail(META_FILE, f"files lists a file twice: {listed}")
    unlisted = {f for f in present if f in DATA_FILES} - set(listed)
    if unlisted:
        raise _fail(sorted(unlisted)[0], "present but not listed in recording.json")
    for name in listed:
        check_size(name)
    if not listed:
        raise _fail(META_FILE, f"files is empty; at least one of {DATA_FILES[:5]} is needed")
    videos = [f for f in listed if f in VIDEO_FILES]
    if len(videos) > 1:
        raise _fail(META_FILE, f"files lists two videos {videos}; a recording has one")
    if "rgbd.npz" in listed and (videos or "depth.npz" in listed):
        raise _fail(META_FILE, "rgbd.npz excludes rgb.mp4 (or rgb.avi) and depth.npz "
                               "(frames stored twice)")
    if ("depth.npz" in listed or "rgbd.npz" in listed) and cam is None:
        raise _fail(META_FILE, "camera intrinsics are required when depth is present")
    return tuple(listed)

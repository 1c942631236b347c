"""Writing recordings atomically: save one from memory, store a checked one, adopt a folder.

Every write goes into a hidden temporary sibling folder (``<root>/.tmp-<id>-*``), is fsynced,
and is renamed into place as the last step: a crash or a refused recording leaves no partial
folder behind (a crash may leave the hidden folder, which the server removes on start).

- :func:`save_recording` writes a recording held in memory and validates what it wrote before
  the rename (the generator's path).
- :func:`store_recording` checks a recording in memory first, then writes each file once and
  reads nothing back; a video file already on disk is moved in as it is (loose uploads).
- :func:`adopt_recording` moves the files of a validated folder into place byte for byte, with
  only ``recording.json`` rewritten (folder uploads).
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable, Collection, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from core.errors import InvalidParameter, StoreError
from core.io.format import (
    META_FILE,
    SCHEMA_VERSION,
    SOURCES,
    UNITS,
    VIDEO_FILES,
    Recording,
    RecordingLimits,
    check_id,
)
from core.io.load import recording_from
from core.io.validate import RecordingContents, check_contents, validate_recording
from core.io.video import VideoInfo, depth_to_mm, write_mp4

__all__ = ["save_recording", "store_recording", "adopt_recording", "recording_meta"]

_FILE_ORDER = ("trajectory.npz", "skeleton.npz", "events.npz", "rgbd.npz", "rgb.mp4", "rgb.avi",
               "depth.npz", "gt_contacts.npz", "scene.npz")
_UNCOMPRESSED = ("trajectory.npz", "rgbd.npz")
"""Stored without compression: ``rgbd.npz`` so that frame k is read alone at its offset
(:func:`core.io.npz.read_npz_row`); compressed, frame k would inflate the k frames before it."""

FilePlan = dict[str, dict[str, np.ndarray]]
"""The files to write from memory, in order: file name -> arrays (``rgb.mp4``: its ``rgb``)."""


def recording_meta(rec: Recording, files: list[str]) -> dict[str, Any]:
    """The ``recording.json`` of ``rec`` holding ``files``."""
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


def _plan(rec: Recording, video_format: str) -> FilePlan:
    if video_format not in ("mp4", "npz"):
        raise InvalidParameter(f"video_format {video_format!r} must be 'mp4' or 'npz'")
    plan: FilePlan = {}

    def put(name: str, **arrays: np.ndarray | None) -> None:
        present = {k: v for k, v in arrays.items() if v is not None}
        if present:
            plan[name] = present

    if rec.t is not None or rec.position is not None:
        put("trajectory.npz", t=rec.t, position=rec.position, object_position=rec.object_position)
    if rec.skeleton is not None:
        sk = rec.skeleton
        put("skeleton.npz", t=sk.t, positions=sk.positions, joints=np.array(sk.joints, dtype=str),
            orientations=sk.orientations)
    put("events.npz", events=rec.events, relations=rec.relations, pairs=rec.pairs)
    if rec.rgb is not None and video_format == "npz":
        if rec.depth is None:
            raise InvalidParameter("video_format='npz' (rgbd.npz) needs depth as well as rgb")
        put("rgbd.npz", rgb=rec.rgb, depth=rec.depth.astype(np.float32))
    else:
        put("rgb.mp4", rgb=rec.rgb)
        if rec.depth is not None:
            put("depth.npz", depth_mm=depth_to_mm(rec.depth))
    put("gt_contacts.npz", contacts=rec.gt_contacts, pairs=rec.gt_pairs)
    if rec.scene is not None:
        put("scene.npz", **rec.scene.to_arrays())
    return plan


def _write_plan(folder: Path, plan: FilePlan, fps: float) -> None:
    for name, arrays in plan.items():
        if name == "rgb.mp4":
            write_mp4(folder / name, arrays["rgb"], fps)
        elif name in _UNCOMPRESSED:
            np.savez(folder / name, **arrays)  # type: ignore[arg-type]  # numpy stubs: **kwds
        else:
            np.savez_compressed(folder / name, **arrays)  # type: ignore[arg-type]  # as above


def _fsync_tree(folder: Path) -> None:
    for p in [*folder.iterdir(), folder]:
        fd = os.open(p, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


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


def _write_atomically(root: str | os.PathLike[str], rec_id: str, fill: Callable[[Path], None],
                      overwrite: bool = False) -> Path:
    """Fill a hidden temporary folder, fsync it and rename it to ``root/rec_id``.

    Raises:
        StoreError: the target exists (without ``overwrite``) or ``root`` cannot be written.
    """
    root = Path(root)
    target = root / check_id(rec_id)
    if target.exists() and not overwrite:
        raise StoreError(f"recording {target} exists (pass overwrite=True to replace it)")
    try:
        root.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{rec_id}-", dir=root))
    except OSError as exc:
        raise StoreError(f"cannot write under {root}: {exc}") from exc
    try:
        fill(tmp)
        _fsync_tree(tmp)
        _swap_into_place(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return target


def save_recording(
    root: str | os.PathLike[str],
    rec: Recording,
    *,
    overwrite: bool = False,
    video_format: str = "mp4",
    tasks: Collection[str] | None = None,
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
        tasks: allowed task names (as in :func:`core.io.validate.validate_recording`).

    Raises:
        InvalidParameter: bad ``video_format`` or id.
        StoreError: the target exists (without ``overwrite``) or cannot be written.
        RecordingFormatError: the assembled recording does not validate.
    """
    plan = _plan(rec, video_format)
    check_id(rec.id)

    def fill(tmp: Path) -> None:
        _write_plan(tmp, plan, rec.fps)
        meta = recording_meta(rec, list(plan))
        (tmp / META_FILE).write_text(json.dumps(meta, indent=1), encoding="utf-8")
        validate_recording(tmp, tasks=tasks)

    return _write_atomically(root, rec.id, fill, overwrite)


def store_recording(
    root: str | os.PathLike[str],
    rec: Recording,
    *,
    video: tuple[str, Path, VideoInfo] | None = None,
    video_format: str = "mp4",
    limits: RecordingLimits = RecordingLimits(),
    tasks: Collection[str] | None = None,
) -> Recording:
    """Check ``rec`` in memory, then write it to ``root/<rec.id>/`` once, reading nothing back.

    The files are written as :func:`save_recording` writes them, after the checks of
    :func:`core.io.validate.check_contents` on exactly the arrays to be written, so no file is
    read again. A video already on disk is moved in byte for byte.

    Args:
        root: the recordings directory (created if missing).
        rec: the recording (without ``rgb`` if ``video`` is given).
        video: a video file to move in: its name in the recording (``"rgb.mp4"`` or
            ``"rgb.avi"``), where it is, and what :func:`core.io.video.scan_video` found.
        video_format: as in :func:`save_recording`.
        limits: size limits.
        tasks: allowed task names.

    Returns:
        The stored recording, as :func:`core.io.load.load_recording` would load it.

    Raises:
        InvalidParameter: bad ``video_format``, id or video name.
        StoreError: the target exists or cannot be written.
        RecordingFormatError: the recording does not validate (nothing is written).
    """
    plan = _plan(rec, video_format)
    check_id(rec.id)
    videos = _videos(plan, video)
    files = sorted({*plan, *videos}, key=_FILE_ORDER.index)
    text = json.dumps(recording_meta(rec, files), indent=1)
    npz = {name: arrays for name, arrays in plan.items() if name not in VIDEO_FILES}
    contents = check_contents(json.loads(text), npz, videos, limits=limits, tasks=tasks)

    def fill(tmp: Path) -> None:
        _write_plan(tmp, plan, rec.fps)
        if video is not None:
            shutil.move(video[1], tmp / video[0])
        (tmp / META_FILE).write_text(text, encoding="utf-8")

    return recording_from(contents, _write_atomically(root, rec.id, fill))


def _videos(plan: FilePlan, video: tuple[str, Path, VideoInfo] | None) -> dict[str, VideoInfo]:
    """The frame count and size of each video file to be written or moved in."""
    videos: dict[str, VideoInfo] = {}
    if "rgb.mp4" in plan:
        t, h, w = plan["rgb.mp4"]["rgb"].shape[:3]
        videos["rgb.mp4"] = VideoInfo(t, w, h)
    if video is not None:
        if video[0] not in VIDEO_FILES or videos:
            raise InvalidParameter(f"video name {video[0]!r} must be one of {VIDEO_FILES}, "
                                   "and the recording must not hold rgb frames as well")
        videos[video[0]] = video[2]
    return videos


def adopt_recording(
    contents: RecordingContents,
    files: Mapping[str, Path],
    root: str | os.PathLike[str],
    rec_id: str,
    *,
    source: str = "uploaded",
) -> Recording:
    """Move a validated recording's files into ``root/<rec_id>`` as they are, atomically.

    For uploads: the data files are kept byte for byte (no video re-encoding); only
    ``recording.json`` is written again, with the new id and source. Nothing is read:
    ``contents`` must be what :func:`core.io.validate.check_recording` read of ``files``.
    The files should be on the filesystem of ``root`` (then each move is a rename).

    Args:
        contents: the validation result of ``files``.
        files: file name -> path, holding at least the data files ``contents`` lists.
        root: the recordings directory.
        rec_id: the new id.
        source: the new source (one of :data:`core.io.format.SOURCES`).

    Returns:
        The recording in its new place.

    Raises:
        InvalidParameter: a bad id or source.
        StoreError: the target exists or cannot be written.
    """
    if source not in SOURCES:
        raise InvalidParameter(f"source {source!r} must be one of {SOURCES}")
    text = json.dumps({**contents.meta, "id": check_id(rec_id), "source": source}, indent=1)

    def fill(tmp: Path) -> None:
        for name in contents.meta["files"]:
            shutil.move(files[name], tmp / name)
        (tmp / META_FILE).write_text(text, encoding="utf-8")

    target = _write_atomically(root, rec_id, fill)
    return recording_from(replace(contents, meta=json.loads(text)), target)

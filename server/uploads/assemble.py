"""An upload's staged files become one validated recording: a folder, loose files or a motion."""

from __future__ import annotations

import uuid
from collections.abc import Iterable
from pathlib import Path, PurePosixPath

import numpy as np

from core.errors import InvalidData
from core.io import (
    DATA_FILES,
    EXAMPLE_TASKS,
    CameraIntrinsics,
    Recording,
    RecordingLimits,
    adopt_recording,
    check_name,
    check_recording,
    motion_recording,
    store_recording,
)
from core.motion.read import MotionOptions, motion_kind, read_motion
from server.uploads.loose import frame_count, read_parts
from server.uploads.staging import StagedFile

LOOSE_SUFFIXES = (".zip", ".json", ".npz", ".csv", ".mp4", ".avi", ".bvh", ".txt", ".npy")
_KINECT_FOVY_DEG = 43.0  # default vertical field of view when an upload names no intrinsics


def assemble_recording(
    files: Iterable[StagedFile],
    *,
    task: str | None,
    fps: float | None,
    target_root: Path,
    limits: RecordingLimits,
    motion: MotionOptions = MotionOptions(),
    path_joint: str = "pelvis",
) -> tuple[Recording, Path]:
    """Turn staged files into a validated recording under ``target_root/<new id>``.

    The staged files are moved (a folder's data files, a loose video) or consumed (loose
    arrays and motion files, written again in the format's files); each is read once.

    Args:
        files: the staged files.
        task: the task of loose files.
        fps: the frame rate of loose files (a motion's: its capture rate by default).
        target_root: where recordings go.
        limits: size limits.
        motion: what the person said about a motion file (joint map, unit, up axis).
        path_joint: the joint of a motion whose path becomes the trajectory.

    Returns:
        The recording (built from what was checked, as loading its folder would give) and its
        folder.

    Raises:
        RecordingFormatError: the files do not make a valid recording (naming what is wrong).
        InvalidData: an unsupported file, a duplicate, or a missing task.
    """
    by_name = _classify(files)
    new_id = f"up-{uuid.uuid4().hex[:10]}"
    motion_file = _motion_file(by_name, motion)
    if motion_file is not None:
        rec = _from_motion(motion_file, by_name[motion_file], task, fps, motion, path_joint,
                           new_id, target_root, limits)
    elif motion != MotionOptions():
        raise InvalidData("joint_map, unit and up_axis describe a motion file "
                          "(.bvh, .txt, .json of DeepMimic, .csv, .npy); this upload has none")
    elif "recording.json" in by_name:
        rec = _from_folder(by_name, task, new_id, target_root, limits)
    else:
        rec = _from_loose(by_name, task, fps, new_id, target_root, limits)
    return rec, rec.folder()


def _classify(files: Iterable[StagedFile]) -> dict[str, Path]:
    out: dict[str, Path] = {}
    for f in files:
        name = PurePosixPath(f.name).name
        suffix = PurePosixPath(name).suffix.lower()
        if suffix not in LOOSE_SUFFIXES or suffix == ".zip":
            raise InvalidData(f"file {name!r}: type {suffix or '(none)'} is not accepted; "
                              f"accepted: {', '.join(LOOSE_SUFFIXES)}")
        if name in out:
            raise InvalidData(f"file {name!r} is given twice")
        out[name] = f.path
    if not out:
        raise InvalidData("the upload has no files")
    return out


def _motion_file(by_name: dict[str, Path], motion: MotionOptions) -> str | None:
    """The upload's motion file, if it has one.

    That is a .bvh, .txt or .npy, a .csv with a joint map, or a .json that is a DeepMimic
    motion (an object with "Frames").

    Raises:
        InvalidData: a motion file that does not come alone.
    """
    def is_motion(name: str) -> bool:
        suffix = PurePosixPath(name).suffix.lower()
        if suffix == ".csv":
            return motion.joint_map is not None
        if suffix == ".json":
            return name not in ("recording.json",) and _is_deepmimic(by_name[name])
        return motion_kind(name) is not None

    found = [n for n in by_name if is_motion(n)]
    if found and len(by_name) > 1:
        raise InvalidData(f"a motion file ({found[0]}) comes alone; this upload also has "
                          f"{sorted(set(by_name) - {found[0]})}")
    return found[0] if found else None


def _is_deepmimic(path: Path) -> bool:
    """Whether a .json holds a DeepMimic motion: its first bytes name "Frames" or "Loop"."""
    with open(path, "rb") as fh:
        head = fh.read(4096)
    return b'"Frames"' in head or b'"Loop"' in head


MOTION_TEXT_COST = 64
"""Bytes of the memory budget one byte of a text motion file (BVH, DeepMimic, CSV) is charged:
parsed, a BVH takes about 25 times its size (its lines, per-joint rotations, the recording
built from it), a DeepMimic file's JSON about 6 (measured), and a BVH of 8 MiB took 11 s on a
loaded machine; so a text motion file may be the budget over this (4 MiB by default). An NPY
of positions may be the budget itself (its header is checked before its data are read)."""


def _motion_bytes(kind: str | None, limits: RecordingLimits) -> int:
    """The largest motion file of this kind the memory budget allows [bytes]."""
    if kind == "positions_npy":
        return limits.max_uncompressed_bytes
    return limits.max_uncompressed_bytes // MOTION_TEXT_COST


def _from_motion(name: str, path: Path, task: str | None, fps: float | None,
                 motion: MotionOptions, path_joint: str, new_id: str, root: Path,
                 limits: RecordingLimits) -> Recording:
    if task is None:
        raise InvalidData("a motion upload needs the form field 'task' (a name like 'pour "
                          f"tea'; the examples' tasks are {', '.join(EXAMPLE_TASKS)})")
    check_name(task, "task")
    kind = motion_kind(name)
    options = motion if kind != "positions_npy" else MotionOptions(
        motion.joint_map, motion.unit, motion.up_axis, fps)
    stream = read_motion(name, path, options, max_frames=limits.max_samples,
                         max_bytes=_motion_bytes(kind, limits))
    extra = {"uploaded_files": [name], "motion_format": kind,
             **{k: v for k, v in vars(options).items() if v is not None}}
    rec = motion_recording(stream, rec_id=new_id, task=task, fps=fps, path_joint=path_joint,
                           extra=extra)
    return store_recording(root, rec, limits=limits, tasks=None)


def _from_folder(by_name: dict[str, Path], task: str | None, new_id: str, root: Path,
                 limits: RecordingLimits) -> Recording:
    extra = sorted(set(by_name) - {"recording.json", *DATA_FILES})
    if extra:
        raise InvalidData(f"files {extra} are not part of the recording format "
                          f"(recording.json plus {', '.join(DATA_FILES)})")
    contents = check_recording(by_name, limits=limits, tasks=None)
    if task is not None and task != contents.meta["task"]:
        raise InvalidData(f"task {task!r} disagrees with recording.json's "
                          f"{contents.meta['task']!r}")
    return adopt_recording(contents, by_name, root, new_id, source="uploaded")


def _from_loose(by_name: dict[str, Path], task: str | None, fps: float | None, new_id: str,
                root: Path, limits: RecordingLimits) -> Recording:
    if task is None:
        raise InvalidData("loose files need the form field 'task' (a name like 'pour tea'; "
                          f"the examples' tasks are {', '.join(EXAMPLE_TASKS)})")
    check_name(task, "task")
    rate = 30.0 if fps is None else float(fps)
    if not (np.isfinite(rate) and 0 < rate <= 1000):
        raise InvalidData(f"fps {rate!r} must be a finite number in (0, 1000]")
    parts, video = read_parts(by_name, limits)
    frames = frame_count(parts, video, rate)
    depth = parts.get("depth")
    camera = None
    if depth is not None:
        h, w = depth.shape[1:3]
        camera = CameraIntrinsics.from_fovy(w, h, _KINECT_FOVY_DEG)
    rec = Recording(
        id=new_id, task=task, source="uploaded", fps=rate, frame_count=frames,
        t=parts.get("t"), position=parts.get("position"),
        object_position=parts.get("object_position"), events=parts.get("events"),
        relations=parts.get("relations"), pairs=parts.get("pairs"), camera=camera,
        rgb=parts.get("rgb"), depth=depth, extra={"uploaded_files": sorted(by_name)},
    )
    video_format = "npz" if rec.depth is not None and rec.rgb is not None else "mp4"
    return store_recording(root, rec, video=video, video_format=video_format, limits=limits,
                           tasks=None)



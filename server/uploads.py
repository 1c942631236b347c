"""Uploaded recordings: receive, unpack safely, check, store atomically; each file read once.

An upload is either a ``.zip`` of a recording folder (DESIGN.md "Data") or loose files:
``recording.json`` with its data files, or data files alone (``trajectory.npz`` or ``.csv``,
``events.npz`` or ``.json``, ``rgbd.npz``, a video ``.mp4``/``.avi``) with the ``task`` (and
``fps``) given as form fields, or one motion file alone (``.bvh``, a DeepMimic ``.txt`` or
``.json``, joint positions as ``.csv`` or ``.npy`` with the form field ``joint_map``; ``unit``
and ``up_axis`` where the kind needs them, :mod:`core.motion.read`), which becomes a recording
with ``skeleton.npz`` and a joint's path as ``trajectory.npz`` (:mod:`core.io.motion`: the frame
clock runs at the capture's rate unless ``fps`` is given; an NPY's ``fps`` is its rate).
Everything is written into a private staging folder first; only
a recording that validates is moved into place, under a fresh id. Whatever fails leaves no file
behind.

Each uploaded file is read once, and the video is decoded once and never re-encoded:

- a folder (``recording.json`` and its files, loose or zipped) is validated once
  (:func:`core.io.check_recording`); its files are then moved into place byte for byte
  (:func:`core.io.adopt_recording`), and the recording returned is built from what validation
  read, not loaded again;
- loose data files are parsed once each and written once, as the format's files, after the
  format's checks on the arrays in memory (:func:`core.io.store_recording`); a video is
  scanned once while streaming (:func:`core.io.scan_video`: frames counted, frame size and
  count checked against the limits) and moved in as it came: an ``.mp4`` becomes the
  recording's ``rgb.mp4``, an ``.avi`` its ``rgb.avi`` (the format holds either), byte for byte.
  No upload is transcoded.

Zip archives are checked before extraction: member names must be relative, without ``..``,
absolute paths or links; the declared uncompressed total must stay under the limit (zip bombs),
and extraction counts real bytes against the same limit.
"""

from __future__ import annotations

import csv
import io
import json
import shutil
import stat
import uuid
import warnings
import zipfile
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import BinaryIO

import numpy as np

from core.errors import InvalidData, RecordingFormatError
from core.io import (
    DATA_FILES,
    EXAMPLE_TASKS,
    CameraIntrinsics,
    Recording,
    RecordingLimits,
    VideoInfo,
    adopt_recording,
    check_name,
    check_recording,
    motion_recording,
    scan_video,
    store_recording,
)
from core.io.npz import NpyHeader, read_npz
from core.motion.read import MotionOptions, motion_kind, read_motion

__all__ = ["UploadTooLarge", "StagedFile", "Staging", "assemble_recording", "LOOSE_SUFFIXES",
           "MotionOptions"]

LOOSE_SUFFIXES = (".zip", ".json", ".npz", ".csv", ".mp4", ".avi", ".bvh", ".txt", ".npy")
_CHUNK = 1 << 20
_KINECT_FOVY_DEG = 43.0  # default vertical field of view when an upload names no intrinsics


class UploadTooLarge(InvalidData):
    """The upload is over the configured size limit (HTTP 413)."""


@dataclass(frozen=True)
class StagedFile:
    """One received file: its client-side name and where it lies in the staging folder."""

    name: str
    path: Path


class Staging:
    """A private folder for one upload, removed when the upload ends, however it ends.

    Args:
        root: parent of the staging folders (inside the data folder, same filesystem as the
            final place, so the last step is a rename).
        max_bytes: the byte budget of the whole upload.
    """

    def __init__(self, root: Path, max_bytes: int) -> None:
        self.root = Path(root)
        self.max_bytes = max_bytes
        self.used = 0
        self.root.mkdir(parents=True, exist_ok=True)
        self.dir = self.root / f".upload-{uuid.uuid4().hex}"
        self.dir.mkdir()

    def __enter__(self) -> Staging:
        return self

    def __exit__(self, *exc: object) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)

    def charge(self, n: int) -> None:
        """Count ``n`` more bytes against the budget.

        Raises:
            UploadTooLarge: the budget is exceeded.
        """
        self.used += n
        if self.used > self.max_bytes:
            raise UploadTooLarge(f"the upload exceeds the limit of {self.max_bytes} bytes")

    def new_path(self, name: str) -> Path:
        """A fresh path in the staging folder for a client file called ``name``."""
        safe = _safe_name(name)
        folder = self.dir / f"in-{uuid.uuid4().hex[:8]}"
        folder.mkdir()
        return folder / safe

    def unzip(self, archive: Path) -> list[StagedFile]:
        """Extract a zip safely; return its files (the folder level, if one, is dropped).

        Raises:
            InvalidData: a bad archive, an unsafe member name, a link, or nested folders.
            UploadTooLarge: the declared or the real uncompressed size is over the budget.
        """
        try:
            zf = zipfile.ZipFile(archive)
        except (zipfile.BadZipFile, OSError) as exc:
            raise InvalidData(f"{archive.name}: not a readable zip archive ({exc})") from exc
        with zf:
            members = [m for m in zf.infolist() if not m.is_dir()]
            declared = sum(m.file_size for m in members)
            if self.used + declared > self.max_bytes:
                raise UploadTooLarge(
                    f"{archive.name} unpacks to {declared} bytes; the limit is {self.max_bytes}")
            names = [_check_member(m) for m in members]
            prefix = _common_folder(names)
            out_dir = self.dir / f"zip-{uuid.uuid4().hex[:8]}"
            out_dir.mkdir()
            staged = []
            for member, name in zip(members, names, strict=True):
                rel = PurePosixPath(name).relative_to(prefix) if prefix else PurePosixPath(name)
                if len(rel.parts) != 1:
                    raise InvalidData(f"{archive.name}: {name!r} is in a nested folder; "
                                      "a recording is one flat folder")
                target = out_dir / _safe_name(rel.name)
                self._extract(zf, member, target)
                staged.append(StagedFile(rel.name, target))
            return staged

    def _extract(self, zf: zipfile.ZipFile, member: zipfile.ZipInfo, target: Path) -> None:
        try:
            with zf.open(member) as src, open(target, "wb") as dst:
                while chunk := src.read(_CHUNK):
                    self.charge(len(chunk))
                    dst.write(chunk)
        except (zipfile.BadZipFile, OSError, EOFError, ValueError) as exc:
            raise InvalidData(f"{member.filename!r} cannot be extracted ({exc})") from exc


def _safe_name(name: str) -> str:
    base = PurePosixPath(name.replace("\\", "/")).name
    if not base or base in (".", "..") or base.startswith(".") or "\x00" in base:
        raise InvalidData(f"file name {name[:_MAX_NAME]!r} is not allowed")
    if len(base.encode("utf-8", "surrogatepass")) > _MAX_NAME:
        raise InvalidData(f"file name {base[:40]!r}... is {len(base)} characters long; at most "
                          f"{_MAX_NAME} bytes are allowed")
    return base


_MAX_NAME = 200  # bytes of a file name (file systems allow 255)


def _check_member(member: zipfile.ZipInfo) -> str:
    name = member.filename
    path = PurePosixPath(name.replace("\\", "/"))
    mode = member.external_attr >> 16
    if path.is_absolute() or ".." in path.parts or name.startswith("/") or ":" in path.parts[0]:
        raise InvalidData(f"zip member {name!r} escapes its folder")
    if stat.S_ISLNK(mode):
        raise InvalidData(f"zip member {name!r} is a symbolic link; links are not allowed")
    return str(path)


def _common_folder(names: list[str]) -> PurePosixPath | None:
    parents = {PurePosixPath(n).parts[0] for n in names if len(PurePosixPath(n).parts) > 1}
    if len(parents) == 1 and all(len(PurePosixPath(n).parts) > 1 for n in names):
        return PurePosixPath(parents.pop())
    return None


# -------------------------------------------------------------------------------- assembly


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
    parts, video = _read_parts(by_name, limits)
    frames = _frame_count(parts, video, rate)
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


def _read_parts(by_name: dict[str, Path], limits: RecordingLimits
                ) -> tuple[dict[str, np.ndarray], tuple[str, Path, VideoInfo] | None]:
    """Every loose file read once: its arrays by name, and the video with its scan.

    Raises:
        InvalidData: two files give the same array (or two videos the frames).
    """
    parts: dict[str, np.ndarray] = {}
    origin: dict[str, str] = {}
    video: tuple[str, Path, VideoInfo] | None = None

    def claim(key: str, name: str) -> None:
        if key in origin:
            raise InvalidData(f"{key!r} is given twice, by {origin[key]!r} and {name!r}")
        origin[key] = name

    for name, path in by_name.items():
        suffix = PurePosixPath(name).suffix.lower()
        if suffix in (".mp4", ".avi"):
            claim("rgb", name)
            video = ("rgb" + suffix, path, _scan_video(name, path, limits))
            continue
        for key, value in _read_loose(name, path, limits).items():
            claim(key, name)
            parts[key] = value
    return parts, video


def _scan_video(name: str, path: Path, limits: RecordingLimits) -> VideoInfo:
    info = scan_video(path, name=name, limits=limits)
    if info.frames == 0:
        raise RecordingFormatError(f"{name}: no frame could be decoded")
    return info


def _read_loose(name: str, path: Path, limits: RecordingLimits) -> dict[str, np.ndarray]:
    suffix = PurePosixPath(name).suffix.lower()
    if suffix == ".csv":
        return _read_trajectory_csv(name, path, limits)
    if suffix == ".json":
        return _read_events_json(name, path, limits)
    return _read_npz(name, path, limits)


_MAX_CSV_LINE = 64 * 1024  # characters; a row of max_dims numbers is a few kB


def _read_trajectory_csv(name: str, path: Path,
                         limits: RecordingLimits) -> dict[str, np.ndarray]:
    """A CSV with a header: ``t`` in seconds, then one column per position coordinate [m].

    Parsed as a stream of lines, each at most :data:`_MAX_CSV_LINE` characters, by numpy's
    C parser with a row cap: at most ``limits.max_samples`` rows, and no more than the memory
    budget (``limits.max_uncompressed_bytes``) holds at the header's width. The lines are
    counted first (bytes, in C), so a bomb is refused before a row is parsed, and a file that
    passes holds no more rows than the cap.
    """
    try:
        with path.open("rb") as raw:
            head = next(_bounded_lines(name, io.TextIOWrapper(
                io.BytesIO(raw.readline(_MAX_CSV_LINE + 1)), encoding="utf-8", newline="")), "")
            width = _csv_header(name, next(csv.reader([head]), None), limits)
            most = min(limits.max_samples, limits.max_uncompressed_bytes // (8 * width))
            _check_line_count(name, raw, most, limits)
            raw.seek(0)
            fh = io.TextIOWrapper(raw, encoding="utf-8", newline="")
            lines = _bounded_lines(name, fh)
            next(lines, "")  # the header, read above
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # "input contained no data": checked below
                data = np.loadtxt(lines, delimiter=",", max_rows=most + 1, ndmin=2,
                                  dtype=np.float64)
    except RecordingFormatError:
        raise
    except UnicodeDecodeError as exc:
        raise RecordingFormatError(f"{name}: not UTF-8 text ({exc})") from exc
    except (ValueError, csv.Error) as exc:
        raise RecordingFormatError(f"{name}: not a table of numbers ({exc})") from exc
    if data.shape[0] > most:
        raise RecordingFormatError(
            f"{name}: more than {most} rows (max_samples {limits.max_samples}, or the memory "
            f"budget of {limits.max_uncompressed_bytes} bytes at {width} columns)")
    if data.shape[0] < 2:
        raise RecordingFormatError(f"{name}: needs a header starting with 't' and >= 2 rows")
    if data.shape[1] != width:
        raise RecordingFormatError(f"{name}: rows of {data.shape[1]} values; the header has "
                                   f"{width} columns")
    return {"t": data[:, 0].copy(), "position": data[:, 1:].copy()}


def _check_line_count(name: str, fh: BinaryIO, most: int, limits: RecordingLimits) -> None:
    """Refuse a file whose lines after the header are more than ``most``, counted in C."""
    count = 0
    while chunk := fh.read(_CHUNK):
        count += chunk.count(b"\n")
        if count > most:
            raise RecordingFormatError(
                f"{name}: more than {most} rows (max_samples {limits.max_samples}, or the "
                f"memory budget of {limits.max_uncompressed_bytes} bytes at the header's "
                "width)")


def _bounded_lines(name: str, fh: io.TextIOBase) -> Iterator[str]:
    while line := fh.readline(_MAX_CSV_LINE + 1):
        if len(line) > _MAX_CSV_LINE:
            raise RecordingFormatError(f"{name}: a line longer than {_MAX_CSV_LINE} characters")
        yield line


def _csv_header(name: str, header: list[str] | None, limits: RecordingLimits) -> int:
    if not header or header[0].strip() != "t":
        raise RecordingFormatError(f"{name}: needs a header starting with 't' and >= 2 rows")
    if not 2 <= len(header) <= limits.max_dims + 1:
        raise RecordingFormatError(f"{name}: {len(header)} columns; t and 1 to "
                                   f"{limits.max_dims} coordinates are allowed")
    return len(header)


def _read_events_json(name: str, path: Path, limits: RecordingLimits) -> dict[str, np.ndarray]:
    """JSON events: a list of 0/1, or ``{"events": [...]}``; sized before it is parsed."""
    most = 16 * limits.max_frames + 4096  # bytes: max_frames entries, generously spaced
    size = path.stat().st_size
    if size > most:
        raise RecordingFormatError(f"{name}: {size} bytes; events of at most "
                                   f"{limits.max_frames} frames take at most {most}")
    try:
        obj = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RecordingFormatError(f"{name}: not valid UTF-8 JSON ({exc})") from exc
    except (RecursionError, ValueError) as exc:
        raise RecordingFormatError(f"{name}: JSON nested too deeply or a number too long "
                                   f"({type(exc).__name__})") from exc
    events = obj.get("events") if isinstance(obj, dict) else obj
    if not isinstance(events, list) or not events or not all(
            isinstance(e, int) and not isinstance(e, bool) and e in (0, 1) for e in events):
        raise RecordingFormatError(f"{name}: events must be a non-empty list of 0/1 integers")
    if len(events) > limits.max_frames:
        raise RecordingFormatError(f"{name}: {len(events)} events; at most {limits.max_frames} "
                                   "frames (max_frames)")
    return {"events": np.asarray(events, dtype=np.uint8)}


_NPZ_FIELDS = {"t": 1, "position": 2, "object_position": 1, "events": 1, "relations": 2,
               "pairs": 2, "rgb": 4, "depth": 3}
"""The format's arrays a loose npz may hold, with their number of dimensions."""


def _read_npz(name: str, path: Path, limits: RecordingLimits) -> dict[str, np.ndarray]:
    """Any of the format's arrays (:data:`_NPZ_FIELDS`), from an npz of any name.

    Sizes come from the npy headers and are checked against the memory budget before any
    array is read (:func:`core.io.npz.read_npz`).
    """

    def check_keys(keys: frozenset[str]) -> None:
        unknown = sorted(keys - set(_NPZ_FIELDS))
        if unknown:
            raise RecordingFormatError(
                f"{name}: unknown arrays {unknown}; known {sorted(_NPZ_FIELDS)}")

    def check_headers(headers: dict[str, NpyHeader]) -> None:
        for key, header in headers.items():
            _check_loose_shape(name, key, header.shape, limits)

    arrays = read_npz(name, path, limits, check_keys, check_headers=check_headers)
    if "depth" in arrays:
        d = arrays["depth"]
        if d.dtype.kind != "f":
            raise RecordingFormatError(f"{name}['depth']: must be float metres, got {d.dtype}")
        arrays["depth"] = d.astype(np.float32, copy=False)
    for key in ("t", "position", "object_position"):
        if key in arrays and arrays[key].dtype.kind not in "fiu":
            raise RecordingFormatError(f"{name}[{key!r}]: dtype {arrays[key].dtype} not numeric")
        if key in arrays:
            arrays[key] = arrays[key].astype(np.float64, copy=False)
    return dict(arrays)


def _check_loose_shape(name: str, key: str, shape: tuple[int, ...],
                       limits: RecordingLimits) -> None:
    """A loose array's shape from its header: dimensions, and lengths within the limits."""
    if len(shape) != _NPZ_FIELDS[key]:
        raise RecordingFormatError(f"{name}[{key!r}]: must have {_NPZ_FIELDS[key]} dimensions, "
                                   f"got shape {shape}")
    most = limits.max_samples if key in ("t", "position") else limits.max_frames
    if key in ("t", "position", "events", "relations", "rgb", "depth") and shape[0] > most:
        raise RecordingFormatError(f"{name}[{key!r}]: {shape[0]} rows; at most {most}")
    if key in ("rgb", "depth") and (shape[1] > limits.max_height or shape[2] > limits.max_width):
        raise RecordingFormatError(f"{name}[{key!r}]: frame size {shape[2]}x{shape[1]} exceeds "
                                   f"{limits.max_width}x{limits.max_height}")


def _frame_count(parts: dict[str, np.ndarray], video: tuple[str, Path, VideoInfo] | None,
                 fps: float) -> int:
    sizes = {k: len(parts[k]) for k in ("rgb", "depth", "events", "relations") if k in parts}
    counts = {"rgb": video[2].frames, **sizes} if video is not None else sizes
    if len(set(counts.values())) > 1:
        raise RecordingFormatError(f"frame counts disagree between files: {counts}")
    if counts:
        return next(iter(counts.values()))
    t = parts.get("t")
    if t is None:
        raise RecordingFormatError("the upload has no video, events or trajectory to count "
                                   "frames from")
    if len(t) < 2 or np.ndim(t) != 1:
        raise RecordingFormatError(f"trajectory 't' has shape {np.shape(t)}: at least 2 samples "
                                   "are needed")
    span = float(t[-1]) * fps
    if not np.isfinite(span) or not 0 <= span < _MAX_FRAMES_FROM_T:
        raise RecordingFormatError(f"trajectory 't' ends at {float(t[-1])!r} s: the frame count "
                                   "comes from it, so it must be finite and >= 0 (frames, "
                                   "events or a video give the count otherwise)")
    return int(np.floor(span + 1e-9)) + 1


_MAX_FRAMES_FROM_T = 2**31  # frames; the format's own max_frames check follows

"""Loose data files of an upload, each parsed once into the format's arrays.

A trajectory ``.csv`` (``t`` then coordinates), events as ``.json``, any npz holding the format's
arrays, and a video ``.mp4``/``.avi`` that is scanned while streaming (frames counted, frame
size and count checked against the limits) and kept as it came. Every file is sized before it
is parsed.
"""

from __future__ import annotations

import csv
import io
import json
import warnings
from collections.abc import Iterator
from pathlib import Path, PurePosixPath
from typing import BinaryIO

import numpy as np

from core.errors import InvalidData, RecordingFormatError
from core.io import RecordingLimits, VideoInfo, scan_video
from core.io.npz import NpyHeader, read_npz
from server.uploads.staging import CHUNK


def read_parts(by_name: dict[str, Path], limits: RecordingLimits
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
    while chunk := fh.read(CHUNK):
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


def frame_count(parts: dict[str, np.ndarray], video: tuple[str, Path, VideoInfo] | None,
                fps: float) -> int:
    """The recording's frame count: from its frames, events or video, else from ``t`` at ``fps``.

    Raises:
        RecordingFormatError: the files disagree, or nothing gives a count.
    """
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

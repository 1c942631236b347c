"""Hostile inputs for bench/hostile.py, made in memory (or a temp folder) without holding them.

Bombs are written as streams: a compressed npz that unpacks to 1 GiB is deflated chunk by
chunk, so the bench never holds the gigabyte it describes.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import cv2
import numpy as np

__all__ = ["npz", "npz_bomb", "npz_lying_header", "npz_object", "npz_declaring", "zipped",
           "zip_stream_bomb", "zip_with_link", "mp4", "recording_json", "deep_json"]

_CHUNK = 1 << 22


def npz(**arrays: np.ndarray) -> bytes:
    """An ordinary (stored) npz of ``arrays``."""
    buf = io.BytesIO()
    np.savez(buf, **arrays)  # type: ignore[arg-type]
    return buf.getvalue()


def _npy_header(shape: tuple[int, ...], descr: str) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": descr, "fortran_order": False,
                                               "shape": shape})
    return buf.getvalue()


def npz_bomb(key: str, shape: tuple[int, ...], descr: str = "<f8", fill: bytes = b"\0") -> bytes:
    """An npz whose member ``key`` holds an array of ``shape`` of one repeated byte, deflated
    chunk by chunk (1 GiB of zeros takes about 1 MB)."""
    total = int(np.prod(shape)) * np.dtype(descr).itemsize
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=6) as zf:
        with zf.open(f"{key}.npy", "w", force_zip64=True) as member:
            member.write(_npy_header(shape, descr))
            block = fill * _CHUNK
            left = total
            while left > 0:
                member.write(block[:min(left, _CHUNK)])
                left -= _CHUNK
    return buf.getvalue()


def npz_declaring(key: str, shape: tuple[int, ...], descr: str = "<f8",
                  data: bytes = b"\0" * 80) -> bytes:
    """A stored npz whose member's header declares ``shape`` but holds only ``data``."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_STORED) as zf:
        zf.writestr(f"{key}.npy", _npy_header(shape, descr) + data)
    return buf.getvalue()


def npz_lying_header() -> bytes:
    """An npz whose ``t`` header claims 10^9 float64 (8 GB) in an 80-byte member."""
    return npz_declaring("t", (10**9,))


def npz_object() -> bytes:
    """An npz holding an object array (a pickle inside)."""
    buf = io.BytesIO()
    arr = np.empty(2, dtype=object)
    arr[0], arr[1] = {"a": 1}, [1, 2]
    member = io.BytesIO()
    np.lib.format.write_array(member, arr, allow_pickle=True)
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("events.npy", member.getvalue())
    return buf.getvalue()


def zipped(files: dict[str, bytes], compress: bool = True) -> bytes:
    """A zip archive of ``files`` (names as given: folders, ``..`` and all)."""
    buf = io.BytesIO()
    kind = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(buf, "w", compression=kind) as zf:
        for name, data in files.items():
            zf.writestr(name, data)
    return buf.getvalue()


def zip_stream_bomb(name: str, line: bytes, n_bytes: int, head: bytes = b"") -> bytes:
    """A zip with one member ``name``: ``head`` then ``line`` repeated to ``n_bytes``, deflated
    as it is written (400 MB of CSV rows take about 400 kB)."""
    buf = io.BytesIO()
    block = line * (_CHUNK // len(line))
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=6) as zf:
        with zf.open(name, "w", force_zip64=True) as member:
            member.write(head)
            left = n_bytes
            while left > 0:
                member.write(block[:min(left, len(block))])
                left -= len(block)
    return buf.getvalue()


def zip_with_link(name: str, target: str) -> bytes:
    """A zip whose member ``name`` is a symbolic link to ``target``."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        info = zipfile.ZipInfo(name)
        info.external_attr = (0o120777 << 16)
        zf.writestr(info, target)
    return buf.getvalue()


def mp4(path: Path, frames: int, width: int, height: int, fps: float = 30.0) -> bytes:
    """A black mp4v video of ``frames`` frames (it compresses to almost nothing)."""
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), fps, (width, height))
    frame = np.zeros((height, width, 3), np.uint8)
    for k in range(frames):
        frame[:8, :8] = k % 256  # a little change, so that every frame is coded
        writer.write(frame)
    writer.release()
    return path.read_bytes()


def recording_json(**fields: object) -> bytes:
    """A recording.json of a one-file recording (events.npz), with ``fields`` set over it."""
    meta: dict[str, object] = {
        "schema_version": 1, "id": "hostile", "task": "milk", "source": "generated",
        "fps": 30.0, "frame_count": 10, "label_source": "none", "units": {}, "labels": [],
        "files": ["events.npz"]}
    meta.update(fields)
    return json.dumps(meta).encode()


def deep_json(depth: int, inner: str = "0") -> bytes:
    """``[[[...0...]]]`` nested ``depth`` deep."""
    return ("[" * depth + inner + "]" * depth).encode()

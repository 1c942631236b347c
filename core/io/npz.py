"""Reading npz archives safely: sizes checked first, never a pickle, one open per file.

Every array of a recording is read here, with ``allow_pickle=False`` always. An archive is
opened once: its zip directory gives the declared uncompressed size, checked against
:attr:`RecordingLimits.max_uncompressed_bytes` before any member is inflated, and the same open
file is then handed to ``np.load``. :func:`iter_npz_rows` streams one member row by row (the
frames of ``rgbd.npz``) without holding the whole array.
"""

from __future__ import annotations

import zipfile
from collections.abc import Callable, Collection, Generator
from pathlib import Path
from typing import IO

import numpy as np
from numpy.typing import NDArray

from core.errors import RecordingFormatError
from core.io.format import NPZ_KEYS, RecordingLimits

__all__ = ["read_npz", "read_format_npz", "format_keys", "iter_npz_rows"]

KeyCheck = Callable[[frozenset[str]], None]
"""Called with the member names of an archive before any is read; raises to refuse it."""


def read_npz(name: str, path: Path, limits: RecordingLimits, check_keys: KeyCheck,
             load: Collection[str] | None = None) -> dict[str, np.ndarray]:
    """The arrays of an npz file, read once without pickles.

    Args:
        name: what the file is called in messages (``"trajectory.npz"``, an upload's name).
        path: where it is.
        limits: ``max_uncompressed_bytes`` bounds the declared total size.
        check_keys: called with the archive's array names before any is read.
        load: the arrays to read (default all).

    Raises:
        RecordingFormatError: not a zip, over the size limit, refused keys, an object array
            (a pickle) or a damaged member, naming the file.
    """
    try:
        fh = open(path, "rb")
    except OSError as exc:
        raise RecordingFormatError(f"{name}: not a readable npz archive ({exc})") from exc
    try:
        with fh:  # one open: the zip directory, then np.load on the same file
            _check_declared_size(name, fh, limits)
            fh.seek(0)
            with np.load(fh, allow_pickle=False) as npz:
                check_keys(frozenset(npz.files))
                return {k: npz[k] for k in (npz.files if load is None else load)}
    except RecordingFormatError:
        raise
    except (ValueError, OSError, zipfile.BadZipFile, EOFError, KeyError) as exc:
        raise RecordingFormatError(f"{name}: cannot be read without pickles ({exc})") from exc


def _check_declared_size(name: str, fh: IO[bytes], limits: RecordingLimits) -> None:
    try:
        with zipfile.ZipFile(fh) as zf:
            total = sum(info.file_size for info in zf.infolist())
    except (zipfile.BadZipFile, OSError) as exc:
        raise RecordingFormatError(f"{name}: not a readable npz archive ({exc})") from exc
    if total > limits.max_uncompressed_bytes:
        raise RecordingFormatError(
            f"{name}: uncompressed size {total} exceeds {limits.max_uncompressed_bytes}")


def format_keys(name: str) -> KeyCheck:
    """The key check of one of the format's npz files (:data:`core.io.format.NPZ_KEYS`)."""
    required, optional = NPZ_KEYS[name]

    def check(keys: frozenset[str]) -> None:
        if required - keys or keys - required - optional:
            raise RecordingFormatError(
                f"{name}: arrays {sorted(keys)}; required {sorted(required)}, "
                f"optional {sorted(optional)}")

    return check


def read_format_npz(name: str, path: Path, limits: RecordingLimits,
                    load: Collection[str] | None = None) -> dict[str, np.ndarray]:
    """One of the format's npz files (``trajectory.npz``, ...), its keys checked.

    Raises:
        RecordingFormatError: as :func:`read_npz`.
    """
    return read_npz(name, path, limits, format_keys(name), load)


def iter_npz_rows(name: str, path: Path,
                  key: str) -> Generator[NDArray[np.generic], None, None]:
    """The rows ``a[0], a[1], ...`` of array ``key`` of an npz, inflated one at a time.

    Memory is one row; reaching row k inflates the k rows before it (a compressed member has
    no index). The rows equal ``np.load(path)[key][i]``.

    Raises:
        RecordingFormatError: no such array, an object array, or a truncated member.
    """
    try:
        with zipfile.ZipFile(path) as zf, zf.open(f"{key}.npy") as fh:
            shape, fortran, dtype = _npy_header(fh)
            if dtype.hasobject:
                raise RecordingFormatError(f"{name}[{key!r}]: object arrays are not allowed")
            if fortran or len(shape) == 0:
                yield from np.lib.format.read_array(fh, allow_pickle=False)
                return
            for _ in range(shape[0]):
                yield _read_row(name, key, fh, shape[1:], dtype)
    except RecordingFormatError:
        raise
    except (zipfile.BadZipFile, KeyError, OSError, ValueError, EOFError) as exc:
        raise RecordingFormatError(f"{name}[{key!r}]: cannot be read ({exc})") from exc


def _npy_header(fh: IO[bytes]) -> tuple[tuple[int, ...], bool, np.dtype]:
    version = np.lib.format.read_magic(fh)
    if version == (1, 0):
        return np.lib.format.read_array_header_1_0(fh)
    return np.lib.format.read_array_header_2_0(fh)


def _read_row(name: str, key: str, fh: IO[bytes], shape: tuple[int, ...],
              dtype: np.dtype) -> NDArray[np.generic]:
    size = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
    data = fh.read(size)
    if len(data) != size:
        raise RecordingFormatError(f"{name}[{key!r}]: truncated ({len(data)} of {size} bytes)")
    return np.frombuffer(data, dtype=dtype).reshape(shape).copy()

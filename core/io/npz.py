"""Reading npz archives safely: sizes checked first, never a pickle, one open per file.

Every array of a recording is read here, with ``allow_pickle=False`` always. An archive is
opened once: its zip directory gives the declared uncompressed size, checked against
:attr:`RecordingLimits.max_uncompressed_bytes` before any member is inflated; then each
member's npy header (a few hundred bytes) gives its shape and dtype, and shape x itemsize is
checked against the member's declared size and the same budget before a byte of the array is
read (a header may claim more than the member holds: numpy would allocate the claim). The same
open file is then handed to ``np.load``.

:func:`iter_npz_rows` streams one member row by row (the frames of ``rgbd.npz``) without
holding the whole array; :func:`read_npz_row` reads row k of a member stored without
compression (as ``rgbd.npz`` is written) straight from its offset in the file, so one frame
costs one frame whatever k is.
"""

from __future__ import annotations

import math
import zipfile
from collections.abc import Callable, Collection, Generator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import numpy as np
from numpy.typing import NDArray

from core.errors import RecordingFormatError
from core.io.format import NPZ_KEYS, RecordingLimits

__all__ = ["NpzRows", "read_npz", "read_format_npz", "format_keys", "iter_npz_rows", "read_npz_row",
           "stored_member", "npz_headers", "NpyHeader"]

KeyCheck = Callable[[frozenset[str]], None]
"""Called with the member names of an archive before any is read; raises to refuse it."""

_MAX_NDIM = 8  # no array of the format has more dimensions


@dataclass(frozen=True)
class NpyHeader:
    """What the header of one npy member declares.

    Attributes:
        shape: the array's shape.
        dtype: its dtype.
        fortran: Fortran (column-major) order.
        nbytes: shape x itemsize [bytes].
        offset: where the array's data starts in the member [bytes].
    """

    shape: tuple[int, ...]
    dtype: np.dtype
    fortran: bool
    nbytes: int
    offset: int


HeaderCheck = Callable[[dict[str, NpyHeader]], None]
"""Called with every member's npy header before any array is read; raises to refuse."""


def read_npz(name: str, path: Path, limits: RecordingLimits, check_keys: KeyCheck,
             load: Collection[str] | None = None,
             check_headers: HeaderCheck | None = None) -> dict[str, np.ndarray]:
    """The arrays of an npz file, read once without pickles.

    Args:
        name: what the file is called in messages (``"trajectory.npz"``, an upload's name).
        path: where it is.
        limits: ``max_uncompressed_bytes`` bounds the declared total size and the bytes of the
            arrays read (shape x itemsize from their headers).
        check_keys: called with the archive's array names before any is read.
        load: the arrays to read (default all).
        check_headers: called with every member's header before any array is read (to refuse
            shapes before they are allocated).

    Raises:
        RecordingFormatError: not a zip, over the size limit, refused keys, an object array
            (a pickle) or a damaged member, naming the file.
    """
    try:
        fh = open(path, "rb")
    except OSError as exc:
        raise RecordingFormatError(f"{name}: not a readable npz archive ({exc})") from exc
    try:
        with fh:  # one open: the zip directory and the headers, then np.load on the same file
            headers = _headers(name, fh, limits)
            check_keys(frozenset(headers))
            if check_headers is not None:
                check_headers(headers)
            wanted = list(headers) if load is None else list(load)
            _check_budget(name, {k: headers[k] for k in wanted if k in headers}, limits)
            fh.seek(0)
            with np.load(fh, allow_pickle=False) as npz:
                return {k: npz[k] for k in wanted}
    except RecordingFormatError:
        raise
    except (ValueError, OSError, zipfile.BadZipFile, EOFError, KeyError) as exc:
        raise RecordingFormatError(f"{name}: cannot be read without pickles ({exc})") from exc


def npz_headers(name: str, path: Path,
                limits: RecordingLimits = RecordingLimits()) -> dict[str, NpyHeader]:
    """The npy header of every member of an npz file, read without reading any array.

    Raises:
        RecordingFormatError: not an npz archive, over ``limits``' declared size, a member
            that is not an npy array, an object array, or a header that claims more bytes
            than its member holds.
    """
    try:
        with open(path, "rb") as fh:
            return _headers(name, fh, limits)
    except OSError as exc:
        raise RecordingFormatError(f"{name}: not a readable npz archive ({exc})") from exc


def _headers(name: str, fh: IO[bytes], limits: RecordingLimits) -> dict[str, NpyHeader]:
    """Declared sizes (the zip directory), then each member's npy header, checked."""
    try:
        with zipfile.ZipFile(fh) as zf:
            infos = zf.infolist()
            total = sum(info.file_size for info in infos)
            if total > limits.max_uncompressed_bytes:
                raise RecordingFormatError(
                    f"{name}: uncompressed size {total} exceeds {limits.max_uncompressed_bytes}")
            return {_member_key(name, i): _member_header(name, zf, i) for i in infos}
    except RecordingFormatError:
        raise
    except (zipfile.BadZipFile, OSError, ValueError, EOFError, NotImplementedError) as exc:
        raise RecordingFormatError(f"{name}: not a readable npz archive ({exc})") from exc


def _member_key(name: str, info: zipfile.ZipInfo) -> str:
    if not info.filename.endswith(".npy"):
        raise RecordingFormatError(f"{name}: member {info.filename!r} is not an .npy array")
    return info.filename[:-4]


def _member_header(name: str, zf: zipfile.ZipFile, info: zipfile.ZipInfo) -> NpyHeader:
    where = f"{name}[{info.filename[:-4]!r}]"
    with zf.open(info) as member:
        shape, fortran, dtype = _npy_header(member)
        offset = member.tell()
    if dtype.hasobject:
        raise RecordingFormatError(f"{where}: object arrays are not allowed (no pickles)")
    if len(shape) > _MAX_NDIM:
        raise RecordingFormatError(f"{where}: {len(shape)} dimensions; at most {_MAX_NDIM}")
    nbytes = math.prod(shape) * dtype.itemsize  # Python ints: no overflow
    if offset + nbytes > info.file_size:
        raise RecordingFormatError(
            f"{where}: the header declares shape {shape} {dtype} ({nbytes} bytes) but the "
            f"member holds {max(info.file_size - offset, 0)} bytes of data")
    return NpyHeader(tuple(int(n) for n in shape), dtype, bool(fortran), nbytes, offset)


def _check_budget(name: str, headers: dict[str, NpyHeader], limits: RecordingLimits) -> None:
    total = sum(h.nbytes for h in headers.values())
    if total > limits.max_uncompressed_bytes:
        sizes = {k: f"{h.shape} {h.dtype}" for k, h in headers.items()}
        raise RecordingFormatError(
            f"{name}: arrays {sizes} take {total} bytes; the budget is "
            f"{limits.max_uncompressed_bytes}")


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


def read_npz_row(name: str, path: Path, key: str, k: int) -> NDArray[np.generic]:
    """Row ``a[k]`` of array ``key`` of an npz, read alone when the member is stored.

    A member stored without compression (``np.savez``) is read at its offset in the file: its
    npy header, then row k, nothing else (so its CRC, which covers the whole member, is not
    checked). A compressed member is streamed up to row k (:func:`iter_npz_rows`: one row of
    memory, k rows inflated).

    Raises:
        RecordingFormatError: no such array, a damaged member, or k outside the array.
    """
    try:
        with open(path, "rb") as fh, zipfile.ZipFile(fh) as zf:
            info = zf.getinfo(f"{key}.npy")
            if info.compress_type != zipfile.ZIP_STORED:
                return _streamed_row(name, path, key, k)
            fh.seek(_data_start(fh, info))
            shape, fortran, dtype = _npy_header(fh)
            if dtype.hasobject or fortran:
                raise RecordingFormatError(f"{name}[{key!r}]: not a plain C-order array")
            if not shape or not 0 <= k < shape[0]:
                raise RecordingFormatError(f"{name}[{key!r}]: no row {k} in shape {shape}")
            fh.seek(k * math.prod(shape[1:]) * dtype.itemsize, 1)
            return _read_row(name, key, fh, shape[1:], dtype)
    except RecordingFormatError:
        raise
    except (zipfile.BadZipFile, KeyError, OSError, ValueError, EOFError) as exc:
        raise RecordingFormatError(f"{name}[{key!r}]: cannot be read ({exc})") from exc


def stored_member(name: str, path: Path, key: str) -> bool:
    """Whether array ``key`` of an npz is stored without compression (readable at an offset).

    Raises:
        RecordingFormatError: no such array or not a zip archive.
    """
    try:
        with zipfile.ZipFile(path) as zf:
            return zf.getinfo(f"{key}.npy").compress_type == zipfile.ZIP_STORED
    except (OSError, KeyError, zipfile.BadZipFile) as exc:
        raise RecordingFormatError(f"{name}[{key!r}]: cannot be read ({exc})") from exc


class NpzRows:
    """Row k of one array of an npz, cheap when the indices run on (not thread-safe).

    A member stored without compression is read at row k's offset (:func:`read_npz_row`); a
    compressed one is streamed (:func:`iter_npz_rows`), kept open between calls, so the next
    index costs one row and an earlier one starts the stream again.

    Args:
        name: the archive's name in messages.
        path: the archive.
        key: the array.
    """

    def __init__(self, name: str, path: Path, key: str) -> None:
        self.name, self.path, self.key = name, path, key
        self._stored: bool | None = None
        self._rows: Generator[NDArray[np.generic], None, None] | None = None
        self._next = 0

    def row(self, k: int) -> NDArray[np.generic]:
        """Row ``k`` of the array.

        Raises:
            RecordingFormatError: no such array, a damaged member, or no row k.
        """
        if self._stored is None:
            self._stored = stored_member(self.name, self.path, self.key)
        if self._stored:
            return read_npz_row(self.name, self.path, self.key, k)
        if self._rows is None or k < self._next:
            self.close()
            self._rows = iter_npz_rows(self.name, self.path, self.key)
        for row in self._rows:
            self._next += 1
            if self._next == k + 1:
                return row
        raise RecordingFormatError(f"{self.name}[{self.key!r}]: no row {k}")

    def close(self) -> None:
        """Close the stream, if one is open."""
        if self._rows is not None:
            self._rows.close()
        self._rows, self._next = None, 0


def _streamed_row(name: str, path: Path, key: str, k: int) -> NDArray[np.generic]:
    if k >= 0:
        for i, row in enumerate(iter_npz_rows(name, path, key)):
            if i == k:
                return row
    raise RecordingFormatError(f"{name}[{key!r}]: no row {k}")


def _data_start(fh: IO[bytes], info: zipfile.ZipInfo) -> int:
    """Where a stored member's bytes start in the archive (after its local file header)."""
    fh.seek(info.header_offset)
    local = fh.read(30)
    if len(local) != 30 or local[:4] != b"PK\x03\x04":
        raise zipfile.BadZipFile(f"bad local header of {info.filename!r}")
    name_len = int.from_bytes(local[26:28], "little")
    extra_len = int.from_bytes(local[28:30], "little")
    return info.header_offset + 30 + name_len + extra_len


def _npy_header(fh: IO[bytes]) -> tuple[tuple[int, ...], bool, np.dtype]:
    version = np.lib.format.read_magic(fh)
    if version == (1, 0):
        return np.lib.format.read_array_header_1_0(fh, max_header_size=_MAX_HEADER)
    return np.lib.format.read_array_header_2_0(fh, max_header_size=_MAX_HEADER)


_MAX_HEADER = 10_000  # numpy's own default: a longer header is refused unread


def _read_row(name: str, key: str, fh: IO[bytes], shape: tuple[int, ...],
              dtype: np.dtype) -> NDArray[np.generic]:
    size = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
    data = fh.read(size)
    if len(data) != size:
        raise RecordingFormatError(f"{name}[{key!r}]: truncated ({len(data)} of {size} bytes)")
    return np.frombuffer(data, dtype=dtype).reshape(shape).copy()

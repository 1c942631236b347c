"""npz members sized from their headers before they are read; one row read at its offset."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np
import pytest

from core.errors import RecordingFormatError
from core.io import RecordingLimits
from core.io.npz import iter_npz_rows, npz_headers, read_npz, read_npz_row


def _header(shape: tuple[int, ...], descr: str) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": descr, "fortran_order": False,
                                               "shape": shape})
    return buf.getvalue()


def _archive(path: Path, members: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return path


def _any_keys(keys: frozenset[str]) -> None:
    pass


@pytest.fixture
def no_load(monkeypatch) -> list[str]:
    """Fails the test if np.load is reached: the refusal must come from the headers."""
    calls: list[str] = []
    monkeypatch.setattr(np, "load", lambda *a, **k: calls.append("np.load") or 1 / 0)
    return calls


def test_a_header_claiming_more_than_its_member_is_refused_unread(tmp_path, no_load) -> None:
    path = _archive(tmp_path / "lie.npz", {"t.npy": _header((10**9,), "<f8") + b"\0" * 80})
    with pytest.raises(RecordingFormatError, match=r"declares shape \(1000000000,\).*holds 80"):
        read_npz("lie.npz", path, RecordingLimits(), _any_keys)
    assert no_load == []


def test_arrays_over_the_budget_are_refused_unread(tmp_path, no_load) -> None:
    a = np.zeros((1000, 100))
    buf = io.BytesIO()
    np.save(buf, a)
    path = _archive(tmp_path / "big.npz", {"position.npy": buf.getvalue()})
    with pytest.raises(RecordingFormatError, match="800000 bytes; the budget is 500000|"
                                                  "uncompressed size"):
        read_npz("big.npz", path, RecordingLimits(max_uncompressed_bytes=500_000), _any_keys)
    assert no_load == []


def test_an_object_array_is_refused_unread(tmp_path, no_load) -> None:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.array([{}, []], dtype=object), allow_pickle=True)
    path = _archive(tmp_path / "obj.npz", {"events.npy": buf.getvalue()})
    with pytest.raises(RecordingFormatError, match="object arrays are not allowed"):
        read_npz("obj.npz", path, RecordingLimits(), _any_keys)
    assert no_load == []


def test_headers_are_read_without_the_arrays(tmp_path) -> None:
    path = tmp_path / "a.npz"
    np.savez_compressed(path, rgb=np.zeros((7, 4, 5, 3), np.uint8), t=np.arange(3.0))
    headers = npz_headers("a.npz", path)
    assert headers["rgb"].shape == (7, 4, 5, 3) and headers["rgb"].nbytes == 420
    assert headers["t"].dtype == np.float64 and headers["t"].nbytes == 24


@pytest.mark.parametrize("compressed", [False, True])
def test_row_k_equals_the_array_row(tmp_path, compressed: bool) -> None:
    rng = np.random.default_rng(3)
    rgb = rng.integers(0, 256, (12, 6, 8, 3), dtype=np.uint8)
    path = tmp_path / "rgbd.npz"
    (np.savez_compressed if compressed else np.savez)(path, rgb=rgb, depth=np.ones((12, 6, 8)))
    for k in (0, 5, 11):
        np.testing.assert_array_equal(read_npz_row("rgbd.npz", path, "rgb", k), rgb[k])
    with pytest.raises(RecordingFormatError, match="no row 12"):
        read_npz_row("rgbd.npz", path, "rgb", 12)


def test_a_stored_row_is_read_alone(tmp_path) -> None:
    """Frame k of a stored archive is read at its offset: earlier frames are never read."""
    rgb = np.arange(10 * 4 * 4 * 3, dtype=np.uint64).astype(np.uint8).reshape(10, 4, 4, 3)
    path = tmp_path / "rgbd.npz"
    np.savez(path, rgb=rgb)
    data = bytearray(path.read_bytes())
    start = data.index(rgb[0].tobytes())
    data[start:start + 3 * rgb[0].nbytes] = b"\xee" * (3 * rgb[0].nbytes)  # spoil frames 0-2
    path.write_bytes(bytes(data))
    np.testing.assert_array_equal(read_npz_row("rgbd.npz", path, "rgb", 7), rgb[7])
    with pytest.raises(RecordingFormatError, match="CRC"):  # the stream reads them all
        list(iter_npz_rows("rgbd.npz", path, "rgb"))

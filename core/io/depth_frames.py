"""The depth frames of one recording by index, one frame in memory at a time.

From memory (``Recording.depth``), or from ``depth.npz`` (uint16 mm) or ``rgbd.npz`` (float32
m): a member stored without compression is read at frame k's offset
(:func:`core.io.npz.read_npz_row`); a compressed one is streamed row by row, so indices that
run on are cheap and an earlier index starts the stream again (it has no index,
:func:`core.io.npz.iter_npz_rows`).
"""

from __future__ import annotations

import threading

import numpy as np
from numpy.typing import NDArray

from core.errors import NotFound
from core.io.format import Recording
from core.io.npz import NpzRows

__all__ = ["DepthReader"]


class DepthReader:
    """Depth frame k of a recording as (H, W) float32 metres (0 = no measurement).

    Safe to call from several threads.

    Args:
        rec: the recording.
    """

    def __init__(self, rec: Recording) -> None:
        self.rec = rec
        self._lock = threading.Lock()
        self._rows: NpzRows | None = None

    def frame(self, k: int) -> NDArray[np.float32]:
        """Depth frame ``k`` (H, W) float32 [m].

        Raises:
            NotFound: k outside [0, frame_count) or the recording has no depth.
        """
        rec = self.rec
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or not (
                0 <= k < rec.frame_count):
            raise NotFound(f"frame {k!r} does not exist; frames are 0..{rec.frame_count - 1}")
        if not rec.has_depth:
            raise NotFound(f"recording {rec.id!r} has no depth (files: {rec.files})")
        with self._lock:
            if rec.depth is not None:
                return rec.depth[int(k)]
            if self._rows is None:
                name, key = (("depth.npz", "depth_mm") if "depth.npz" in rec.files
                             else ("rgbd.npz", "depth"))
                self._rows = NpzRows(name, rec.folder() / name, key)
            return _metres(self._rows.name, self._rows.row(int(k)))

    def close(self) -> None:
        """Release the open archive."""
        with self._lock:
            if self._rows is not None:
                self._rows.close()


def _metres(name: str, row: np.ndarray) -> NDArray[np.float32]:
    """A depth row in metres: depth.npz holds millimetres, rgbd.npz metres."""
    if name == "depth.npz":
        return np.asarray(row, dtype=np.float32) * np.float32(1e-3)
    return np.asarray(row, dtype=np.float32)

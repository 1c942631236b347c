"""Step 2: segment identities carried from frame to frame by overlap and colour."""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from core.semantic.vision.params import VisionParams

__all__ = ["SegmentTracker"]


class SegmentTracker:
    """Carries segment identities from frame to frame by overlap and colour (step 2)."""

    def __init__(self, params: VisionParams = VisionParams()) -> None:
        self.params = params
        self._prev: NDArray[np.int32] | None = None
        self._prev_tracks = np.zeros(1, np.int64)
        self._prev_colour = np.zeros((1, 3))
        self.n_tracks = 0

    def update(self, labels: NDArray[np.int32], rgb: NDArray[np.uint8]) -> NDArray[np.int64]:
        """Track id (>= 1) of each label of this frame, index 0 (unassigned) -> 0."""
        n = int(labels.max()) + 1
        area = np.bincount(labels.ravel(), minlength=n).astype(np.float64)
        colour = _mean_lab(labels, rgb, n, area)
        tracks = np.zeros(n, np.int64)
        if self._prev is None:
            tracks[1:] = self._new(n - 1)
        else:
            self._match(self._prev, labels, n, area, colour, tracks)
        self._prev, self._prev_tracks, self._prev_colour = labels, tracks, colour
        self._prev_area = area
        return tracks

    def _new(self, k: int) -> NDArray[np.int64]:
        ids = np.arange(self.n_tracks + 1, self.n_tracks + 1 + k)
        self.n_tracks += k
        return ids

    def _match(self, prev: NDArray[np.int32], labels: NDArray[np.int32], n: int,
               area: NDArray[np.float64], colour: NDArray[np.float64],
               tracks: NDArray[np.int64]) -> None:
        """Give each segment (largest first) the track of its best-overlapping previous one."""
        np_ = len(self._prev_tracks)
        joint = np.bincount((prev.ravel().astype(np.int64) * n + labels.ravel()),
                            minlength=np_ * n).reshape(np_, n)
        joint[0, :] = 0
        joint[:, 0] = 0
        taken = set()
        for c in np.argsort(-area[1:]) + 1:
            for p in np.argsort(-joint[:, c])[:3]:
                ov = joint[p, c]
                if ov == 0:
                    break
                if p in taken or ov < self.params.track_overlap * min(area[c], self._prev_area[p]):
                    continue
                if np.linalg.norm(colour[c] - self._prev_colour[p]) > self.params.colour_tolerance:
                    continue
                tracks[c] = self._prev_tracks[p]
                taken.add(p)
                break
            if tracks[c] == 0:
                tracks[c] = self._new(1)[0]


def _mean_lab(labels: NDArray[np.int32], rgb: NDArray[np.uint8], n: int,
              area: NDArray[np.float64]) -> NDArray[np.float64]:
    """Mean CIE Lab colour (n, 3) of each label."""
    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2LAB).reshape(-1, 3).astype(np.float64)
    flat = labels.ravel()
    out = np.stack([np.bincount(flat, lab[:, k], minlength=n) for k in range(3)], axis=1)
    return out / np.maximum(area, 1.0)[:, None]


"""Step 3: which segments touch, in 3-D from back-projected depth or, without depth, in 2-D.

Two segments touch when at least ``min_touch_pixels`` pairs of neighbouring border pixels (up to
``border_reach`` pixels apart in the image) are closer than ``touch_distance`` in 3-D. Without
depth, segments touch when they share at least ``min_touch_pixels`` 4-neighbour border pixels.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from core.errors import ShapeMismatch
from core.io import CameraIntrinsics
from core.semantic.vision.params import TouchingParams, VisionParams

__all__ = ["back_project", "touch_counts", "touching_pairs"]


def back_project(depth: NDArray[np.float32], camera: CameraIntrinsics) -> NDArray[np.float32]:
    """Camera-frame points (H, W, 3) [m] of a depth image (H, W) [m]: X=(u-cx)z/fx, Y=(v-cy)z/fy.

    Raises:
        ShapeMismatch: depth size differs from the camera's.
    """
    h, w = depth.shape
    if (w, h) != (camera.width, camera.height):
        raise ShapeMismatch(f"depth {w}x{h} differs from camera {camera.width}x{camera.height}")
    u = (np.arange(w, dtype=np.float32) - camera.cx) / camera.fx
    v = (np.arange(h, dtype=np.float32) - camera.cy) / camera.fy
    z = depth.astype(np.float32)
    return np.stack([z * u[None, :], z * v[:, None], z], axis=-1)


def _shifts(reach: int) -> list[tuple[int, int]]:
    return [(dy * s, dx * s) for s in range(1, reach + 1)
            for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1))]


def _views(a: np.ndarray, dy: int, dx: int) -> tuple[np.ndarray, np.ndarray]:
    h, w = a.shape[:2]
    y0, y1 = slice(0, h - dy), slice(dy, h)
    x0, x1 = (slice(0, w - dx), slice(dx, w)) if dx >= 0 else (slice(-dx, w), slice(0, w + dx))
    return a[y0, x0], a[y1, x1]


def touching_pairs(labels: NDArray[np.int32], points: NDArray[np.float32] | None,
                   params: VisionParams = VisionParams()) -> set[tuple[int, int]]:
    """Pairs (a, b), a < b, of segments that touch (module docstring)."""
    counts = touch_counts(labels, points, params.touching)
    return {p for p, c in counts.items() if c >= params.touching.min_touch_pixels}


def touch_counts(labels: NDArray[np.int32], points: NDArray[np.float32] | None,
                 params: TouchingParams = TouchingParams()) -> dict[tuple[int, int], int]:
    """Number of close border-pixel pairs of each pair of segments (a, b), a < b.

    Args:
        labels: (H, W) segment labels, 0 = unassigned.
        points: (H, W, 3) back-projected points [m] (z = 0: no measurement), or None for the
            2-D fallback.
        params: the touching parameters.
    """
    n = int(labels.max()) + 1
    codes = []
    shifts = _shifts(params.border_reach) if points is not None else [(0, 1), (1, 0)]
    for dy, dx in shifts:
        a, b = _views(labels, dy, dx)
        m = (a != b) & (a > 0) & (b > 0)
        if points is not None:
            pa, pb = _views(points, dy, dx)
            m &= (pa[:, :, 2] > 0) & (pb[:, :, 2] > 0)
            idx = np.nonzero(m)
            d2 = ((pa[idx] - pb[idx]) ** 2).sum(axis=1)
            sel = d2 < params.touch_distance**2
            la, lb = a[idx][sel], b[idx][sel]
        else:
            la, lb = a[m], b[m]
        codes.append(np.minimum(la, lb).astype(np.int64) * n + np.maximum(la, lb))
    allc = np.concatenate(codes) if codes else np.zeros(0, np.int64)
    uniq, cnt = np.unique(allc, return_counts=True)
    return {(int(c // n), int(c % n)): int(k) for c, k in zip(uniq, cnt, strict=True)}


"""Step 1: segments of uniform colour and continuous depth in one frame (package docstring).

Also the depth preprocessing shared with the touching test: small holes filled, then a 5x5
median (:func:`smooth_depth`).
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from core.errors import ShapeMismatch
from core.semantic.vision.params import VisionParams

__all__ = ["KERNEL", "segment_frame", "smooth_depth"]

KERNEL = np.ones((3, 3), np.uint8)


def segment_frame(rgb: NDArray[np.uint8], depth: NDArray[np.float32] | None,
                  params: VisionParams = VisionParams()) -> NDArray[np.int32]:
    """Segment one frame into regions of uniform colour and continuous depth.

    Args:
        rgb: (H, W, 3) uint8 RGB.
        depth: (H, W) float32 [m], 0 = no measurement; None for the colour-only fallback.
        params: pipeline parameters.

    Returns:
        Labels (H, W) int32: 0 unassigned, 1..n segments.

    Raises:
        ShapeMismatch: rgb not (H, W, 3) uint8 or depth not (H, W).
    """
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ShapeMismatch(f"rgb must be (H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
    lab = cv2.cvtColor(cv2.GaussianBlur(rgb, (3, 3), 0), cv2.COLOR_RGB2LAB)
    grad = cv2.morphologyEx(lab, cv2.MORPH_GRADIENT, KERNEL).astype(np.float32)
    chroma = np.maximum(grad[:, :, 1], grad[:, :, 2])
    g = np.maximum(grad[:, :, 0] * params.lightness_weight, chroma)
    edges = g > params.colour_edge
    if depth is not None:
        if depth.shape != rgb.shape[:2]:
            raise ShapeMismatch(f"depth {depth.shape} must match the image {rgb.shape[:2]}")
        edges |= _depth_edges(depth, params)
    n, labels, stats, _ = cv2.connectedComponentsWithStats((~edges).astype(np.uint8),
                                                           connectivity=4, ltype=cv2.CV_32S)
    keep = stats[:, cv2.CC_STAT_AREA] >= params.min_area
    keep[0] = False
    new_id = np.where(keep, np.cumsum(keep), 0).astype(np.int32)
    z = None if depth is None else smooth_depth(depth)
    return _fill(new_id[labels], z, params)


def _depth_edges(depth: NDArray[np.float32], params: VisionParams) -> NDArray[np.bool_]:
    z = smooth_depth(depth)
    jump = cv2.morphologyEx(z, cv2.MORPH_GRADIENT, KERNEL)
    return (z > 0) & (jump > params.depth_edge_abs + params.depth_edge_rel * z)


def _fill(labels: NDArray[np.int32], depth: NDArray[np.float32] | None,
          params: VisionParams) -> NDArray[np.int32]:
    """Give unassigned pixels the label of a 4-neighbour, ``fill_iterations`` times.

    With depth, the neighbour nearest in depth wins, and only if it is within the depth-edge
    tolerance (an edge pixel joins the surface it lies on, never one across a jump); without
    depth, the largest neighbouring label.
    """
    lab = labels.copy()
    if depth is not None:
        tol = params.depth_edge_abs + params.depth_edge_rel * depth
    for _ in range(params.fill_iterations):
        empty = lab == 0
        if not empty.any():
            break
        cand_l = _neighbours(lab)
        if depth is None:
            best = cand_l.max(axis=0)
        else:
            cand_z = _neighbours(depth)
            cost = np.where(cand_l > 0, np.abs(cand_z - depth[None]), np.inf)
            pick = cost.argmin(axis=0)
            best = np.take_along_axis(cand_l, pick[None], axis=0)[0]
            best[np.take_along_axis(cost, pick[None], axis=0)[0] > tol] = 0
        lab = np.where(empty, best, lab)
    return lab


def _neighbours(a: np.ndarray) -> np.ndarray:
    """The 4 neighbours of every pixel, (4, H, W), edge-replicated."""
    p = np.pad(a, 1, mode="edge")
    return np.stack([p[:-2, 1:-1], p[2:, 1:-1], p[1:-1, :-2], p[1:-1, 2:]])


def _fill_holes(depth: NDArray[np.float32]) -> NDArray[np.float32]:
    """Depth with small holes (0) filled by the farthest neighbour (two passes)."""
    z = depth.astype(np.float32)
    for _ in range(2):
        z = np.where(z > 0, z, cv2.dilate(z, KERNEL))
    return z


def smooth_depth(depth: NDArray[np.float32]) -> NDArray[np.float32]:
    """5x5 median of the hole-filled depth."""
    return np.asarray(cv2.medianBlur(_fill_holes(depth), 5), dtype=np.float32)


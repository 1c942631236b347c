"""Step 1: segments of uniform colour, continuous depth and smooth surface in one frame.

Edges are where the colour changes (morphological gradient in CIE Lab, lightness down-weighted
so that shading does not cut objects), where the depth jumps (by more than
``depth_edge_abs + depth_edge_rel * z``) and, when ``normal_edge_deg`` > 0 and the camera is
known, where the surface normal turns by more than that angle within 3x3 pixels (a crease
between two surfaces at one depth). The connected regions of the other pixels, at least
``min_area`` pixels large, are the segments; edge pixels are given to a neighbouring segment
on their own surface (:func:`_fill`).

The depth is smoothed (:func:`smooth_depth`: small holes filled, then a 5x5 median). The sensor
loses pixels on both sides of a depth edge; filled from the far side, the median keeps every
segment's silhouette on its own surface (what the touching test needs) but erases an object
thinner than a few pixels in front of a far background (a finger, a stream of milk). With
``thin_edges`` the depth edges are therefore also taken from the depth filled from the near
side, which keeps such objects apart; everything else uses the far-filled depth.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from core.errors import ShapeMismatch
from core.io import CameraIntrinsics
from core.semantic.vision.params import SegmentationParams, VisionParams

__all__ = ["KERNEL", "segment_frame", "segment_smoothed", "smooth_depth", "surface_normals"]

KERNEL = np.ones((3, 3), np.uint8)


def segment_frame(rgb: NDArray[np.uint8], depth: NDArray[np.float32] | None,
                  params: VisionParams = VisionParams(),
                  camera: CameraIntrinsics | None = None) -> NDArray[np.int32]:
    """Segment one frame into regions of uniform colour and continuous depth.

    Args:
        rgb: (H, W, 3) uint8 RGB.
        depth: (H, W) float32 [m], 0 = no measurement; None for the colour-only fallback.
        params: pipeline parameters (their ``segmentation`` group).
        camera: intrinsics, needed for normal edges (without, normals are not used).

    Returns:
        Labels (H, W) int32: 0 unassigned, 1..n segments.

    Raises:
        ShapeMismatch: rgb not (H, W, 3) uint8 or depth not (H, W).
    """
    _check_rgb(rgb)
    if depth is not None and depth.shape != rgb.shape[:2]:
        raise ShapeMismatch(f"depth {depth.shape} must match the image {rgb.shape[:2]}")
    seg = params.segmentation
    z = None if depth is None else smooth_depth(depth)
    thin = None if depth is None or not seg.thin_edges else smooth_depth(depth, "near")
    return segment_smoothed(rgb, z, seg, camera, thin)


def _check_rgb(rgb: NDArray[np.uint8]) -> None:
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ShapeMismatch(f"rgb must be (H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")


def segment_smoothed(rgb: NDArray[np.uint8], z: NDArray[np.float32] | None,
                     params: SegmentationParams, camera: CameraIntrinsics | None = None,
                     z_near: NDArray[np.float32] | None = None) -> NDArray[np.int32]:
    """:func:`segment_frame` on depth already smoothed by :func:`smooth_depth`.

    Args:
        rgb: (H, W, 3) uint8 RGB.
        z: (H, W) [m] depth smoothed with holes filled from the far side, or None.
        params: the segmentation parameters.
        camera: intrinsics, for normal edges.
        z_near: (H, W) [m] the depth smoothed with holes filled from the near side, for the
            depth edges of thin objects (module docstring), or None.
    """
    _check_rgb(rgb)
    lab = cv2.cvtColor(cv2.GaussianBlur(rgb, (3, 3), 0), cv2.COLOR_RGB2LAB)
    grad = cv2.morphologyEx(lab, cv2.MORPH_GRADIENT, KERNEL).astype(np.float32)
    chroma = np.maximum(grad[:, :, 1], grad[:, :, 2])
    edges = np.maximum(grad[:, :, 0] * params.lightness_weight, chroma) > params.colour_edge
    if z is not None:
        if z.shape != rgb.shape[:2]:
            raise ShapeMismatch(f"depth {z.shape} must match the image {rgb.shape[:2]}")
        for zz in (z,) if z_near is None else (z, z_near):
            jump = cv2.morphologyEx(zz, cv2.MORPH_GRADIENT, KERNEL)
            edges |= (zz > 0) & (jump > params.depth_edge_abs + params.depth_edge_rel * zz)
        if params.normal_edge_deg > 0 and camera is not None:
            edges |= _normal_edges(z, camera, params.normal_edge_deg)
    n, labels, stats, _ = cv2.connectedComponentsWithStats((~edges).astype(np.uint8),
                                                           connectivity=4, ltype=cv2.CV_32S)
    keep = stats[:, cv2.CC_STAT_AREA] >= params.min_area
    keep[0] = False
    new_id = np.where(keep, np.cumsum(keep), 0).astype(np.int32)
    return _fill(new_id[labels], z, params)


def surface_normals(z: NDArray[np.float32], camera: CameraIntrinsics) -> NDArray[np.float32]:
    """Unit surface normals (H, W, 3) in the camera frame of a smoothed depth image (H, W) [m].

    From the depth's 5x5 Sobel derivatives: n ~ (-fx dz/du / z, -fy dz/dv / z, 1), the
    normal of the surface z(X, Y) where X = (u - cx) z / fx (small-angle form: the perspective
    terms of the derivative are left out).
    """
    dzdu = cv2.Sobel(z, cv2.CV_32F, 1, 0, ksize=5) / np.float32(128.0)
    dzdv = cv2.Sobel(z, cv2.CV_32F, 0, 1, ksize=5) / np.float32(128.0)
    inv = np.where(z > 0, 1.0 / np.maximum(z, 1e-3), 0.0).astype(np.float32)
    n = np.stack([-camera.fx * dzdu * inv, -camera.fy * dzdv * inv, np.ones_like(z)], axis=-1)
    return (n / np.linalg.norm(n, axis=-1, keepdims=True)).astype(np.float32)


def _normal_edges(z: NDArray[np.float32], camera: CameraIntrinsics,
                  angle_deg: float) -> NDArray[np.bool_]:
    """Pixels whose 3x3 neighbourhood holds normals more than ``angle_deg`` apart."""
    n = surface_normals(z, camera)
    spread = cv2.morphologyEx(n, cv2.MORPH_GRADIENT, KERNEL)  # per component max - min
    chord = 2.0 * np.sin(np.radians(angle_deg) / 2.0)
    return (z > 0) & (np.linalg.norm(spread, axis=-1) > chord)


def _fill(labels: NDArray[np.int32], depth: NDArray[np.float32] | None,
          params: SegmentationParams) -> NDArray[np.int32]:
    """Give unassigned pixels the label of a 4-neighbour, ``fill_iterations`` times.

    With depth, the neighbour nearest in depth wins, and only if it is within the depth-edge
    tolerance (an edge pixel joins the surface it lies on, never one across a jump); without
    depth, the largest neighbouring label. Only the unassigned pixels are visited.
    """
    lab = labels.copy()
    h, w = lab.shape
    flat = lab.ravel()
    zf = None if depth is None else depth.ravel()
    for _ in range(params.fill_iterations):
        idx = np.flatnonzero(flat == 0)
        if idx.size == 0:
            break
        nb = _neighbour_index(idx, h, w)  # (4, K)
        cand = flat[nb]
        if zf is None:
            best = cand.max(axis=0)
        else:
            z0 = zf[idx]
            cost = np.where(cand > 0, np.abs(zf[nb] - z0[None]), np.inf)
            pick = cost.argmin(axis=0)
            cols = np.arange(idx.size)
            best = cand[pick, cols]
            tol = params.depth_edge_abs + params.depth_edge_rel * z0
            best[cost[pick, cols] > tol] = 0
        flat[idx] = best
    return lab


def _neighbour_index(idx: NDArray[np.int64], h: int, w: int) -> NDArray[np.int64]:
    """Flat indices (4, K) of the 4 neighbours of flat pixel indices ``idx``, edge-replicated."""
    y, x = np.divmod(idx, w)
    up, down = np.maximum(y - 1, 0), np.minimum(y + 1, h - 1)
    left, right = np.maximum(x - 1, 0), np.minimum(x + 1, w - 1)
    return np.stack([up * w + x, down * w + x, y * w + left, y * w + right])


def _fill_holes(depth: NDArray[np.float32], side: str) -> NDArray[np.float32]:
    """Depth with small holes (0) filled by the nearest or farthest neighbour (two passes).

    (Module docstring: which side, and why.)
    """
    z = depth.astype(np.float32)
    if side == "far":
        for _ in range(2):
            z = np.where(z > 0, z, cv2.dilate(z, KERNEL))
        return z
    far = np.float32(1e6)
    for _ in range(2):
        near = cv2.erode(np.where(z > 0, z, far), KERNEL)
        z = np.where(z > 0, z, np.where(near < far, near, 0.0)).astype(np.float32)
    return z


def smooth_depth(depth: NDArray[np.float32], hole_fill: str = "far") -> NDArray[np.float32]:
    """5x5 median of the depth (H, W) [m] with its holes filled (``"far"`` or ``"near"``)."""
    return np.asarray(cv2.medianBlur(_fill_holes(depth, hole_fill), 5), dtype=np.float32)

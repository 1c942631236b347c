"""Model-free RGB-D vision: segments, their tracks, touching relations, semantic events.

The pipeline of thesis 2.1.1 and 4.1 (after Aksoy et al.), built from OpenCV primitives:

1. Segmentation (:func:`segment_frame`): pixels are split by colour edges (morphological
   gradient in CIE Lab, lightness down-weighted so that shading does not cut objects) and by
   depth discontinuities (a jump larger than ``depth_edge_abs + depth_edge_rel * z``); the
   connected regions of the remaining pixels, at least ``min_area`` pixels large, are the
   segments; edge pixels are given to a neighbouring segment.
2. Tracking (:class:`SegmentTracker`): a segment inherits the track of the previous frame's
   segment it overlaps most (overlap >= ``track_overlap`` of the smaller of the two, similar
   mean colour); otherwise it starts a new track.
3. Touching (:func:`touching_pairs`): two segments touch when at least ``min_touch_pixels``
   pairs of neighbouring border pixels (up to ``border_reach`` pixels apart in the image) are
   closer than ``touch_distance`` in 3-D, after back-projecting the depth with the camera
   intrinsics. A 2-D adjacency test alone would call a hand hovering above an object a touch.
   **2-D fallback** for RGB-only video: without depth, segments touch when they share at least
   ``min_touch_pixels`` 4-neighbour border pixels (this over-reports touches of overlapping
   objects, e.g. a hand in front of a bowl).
4. De-noising in time (the thesis's raw vision is noisy too; this only removes flicker):
   presence of each track and each touching relation is median-filtered over
   ``temporal_window`` frames; tracks present in fewer than ``min_track_frames`` frames (1 s)
   are dropped. The ends of each touching interval are then moved to where its close-pair count
   crosses ``edge_level`` x its median count (border pixels come within ``touch_distance`` a
   few frames before surfaces meet; without this, touches are seen early and untouches late).
5. Events (2.1.1): E(t) = 1 when, between frames t-1 and t, a track appears or disappears or a
   pair starts or stops touching; E(0) = 0. The relation table (T, P) uses the SEC codes
   1 touching, 2 not touching, 9 either segment absent, for every pair of tracks that touched
   in at least one frame.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import median_filter

from core.errors import InvalidParameter, ShapeMismatch
from core.io import CameraIntrinsics, Recording, read_depth, read_rgb

__all__ = [
    "VisionParams",
    "VisionResult",
    "SegmentTracker",
    "segment_frame",
    "back_project",
    "touching_pairs",
    "touch_counts",
    "process_frames",
    "process_recording",
    "event_frames",
    "match_events",
]

_KERNEL = np.ones((3, 3), np.uint8)


@dataclass(frozen=True)
class VisionParams:
    """Parameters of the pipeline (module docstring); lengths in metres, sizes in pixels.

    The defaults were chosen on development clips (seeds 0 and 1, 3 per task), not on the
    benchmark's (seed 1000); ``bench/vision.py`` reports recall and precision beside what as
    many events at random frames would score. With the camera framed on the workspace, a
    3-frame median (single-frame flicker only) beat 5 and 7 frames on both development seeds in
    recall and precision: the wider windows delayed short touches past the +-3 frame tolerance.
    """

    colour_edge: float = 12.0
    lightness_weight: float = 0.25
    depth_edge_abs: float = 0.012  # [m]
    depth_edge_rel: float = 0.015  # [1]
    min_area: int = 20  # [px]
    fill_iterations: int = 3
    touch_distance: float = 0.008  # [m]
    min_touch_pixels: int = 3
    border_reach: int = 2  # [px]
    track_overlap: float = 0.3
    colour_tolerance: float = 40.0  # Lab units
    temporal_window: int = 3  # [frames], odd
    min_track_frames: int = 30  # [frames]
    edge_level: float = 0.85  # [1] of a touch's median close-pair count, 0 = no refinement

    def __post_init__(self) -> None:
        for name in ("colour_edge", "touch_distance", "depth_edge_abs"):
            if not getattr(self, name) > 0:
                raise InvalidParameter(f"{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("min_area", "min_touch_pixels", "border_reach", "min_track_frames"):
            if int(getattr(self, name)) < 1:
                raise InvalidParameter(f"{name} must be >= 1, got {getattr(self, name)!r}")
        if self.temporal_window < 1 or self.temporal_window % 2 == 0:
            raise InvalidParameter(f"temporal_window must be odd and >= 1, got "
                                   f"{self.temporal_window}")


@dataclass(frozen=True)
class VisionResult:
    """Events and relations of a clip.

    Attributes:
        events: E(t) (T,) uint8 0/1.
        relations: (T, P) int8 SEC codes 1 touching / 2 not touching / 9 absent.
        pairs: (P, 2) int32 track ids of the relation rows.
        presence: (T, N) bool, track n seen in frame t (after de-noising).
        kinds: (T, 4) int32 counts of touch, untouch, appear, disappear at each frame.
        used_depth: whether 3-D touching was used (False: 2-D fallback).
        track_map: (T, H, W) int32 track id of every pixel (0 = none), when asked for.
    """

    events: NDArray[np.uint8]
    relations: NDArray[np.int8]
    pairs: NDArray[np.int32]
    presence: NDArray[np.bool_]
    kinds: NDArray[np.int32]
    used_depth: bool
    track_map: NDArray[np.int32] | None = None


# ----------------------------------------------------------------------------- segmentation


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
    grad = cv2.morphologyEx(lab, cv2.MORPH_GRADIENT, _KERNEL).astype(np.float32)
    chroma = np.maximum(grad[:, :, 1], grad[:, :, 2])
    g = np.maximum(grad[:, :, 0] * params.lightness_weight, chroma)
    edges = g > params.colour_edge
    if depth is not None:
        if depth.shape != rgb.shape[:2]:
            raise ShapeMismatch(f"depth {depth.shape} must match the image {rgb.shape[:2]}")
        edges |= _depth_edges(depth, params)
    n, labels, stats, _ = cv2.connectedComponentsWithStats((~edges).astype(np.uint8), 4,
                                                           cv2.CV_32S)
    keep = stats[:, cv2.CC_STAT_AREA] >= params.min_area
    keep[0] = False
    new_id = np.where(keep, np.cumsum(keep), 0).astype(np.int32)
    z = None if depth is None else _smooth_depth(depth)
    return _fill(new_id[labels], z, params)


def _depth_edges(depth: NDArray[np.float32], params: VisionParams) -> NDArray[np.bool_]:
    z = _smooth_depth(depth)
    jump = cv2.morphologyEx(z, cv2.MORPH_GRADIENT, _KERNEL)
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
        cand_l, cand_z = _neighbours(lab), None if depth is None else _neighbours(depth)
        if cand_z is None:
            best = cand_l.max(axis=0)
        else:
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


# ----------------------------------------------------------------------------- touching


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
    """Pairs (a, b), a < b, of segments that touch (module docstring, step 3)."""
    counts = touch_counts(labels, points, params)
    return {p for p, c in counts.items() if c >= params.min_touch_pixels}


def touch_counts(labels: NDArray[np.int32], points: NDArray[np.float32] | None,
                 params: VisionParams = VisionParams()) -> dict[tuple[int, int], int]:
    """Number of close border-pixel pairs of each pair of segments (a, b), a < b.

    Args:
        labels: (H, W) segment labels, 0 = unassigned.
        points: (H, W, 3) back-projected points [m] (z = 0: no measurement), or None for the
            2-D fallback.
        params: pipeline parameters.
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


# ----------------------------------------------------------------------------- tracking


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
            self._match(labels, n, area, colour, tracks)
        self._prev, self._prev_tracks, self._prev_colour = labels, tracks, colour
        self._prev_area = area
        return tracks

    def _new(self, k: int) -> NDArray[np.int64]:
        ids = np.arange(self.n_tracks + 1, self.n_tracks + 1 + k)
        self.n_tracks += k
        return ids

    def _match(self, labels, n, area, colour, tracks) -> None:
        np_ = len(self._prev_tracks)
        joint = np.bincount((self._prev.ravel().astype(np.int64) * n + labels.ravel()),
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


def _mean_lab(labels, rgb, n, area) -> NDArray[np.float64]:
    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2LAB).reshape(-1, 3).astype(np.float64)
    flat = labels.ravel()
    out = np.stack([np.bincount(flat, lab[:, k], minlength=n) for k in range(3)], axis=1)
    return out / np.maximum(area, 1.0)[:, None]


# ----------------------------------------------------------------------------- clip


def process_frames(rgb: NDArray[np.uint8], depth: NDArray[np.float32] | None,
                   camera: CameraIntrinsics | None,
                   params: VisionParams = VisionParams(),
                   keep_track_map: bool = False) -> VisionResult:
    """Run the pipeline over a clip.

    Args:
        rgb: (T, H, W, 3) uint8 RGB frames.
        depth: (T, H, W) float32 [m] or None (2-D fallback).
        camera: intrinsics (needed with depth).
        params: pipeline parameters.
        keep_track_map: also return the per-pixel track ids (memory: 4 T H W bytes).

    Returns:
        Events, relation table, pairs, presence.

    Raises:
        ShapeMismatch: frame counts or sizes disagree.
        InvalidParameter: depth given without camera.
    """
    if rgb.ndim != 4:
        raise ShapeMismatch(f"rgb must be (T, H, W, 3), got {rgb.shape}")
    if depth is not None and depth.shape != rgb.shape[:3]:
        raise ShapeMismatch(f"depth {depth.shape} must be (T, H, W) = {rgb.shape[:3]}")
    if depth is not None and camera is None:
        raise InvalidParameter("camera intrinsics are needed to back-project depth")
    tracker = SegmentTracker(params)
    seen, touches, maps = [], [], []
    for k in range(rgb.shape[0]):
        d = None if depth is None else depth[k]
        labels = segment_frame(rgb[k], d, params)
        tracks = tracker.update(labels, rgb[k])
        if keep_track_map:
            maps.append(tracks[labels].astype(np.int32))
        pts = None if d is None else back_project(_smooth_depth(d), camera)
        counts = touch_counts(labels, pts, params)
        seen.append(tracks[1:])
        frame: dict[tuple[int, int], int] = {}
        for (a, b), c in counts.items():
            key = (int(min(tracks[a], tracks[b])), int(max(tracks[a], tracks[b])))
            frame[key] = frame.get(key, 0) + c
        touches.append(frame)
    result = _assemble(seen, touches, tracker.n_tracks, params, depth is not None)
    return replace(result, track_map=np.stack(maps)) if keep_track_map else result


def _fill_holes(depth: NDArray[np.float32]) -> NDArray[np.float32]:
    """Depth with small holes (0) filled by the farthest neighbour (two passes)."""
    z = depth.astype(np.float32)
    for _ in range(2):
        z = np.where(z > 0, z, cv2.dilate(z, _KERNEL))
    return z


def _smooth_depth(depth: NDArray[np.float32]) -> NDArray[np.float32]:
    """5x5 median of the hole-filled depth."""
    return cv2.medianBlur(_fill_holes(depth), 5)


def _assemble(seen, touches, n_tracks, params, used_depth) -> VisionResult:
    t = len(seen)
    presence = np.zeros((t, n_tracks + 1), bool)
    for k, ids in enumerate(seen):
        presence[k, ids] = True
    presence = _temporal(presence, params.temporal_window)
    presence[:, presence.sum(axis=0) < params.min_track_frames] = False
    all_pairs = sorted({p for fr in touches for p, c in fr.items()
                        if c >= 2 * params.min_touch_pixels})
    counts = np.zeros((t, len(all_pairs)), np.int32)
    index = {p: i for i, p in enumerate(all_pairs)}
    for k, fr in enumerate(touches):
        for p, c in fr.items():
            if p in index:
                counts[k, index[p]] = c
    touch = _temporal(_hysteresis(counts, params.min_touch_pixels), params.temporal_window)
    touch = _refine_edges(touch, counts, params.edge_level)
    pairs = np.array(all_pairs, dtype=np.int32).reshape(-1, 2)
    both = presence[:, pairs[:, 0]] & presence[:, pairs[:, 1]]
    touch &= both
    alive = touch.any(axis=0)
    pairs, touch, both = pairs[alive], touch[:, alive], both[:, alive]
    relations = np.where(both, np.where(touch, 1, 2), 9).astype(np.int8)
    kinds = _event_kinds(presence, touch)
    events = (kinds.sum(axis=1) > 0).astype(np.uint8)
    return VisionResult(events, relations, pairs, presence[:, 1:], kinds, used_depth)


def _hysteresis(counts: NDArray[np.int32], k: int) -> NDArray[np.bool_]:
    """Touching starts at >= 2k close pixel pairs and lasts while there are >= k."""
    on = np.zeros(counts.shape, bool)
    state = np.zeros(counts.shape[1], bool)
    for t in range(counts.shape[0]):
        state = np.where(state, counts[t] >= k, counts[t] >= 2 * k)
        on[t] = state
    return on


def _refine_edges(touch: NDArray[np.bool_], counts: NDArray[np.int32],
                  level: float) -> NDArray[np.bool_]:
    """Move each touch interval's ends to where its close-pair count crosses ``level`` x its median.

    Border pixels come within ``touch_distance`` a few frames before the surfaces meet and stay
    so a few frames after they part (the count ramps over the last millimetres), so the
    hysteresis detects touches early and untouches late. Like a rise time measured at half
    amplitude, the ends are put where the count crosses a fixed share of the interval's median
    count; intervals only shrink, and an interval never vanishes.
    """
    if level <= 0 or touch.size == 0:
        return touch
    out = touch.copy()
    t = touch.shape[0]
    for j in range(touch.shape[1]):
        col = touch[:, j].astype(np.int8)
        edges = np.diff(np.concatenate([[0], col, [0]]))
        for s, e in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
            above = np.flatnonzero(counts[s:e, j] >= level * np.median(counts[s:e, j]))
            if above.size == 0:
                continue
            s2, e2 = s + above[0], s + above[-1] + 1
            out[s:s2, j] = False
            out[e2:min(e, t), j] = False
    return out


def _temporal(x: NDArray[np.bool_], window: int) -> NDArray[np.bool_]:
    if window == 1 or x.size == 0:
        return x
    return median_filter(x.astype(np.uint8), size=(window, 1), mode="nearest").astype(bool)


def _event_kinds(presence: NDArray[np.bool_], touch: NDArray[np.bool_]) -> NDArray[np.int32]:
    kinds = np.zeros((presence.shape[0], 4), np.int32)
    dp = np.diff(presence.astype(np.int8), axis=0)
    dt = np.diff(touch.astype(np.int8), axis=0)
    kinds[1:, 0] = (dt > 0).sum(axis=1)
    kinds[1:, 1] = (dt < 0).sum(axis=1)
    kinds[1:, 2] = (dp > 0).sum(axis=1)
    kinds[1:, 3] = (dp < 0).sum(axis=1)
    return kinds


def process_recording(rec: Recording, params: VisionParams = VisionParams()) -> VisionResult:
    """Run the pipeline on a recording's video (and depth when it has depth).

    Raises:
        NotFound: the recording has no video.
    """
    depth = read_depth(rec) if rec.has_depth else None
    return process_frames(read_rgb(rec), depth, rec.camera, params)


# ----------------------------------------------------------------------------- evaluation


def event_frames(contacts: NDArray[np.integer]) -> NDArray[np.int64]:
    """Frames t >= 1 at which any column of a (T, Q) 0/1 contact table changes."""
    c = np.asarray(contacts).astype(np.int8)
    if c.ndim != 2:
        raise ShapeMismatch(f"contacts must be (T, Q), got {c.shape}")
    return np.flatnonzero(np.any(np.diff(c, axis=0) != 0, axis=1)) + 1


def match_events(detected: NDArray[np.integer], truth: NDArray[np.integer],
                 tolerance: int = 3) -> tuple[int, int, int, int]:
    """Count matches between detected and true event frames within +-tolerance frames.

    Returns:
        (detected events near a true one, number detected, true events near a detected one,
        number true): precision = first / second, recall = third / fourth.
    """
    det = np.asarray(detected, np.int64)
    tru = np.asarray(truth, np.int64)
    if det.size == 0 or tru.size == 0:
        return 0, int(det.size), 0, int(tru.size)
    dist = np.abs(det[:, None] - tru[None, :])
    near = dist <= tolerance
    return int(near.any(axis=1).sum()), int(det.size), int(near.any(axis=0).sum()), int(tru.size)

"""The vision pipeline over a clip: segment, track, touch per frame, then relations and events."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidParameter, ShapeMismatch
from core.io import CameraIntrinsics, Recording, read_depth, read_rgb
from core.semantic.vision.params import VisionParams, VisionResult
from core.semantic.vision.relations import Observations, assemble
from core.semantic.vision.segmentation import segment_smoothed, smooth_depth
from core.semantic.vision.touching import back_project, touch_counts
from core.semantic.vision.tracking import SegmentTracker

__all__ = ["process_frames", "process_recording"]


def process_frames(rgb: NDArray[np.uint8], depth: NDArray[np.float32] | None,
                   camera: CameraIntrinsics | None,
                   params: VisionParams = VisionParams(),
                   keep_track_map: bool = False) -> VisionResult:
    """Run the pipeline over a clip.

    Args:
        rgb: (T, H, W, 3) uint8 RGB frames.
        depth: (T, H, W) float32 [m] (0 = no measurement) or None (2-D fallback).
        camera: intrinsics (needed with depth).
        params: pipeline parameters.
        keep_track_map: also return the per-pixel object ids (memory: 4 T H W bytes).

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
    tracker = SegmentTracker(params.tracking)
    seen, touches, maps, places = [], [], [], []
    for k in range(rgb.shape[0]):
        z = None if depth is None else smooth_depth(depth[k])
        thin = None if depth is None or not params.segmentation.thin_edges else \
            smooth_depth(depth[k], "near")
        labels = segment_smoothed(rgb[k], z, params.segmentation, camera, thin)
        tracks = tracker.update(labels, rgb[k], z)
        if keep_track_map:
            maps.append(tracks[labels].astype(np.int32))
        seen.append(np.unique(tracks[1:]))
        places.append(tracker.positions(seen[-1]))
        touches.append(_track_touches(labels, tracks, _points(depth, z, k, camera, params),
                                      params))
    obs = Observations(seen, touches, tracker.n_tracks, tracker.colours(),
                       _position_table(seen, places, tracker.n_tracks), tracker.merges,
                       params.segmentation.lightness_weight, depth is not None)
    result, roots = assemble(obs, params.events, params.touching.min_touch_pixels)
    if not keep_track_map:
        return result
    return replace(result, track_map=roots[np.stack(maps)].astype(np.int32))


def _position_table(seen: list[NDArray[np.int64]], places: list[NDArray[np.float64]],
                    n_tracks: int) -> NDArray[np.float64]:
    """(T, n_tracks + 1, 2) [px] each track's centroid per frame, NaN where unseen."""
    table = np.full((len(seen), n_tracks + 1, 2), np.nan)
    for k, (ids, xy) in enumerate(zip(seen, places, strict=True)):
        table[k, ids] = xy
    return table


def _points(depth: NDArray[np.float32] | None, z: NDArray[np.float32] | None, k: int,
            camera: CameraIntrinsics | None,
            params: VisionParams) -> NDArray[np.float32] | None:
    """Back-projected points of frame k for the touching test (``touching.depth``).

    By default the segmentation's smoothed depth, without the pixels the sensor did not
    measure (a hole at the border of an object takes its depth from one side of the edge).
    """
    if depth is None or z is None or camera is None:
        return None
    if params.touching.depth == "raw":
        z = depth[k]
    if params.touching.skip_holes:
        z = np.where(depth[k] > 0, z, np.float32(0.0))
    return back_project(z, camera)


def _track_touches(labels: NDArray[np.int32], tracks: NDArray[np.int64],
                   points: NDArray[np.float32] | None,
                   params: VisionParams) -> dict[tuple[int, int], int]:
    """Close-pair counts between tracks (a < b); pieces of one track do not touch themselves."""
    frame: dict[tuple[int, int], int] = {}
    for (a, b), c in touch_counts(labels, points, params.touching).items():
        ta, tb = int(tracks[a]), int(tracks[b])
        if ta != tb:
            key = (min(ta, tb), max(ta, tb))
            frame[key] = frame.get(key, 0) + c
    return frame


def process_recording(rec: Recording, params: VisionParams = VisionParams()) -> VisionResult:
    """Run the pipeline on a recording's video (and depth when it has depth).

    Raises:
        NotFound: the recording has no video.
    """
    depth = read_depth(rec) if rec.has_depth else None
    return process_frames(read_rgb(rec), depth, rec.camera, params)

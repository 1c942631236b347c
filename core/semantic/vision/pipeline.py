"""The vision pipeline over a clip: segment, track, touch per frame, then relations and events."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidParameter, ShapeMismatch
from core.io import CameraIntrinsics, Recording, read_depth, read_rgb
from core.semantic.vision.params import VisionParams, VisionResult
from core.semantic.vision.relations import assemble
from core.semantic.vision.segmentation import segment_frame, smooth_depth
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
        pts = None if d is None or camera is None else back_project(smooth_depth(d), camera)
        counts = touch_counts(labels, pts, params)
        seen.append(tracks[1:])
        frame: dict[tuple[int, int], int] = {}
        for (a, b), c in counts.items():
            key = (int(min(tracks[a], tracks[b])), int(max(tracks[a], tracks[b])))
            frame[key] = frame.get(key, 0) + c
        touches.append(frame)
    result = assemble(seen, touches, tracker.n_tracks, params, depth is not None)
    return replace(result, track_map=np.stack(maps)) if keep_track_map else result


def process_recording(rec: Recording, params: VisionParams = VisionParams()) -> VisionResult:
    """Run the pipeline on a recording's video (and depth when it has depth).

    Raises:
        NotFound: the recording has no video.
    """
    depth = read_depth(rec) if rec.has_depth else None
    return process_frames(read_rgb(rec), depth, rec.camera, params)


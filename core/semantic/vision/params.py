"""Parameters of the vision pipeline and the result of one clip (steps: the package docstring)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidParameter

__all__ = ["VisionParams", "VisionResult"]


@dataclass(frozen=True)
class VisionParams:
    """Parameters of the pipeline (package docstring); lengths in metres, sizes in pixels.

    The defaults, and how they were chosen: ``docs/experiments/vision.md``.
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


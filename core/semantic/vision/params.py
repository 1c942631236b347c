"""Parameters of the vision pipeline, one group per stage, and the result of one clip.

The stages are the package docstring's; every field has its bounds next to it
(:func:`core.config.param`). How the defaults were chosen, on which clips, and what each stage
contributes: ``docs/experiments/vision.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from core.config import check_config, nested, param
from core.errors import InvalidParameter

__all__ = ["SegmentationParams", "TrackingParams", "TouchingParams", "EventParams",
           "VisionParams", "VisionResult"]

_ONOFF = (False, True)


@dataclass(frozen=True)
class SegmentationParams:
    """Step 1: regions of uniform colour, continuous depth and (optionally) smooth surface."""

    colour_edge: float = param(12.0, gt=0.0, le=255.0,
                               doc="colour gradient that makes an edge [Lab units]")
    lightness_weight: float = param(0.25, ge=0.0, le=1.0,
                                    doc="weight of the lightness gradient against chroma")
    depth_edge_abs: float = param(0.012, gt=0.0, le=1.0, doc="depth jump of an edge [m]")
    depth_edge_rel: float = param(0.015, ge=0.0, le=1.0,
                                  doc="depth jump of an edge per metre of depth [1]")
    normal_edge_deg: float = param(0.0, ge=0.0, lt=180.0,
                                   doc="surface normals this far apart make an edge [deg], 0 off")
    thin_edges: bool = param(True, choices=_ONOFF,
                             doc="depth edges also from the depth filled from the near side")
    min_area: int = param(20, ge=1, le=100_000, doc="smallest segment [px]")
    fill_iterations: int = param(3, ge=0, le=20, doc="passes giving edge pixels to a segment")

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class TrackingParams:
    """Step 2: identities from frame to frame (overlap, motion prediction, re-identification)."""

    overlap: float = param(0.3, gt=0.0, le=1.0,
                           doc="overlap with a track's predicted region, of the smaller one")
    colour_tolerance: float = param(40.0, gt=0.0, le=300.0,
                                    doc="largest Lab distance of a segment to its track")
    overlap_depth: float = param(0.05, gt=0.0, le=10.0,
                                 doc="largest mean depth change on the overlap [m]")
    predict: bool = param(True, choices=_ONOFF,
                          doc="shift each track's region by its velocity before the overlap")
    split: bool = param(True, choices=_ONOFF,
                        doc="pieces that lie inside one track's region all keep its id")
    split_cover: float = param(0.5, gt=0.0, le=1.0,
                               doc="share of a piece inside the track's region for a split")
    velocity_smoothing: float = param(0.5, ge=0.0, lt=1.0,
                                      doc="weight of the previous velocity in its update")
    reid_frames: int = param(15, ge=0, le=300,
                             doc="frames a lost track can be found again [frames], 0 off")
    reid_gate: float = param(3.0, gt=0.0, le=50.0,
                             doc="farthest re-identification from the predicted place [widths]")
    reid_area_ratio: float = param(2.5, ge=1.0, le=100.0,
                                   doc="largest area ratio of a re-identified segment")
    reid_depth: float = param(0.15, gt=0.0, le=10.0,
                              doc="largest depth change of a re-identified segment [m]")

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class TouchingParams:
    """Step 3: touching in 3-D (or, without depth, 2-D adjacency)."""

    touch_distance: float = param(0.008, gt=0.0, le=0.2,
                                  doc="border points closer than this touch [m]")
    keep_distance: float = param(0.025, gt=0.0, le=0.2,
                                 doc="border points closer than this keep a touch going [m], "
                                     ">= touch_distance")
    min_touch_pixels: int = param(3, ge=1, le=10_000,
                                  doc="close border pairs to keep touching (twice to start)")
    border_reach: int = param(2, ge=1, le=10, doc="farthest border pixel pairs [px]")
    depth: str = param("smoothed", choices=("smoothed", "raw"),
                       doc="depth of the test: the segmentation's smoothed depth, or as measured")
    skip_holes: bool = param(True, choices=_ONOFF,
                             doc="pixels the sensor did not measure are no evidence of touching")

    def __post_init__(self) -> None:
        check_config(self)
        if self.keep_distance < self.touch_distance:
            raise InvalidParameter(f"keep_distance {self.keep_distance} m must be at least "
                                   f"touch_distance {self.touch_distance} m")


@dataclass(frozen=True)
class EventParams:
    """Steps 4-5: de-noising in time, objects from tracks, relations and events."""

    hold: int = param(3, ge=1, le=300,
                      doc="a presence or relation changes only after holding this long [frames]")
    keep_evidence: int = param(2, ge=1, le=300,
                               doc="frames with close pairs among a touch's first keep_window "
                                   "for the keep distance to hold it [frames], 1: at once")
    keep_window: int = param(5, ge=1, le=300,
                             doc="first frames of a touch searched for its close pairs [frames]")
    fill_gap: int = param(15, ge=0, le=300,
                          doc="a track unseen this long or shorter is still there [frames]")
    min_track_frames: int = param(30, ge=1, le=100_000, doc="shortest track kept [frames]")
    edge_level: float = param(0.85, ge=0.0, le=1.0,
                              doc="touch ends where the close-pair count crosses this share of "
                                  "its median, 0 off")
    edge_shift: int = param(4, ge=0, le=300,
                            doc="farthest an end of a touch moves in the refinement [frames]")
    group: bool = param(True, choices=_ONOFF,
                        doc="tracks that always touch and share a colour are one object")
    group_touch: float = param(0.9, gt=0.0, le=1.0,
                               doc="share of common frames two tracks of one object touch")
    group_colour: float = param(20.0, ge=0.0, le=300.0,
                                doc="largest Lab distance of two look-alike tracks of one object")
    motion_speed: float = param(2.0, gt=0.0, le=1000.0,
                                doc="a track faster than this moves [px/frame]")
    motion_frames: int = param(10, ge=1, le=100_000,
                               doc="fewest frames of motion to tell that two tracks move together")
    motion_agreement: float = param(0.5, ge=0.0, le=2.0,
                                    doc="median velocity difference of tracks moving together, "
                                        "of the faster one's speed")

    def __post_init__(self) -> None:
        check_config(self)
        if self.keep_evidence > self.keep_window:
            raise InvalidParameter(f"keep_evidence {self.keep_evidence} frames must fit in "
                                   f"keep_window {self.keep_window} frames")


@dataclass(frozen=True)
class VisionParams:
    """Parameters of the pipeline, one group per stage; lengths in metres, sizes in pixels."""

    segmentation: SegmentationParams = nested(SegmentationParams)
    tracking: TrackingParams = nested(TrackingParams)
    touching: TouchingParams = nested(TouchingParams)
    events: EventParams = nested(EventParams)

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class VisionResult:
    """Events and relations of a clip.

    Attributes:
        events: E(t) (T,) uint8 0/1.
        relations: (T, P) int8 SEC codes 1 touching / 2 not touching / 9 absent.
        pairs: (P, 2) int32 object ids of the relation rows.
        presence: (T, N) bool, object n + 1 seen in frame t (after de-noising); an object is
            named by its first track, so columns of tracks joined to another are all False.
        kinds: (T, 4) int32 counts of touch, untouch, appear, disappear at each frame.
        used_depth: whether 3-D touching was used (False: 2-D fallback).
        track_map: (T, H, W) int32 object id of every pixel (0 = none), when asked for.
    """

    events: NDArray[np.uint8]
    relations: NDArray[np.int8]
    pairs: NDArray[np.int32]
    presence: NDArray[np.bool_]
    kinds: NDArray[np.int32]
    used_depth: bool
    track_map: NDArray[np.int32] | None = None

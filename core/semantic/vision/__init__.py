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

Modules: :mod:`~core.semantic.vision.params` (parameters and result),
:mod:`~core.semantic.vision.segmentation` (step 1), :mod:`~core.semantic.vision.tracking`
(step 2), :mod:`~core.semantic.vision.touching` (step 3), :mod:`~core.semantic.vision.relations`
(steps 4-5), :mod:`~core.semantic.vision.pipeline` (the clip driver),
:mod:`~core.semantic.vision.evaluation` (matching events with ground truth). How the defaults
were chosen, and what they score: ``docs/experiments/vision.md``.
"""

from core.semantic.vision.evaluation import event_frames, match_events
from core.semantic.vision.params import VisionParams, VisionResult
from core.semantic.vision.pipeline import process_frames, process_recording
from core.semantic.vision.segmentation import segment_frame
from core.semantic.vision.touching import back_project, touch_counts, touching_pairs
from core.semantic.vision.tracking import SegmentTracker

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

"""Model-free RGB-D vision: segments, their tracks, objects, touching relations, semantic events.

The pipeline of thesis 2.1.1 and 4.1 (after Aksoy et al.), built from OpenCV and numpy:

1. Segmentation (:func:`segment_frame`): regions of uniform colour, continuous depth and,
   optionally, smooth surface (colour edges, depth discontinuities, normal creases); edge pixels
   join a neighbouring segment on their own surface.
2. Tracking (:class:`SegmentTracker`): a segment inherits the track whose region, moved by the
   track's velocity, it overlaps; the pieces of one track's region keep its id; a segment left
   over is re-identified with a track lost for a few frames (near its predicted place, similar
   colour, size and depth); otherwise it starts a new track.
3. Touching (:func:`touching_pairs`): two segments touch when at least ``min_touch_pixels``
   pairs of neighbouring border pixels (up to ``border_reach`` pixels apart in the image) are
   closer than ``touch_distance`` in 3-D, after back-projecting the depth with the camera
   intrinsics. A 2-D adjacency test alone would call a hand hovering above an object a touch.
   **2-D fallback** for RGB-only video: without depth, segments touch when they share at least
   ``min_touch_pixels`` 4-neighbour border pixels (this over-reports touches of overlapping
   objects, e.g. a hand in front of a bowl).
4. De-noising in time and objects (:mod:`~core.semantic.vision.relations`): short gaps in a
   track filled; the hold rule (:mod:`~core.semantic.vision.hold`: a presence or relation
   changes only after the new state has held for ``hold`` frames) on presence and touching;
   tracks that always touch and look alike joined into one object.
5. Events (2.1.1): E(t) = 1 when, between frames t-1 and t, an object appears or disappears or
   a pair starts or stops touching; E(0) = 0, with the relation table in SEC codes.

Modules: :mod:`~core.semantic.vision.params` (parameters per stage and the result),
:mod:`~core.semantic.vision.segmentation` (step 1), :mod:`~core.semantic.vision.tracking`
(step 2), :mod:`~core.semantic.vision.touching` (step 3), :mod:`~core.semantic.vision.hold`
(the hold rule), :mod:`~core.semantic.vision.relations` (steps 4-5),
:mod:`~core.semantic.vision.pipeline` (the clip driver), :mod:`~core.semantic.vision.evaluation`
(the true events of a simulated clip, filtered by the same rules, and matching). How the
defaults were chosen, and what each stage contributes: ``docs/experiments/vision.md``.
"""

from core.semantic.vision.evaluation import (
    event_frames,
    f1_score,
    ground_truth_events,
    ground_truth_tables,
    match_events,
)
from core.semantic.vision.hold import fill_gaps, hold_filter
from core.semantic.vision.params import (
    EventParams,
    SegmentationParams,
    TouchingParams,
    TrackingParams,
    VisionParams,
    VisionResult,
)
from core.semantic.vision.pipeline import process_frames, process_recording
from core.semantic.vision.segmentation import segment_frame, surface_normals
from core.semantic.vision.touching import back_project, touch_counts, touching_pairs
from core.semantic.vision.tracking import SegmentTracker

__all__ = [
    "VisionParams",
    "SegmentationParams",
    "TrackingParams",
    "TouchingParams",
    "EventParams",
    "VisionResult",
    "SegmentTracker",
    "segment_frame",
    "surface_normals",
    "back_project",
    "touching_pairs",
    "touch_counts",
    "hold_filter",
    "fill_gaps",
    "process_frames",
    "process_recording",
    "event_frames",
    "ground_truth_events",
    "ground_truth_tables",
    "match_events",
    "f1_score",
]

"""Detected events against ground truth: the true events of a clip, matches in a tolerance.

The true semantic events of a clip (thesis 2.1.1: a pair starts or stops touching, an object
enters or leaves the scene) come from the simulator's ground truth: the contacts of every pair
of contact groups, and each group's visibility (at least ``min_area`` pixels of it in the
image). Both are filtered by the rules the vision applies to its own observations
(:func:`ground_truth_tables`): visibility gaps of at most ``fill_gap`` frames are filled, then
every series obeys the hold rule (:mod:`~core.semantic.vision.hold`), so that the ground
truth's own chatter (a contact that flickers for a frame) is not an event either.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from core.errors import ShapeMismatch
from core.semantic.vision.hold import fill_gaps, hold_filter
from core.semantic.vision.params import VisionParams

__all__ = ["event_frames", "match_events", "ground_truth_tables", "ground_truth_events",
           "f1_score"]


def event_frames(contacts: NDArray[np.integer]) -> NDArray[np.int64]:
    """Frames t >= 1 at which any column of a (T, Q) 0/1 contact table changes."""
    c = np.asarray(contacts).astype(np.int8)
    if c.ndim != 2:
        raise ShapeMismatch(f"contacts must be (T, Q), got {c.shape}")
    return np.flatnonzero(np.any(np.diff(c, axis=0) != 0, axis=1)) + 1


def ground_truth_tables(contacts: NDArray[np.integer], visible: NDArray[np.integer] | None,
                        params: VisionParams = VisionParams()
                        ) -> tuple[NDArray[np.bool_], NDArray[np.bool_] | None]:
    """The ground truth filtered by the vision's rules (module docstring).

    Args:
        contacts: (T, Q) 0/1 contacts of the group pairs.
        visible: (T, G) pixels of each group in the image, or None (contacts only).
        params: the vision's parameters (``segmentation.min_area``, ``events.fill_gap``,
            ``events.hold``).

    Returns:
        (contacts (T, Q), visibility (T, G) or None), both boolean.

    Raises:
        ShapeMismatch: the tables are not 2-D or their frame counts differ.
    """
    c = np.asarray(contacts)
    if c.ndim != 2 or (visible is not None and (np.ndim(visible) != 2
                                                or np.shape(visible)[0] != c.shape[0])):
        raise ShapeMismatch(f"contacts (T, Q) and visible (T, G) must be 2-D with one T, got "
                            f"{c.shape} and {None if visible is None else np.shape(visible)}")
    hold = params.events.hold
    con = hold_filter(c.astype(bool), hold)
    if visible is None:
        return con, None
    vis = np.asarray(visible) >= params.segmentation.min_area
    return con, hold_filter(fill_gaps(vis, params.events.fill_gap), hold)


def ground_truth_events(contacts: NDArray[np.integer], visible: NDArray[np.integer] | None,
                        params: VisionParams = VisionParams()) -> NDArray[np.int64]:
    """Frames of the true semantic events: filtered contact or visibility changes.

    Args:
        contacts: (T, Q) 0/1 contacts of the group pairs.
        visible: (T, G) pixels of each group in the image, or None for contact events only.
        params: the vision's parameters (see :func:`ground_truth_tables`).
    """
    con, vis = ground_truth_tables(contacts, visible, params)
    table = con if vis is None else np.concatenate([con, vis], axis=1)
    return event_frames(table.astype(np.int8))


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


def f1_score(precision: float, recall: float) -> float:
    """The harmonic mean 2 P R / (P + R) of precision and recall (0 when both are 0)."""
    return 0.0 if precision + recall == 0 else 2.0 * precision * recall / (precision + recall)

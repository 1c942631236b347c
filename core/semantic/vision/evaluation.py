"""Detected events against ground truth: event frames of a contact table, matches in a tolerance."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from core.errors import ShapeMismatch

__all__ = ["event_frames", "match_events"]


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

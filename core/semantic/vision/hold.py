"""The hold rule: a state changes only after the new state has held for ``hold`` frames.

Applied offline to 0/1 time series (a track's presence, a pair's touching): every run of equal
values shorter than ``hold`` frames is merged into its neighbours, the shortest first (the
earliest among equals), until none is left or the series is one run. A change is therefore
kept where it happened, not delayed by the ``hold`` frames a causal debounce would add.

The vision's relations (:mod:`core.semantic.vision.relations`) and the ground truth it is
scored against (:func:`core.semantic.vision.evaluation.ground_truth_events`) are filtered by
this one rule, so that neither side's chatter counts as an event.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidParameter, ShapeMismatch

__all__ = ["hold_filter", "fill_gaps", "runs"]


def runs(x: NDArray[np.bool_]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Starts and stops (half-open) of the runs of equal values of a 1-D series."""
    edges = np.flatnonzero(x[1:] != x[:-1]) + 1
    return np.concatenate([[0], edges]), np.concatenate([edges, [x.shape[0]]])


def _hold_column(x: NDArray[np.bool_], hold: int) -> NDArray[np.bool_]:
    out = x.copy()
    while True:
        start, stop = runs(out)
        length = stop - start
        if length.size <= 1 or length.min() >= hold:
            return out
        k = int(np.argmin(length))
        out[start[k]:stop[k]] = ~out[start[k]]


def hold_filter(x: NDArray[np.bool_], hold: int) -> NDArray[np.bool_]:
    """The hold rule (module docstring) on each column of a (T, K) 0/1 table.

    Args:
        x: (T, K) or (T,) booleans.
        hold: shortest run kept [frames], >= 1 (1 changes nothing).

    Raises:
        InvalidParameter: hold < 1.
        ShapeMismatch: x is not 1-D or 2-D.
    """
    if hold < 1:
        raise InvalidParameter(f"hold must be >= 1 frame, got {hold}")
    a = np.asarray(x, dtype=bool)
    if a.ndim not in (1, 2):
        raise ShapeMismatch(f"x must be (T,) or (T, K), got {a.shape}")
    if hold == 1 or a.shape[0] == 0:
        return a.copy()
    if a.ndim == 1:
        return _hold_column(a, hold)
    return np.stack([_hold_column(a[:, j], hold) for j in range(a.shape[1])], axis=1) \
        if a.shape[1] else a.copy()


def fill_gaps(x: NDArray[np.bool_], longest: int) -> NDArray[np.bool_]:
    """Set the False runs of at most ``longest`` frames between two True runs to True.

    A track unseen for a few frames (occluded, or its segment lost for a moment) is still
    there; gaps at the start or end of the series are left alone.

    Args:
        x: (T, K) booleans.
        longest: longest gap filled [frames], 0 fills nothing.
    """
    a = np.asarray(x, dtype=bool).copy()
    if longest <= 0 or a.shape[0] == 0:
        return a
    for j in range(a.shape[1]):
        col = a[:, j]
        start, stop = runs(col)
        for s, e in zip(start, stop, strict=True):
            if not col[s] and s > 0 and e < col.shape[0] and e - s <= longest:
                col[s:e] = True
    return a

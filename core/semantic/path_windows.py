"""Scoring the windows of an event stream under an arc-length PSM (2.2.1.2, Eq. (9), (15)).

A window [s, e) of length L is phased by the normalised arc length of the hand path over the
window itself, as :func:`core.semantic.psm.log_likelihood` phases a segment of its own: sample
s + j has phi_j = c_j / c_{L-1}, c_j the running sum of the chord lengths |x_{k+1} - x_k| from
the window's first sample (the same sums in the same order as
:func:`core.semantic.events.arc_length_phase`, so the same bins to the bit), the last sample in
the last bin, Eq. (7)-(8); O_i = 1 when an event of the window lies in bin i, Eq. (9).

Unlike the uniform bins of :mod:`core.semantic.subsequence`, these bins depend on where the
window starts, so every sample of every window is binned: the work is the sum of the window
lengths (:func:`path_window_cells`), O(L) per window against O(N_s). The windows go in blocks
of at most :data:`BLOCK_CELLS` samples, so memory is bounded whatever T. A window over which
the hand never moves has no arc-length phase (its arc length is 0) and is left out.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidData, InvalidParameter, ShapeMismatch
from core.semantic.events import check_events, min_sequence_length
from core.semantic.psm import PSM
from core.semantic.subsequence import SubsequenceScores

__all__ = ["BLOCK_CELLS", "path_window_cells", "score_path_windows", "top_path_windows"]

BLOCK_CELLS = 1 << 20
"""Most window samples (windows x L) one block bins at once (a few arrays of 8 bytes each)."""


def path_window_cells(n_samples: int, min_length: int, max_length: int) -> int:
    """The samples binned to score every window: sum over L of (T - L + 1) L."""
    lengths = np.arange(min_length, min(max_length, n_samples) + 1, dtype=np.int64)
    return int(((n_samples - lengths + 1) * lengths).sum())


def _check(psm: PSM, events: ArrayLike, path: ArrayLike, min_length: int, max_length: int
           ) -> tuple[NDArray[np.uint8], NDArray[np.float64]]:
    e = check_events(events)
    y = np.asarray(path, dtype=np.float64)
    if y.ndim != 2 or y.shape[0] != e.shape[0]:
        raise ShapeMismatch(f"the hand path must have shape ({e.shape[0]}, D), got {y.shape}")
    if not np.all(np.isfinite(y)):
        raise InvalidData("the hand path must be finite")
    low = min_sequence_length(psm.n_states)
    if min_length < low:
        raise InvalidParameter(f"min_length={min_length} is below max(2, N_s) = {low}")
    if max_length < min_length:
        raise InvalidParameter(f"max_length={max_length} is below min_length={min_length}")
    if e.shape[0] < min_length:
        raise InvalidData(f"the sequence has {e.shape[0]} samples, fewer than min_length")
    return e, np.linalg.norm(np.diff(y, axis=0), axis=1)


def _blocks(psm: PSM, e: NDArray[np.uint8], chords: NDArray[np.float64], min_length: int,
            max_length: int) -> Iterator[SubsequenceScores]:
    """The windows by length, then start, in blocks of at most :data:`BLOCK_CELLS` samples."""
    n, t = psm.n_states, e.shape[0]
    weight = np.log(psm.p_event) - np.log1p(-psm.p_event)
    base = float(np.log1p(-psm.p_event).sum())
    for length in range(min_length, min(max_length, t) + 1):
        per_block = max(1, BLOCK_CELLS // length)
        runs = sliding_window_view(chords, length - 1)
        ev = sliding_window_view(e, length)
        for first in range(0, t - length + 1, per_block):
            c = np.cumsum(runs[first:first + per_block], axis=1)
            moved = c[:, -1] > 0.0
            phi = c[moved] / c[moved, -1:]
            bins = np.zeros((phi.shape[0], length), dtype=np.int64)
            bins[:, 1:] = np.minimum(np.floor(phi * n).astype(np.int64), n - 1)
            bins[:, -1] = n - 1
            rows, cols = np.nonzero(ev[first:first + per_block][moved])
            obs = np.zeros((phi.shape[0], n), dtype=bool)
            obs[rows, bins[rows, cols]] = True
            starts = first + np.flatnonzero(moved).astype(np.int64)
            yield SubsequenceScores(starts, starts + length,
                                    np.where(obs, weight, 0.0).sum(axis=1) + base)


def score_path_windows(psm: PSM, events: ArrayLike, path: ArrayLike, min_length: int,
                       max_length: int) -> SubsequenceScores:
    """L* of every window [s, e), min_length <= e - s <= max_length, phased by its own path.

    Args:
        psm: the action's model (its counts; binned by arc length whatever its ``phase``).
        events: (T,) event sequence in {0, 1}.
        path: (T, D) hand path [m] at the events' samples.
        min_length: shortest window [samples], >= max(2, N_s).
        max_length: longest window [samples]; lengths beyond T have no windows.

    Returns:
        The windows over which the hand moves, by length, then start.

    Raises:
        InvalidParameter: bad lengths; InvalidData / ShapeMismatch: bad events or path.
    """
    e, chords = _check(psm, events, path, min_length, max_length)
    parts = list(_blocks(psm, e, chords, min_length, max_length))
    return SubsequenceScores(*(np.concatenate([getattr(p, f) for p in parts])
                               for f in ("starts", "ends", "scores")))


def top_path_windows(psm: PSM, events: ArrayLike, path: ArrayLike, min_length: int,
                     max_length: int, k: int) -> SubsequenceScores:
    """The k best windows of :func:`score_path_windows`, in memory bounded independently of T.

    Ties go to the earlier start, then the earlier end (:meth:`SubsequenceScores.top`).

    Raises:
        InvalidParameter: bad lengths or k; InvalidData / ShapeMismatch: bad events or path.
    """
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
        raise InvalidParameter(f"k must be an integer >= 1, got {k!r}")
    e, chords = _check(psm, events, path, min_length, max_length)
    kept = SubsequenceScores(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    for part in _blocks(psm, e, chords, min_length, max_length):
        both = SubsequenceScores(*(np.concatenate([getattr(kept, f), getattr(part, f)])
                                   for f in ("starts", "ends", "scores")))
        kept = both.take(both.order()[:k])
    return kept

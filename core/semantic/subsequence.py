"""Scoring every subsequence of a long event sequence under a PSM (4.1.4, Fig. 18-19).

A window is a half-open sample range [start, end) of length L = end - start, phased uniformly,
Eq. (3): its sample start + k lies in bin floor(k N_s / (L - 1)), the last sample in the last
bin, exactly as :func:`core.semantic.events.observations` bins a sequence of its own. So bin i
covers the offsets [b_i, b_{i+1}) with b_i = ceil(i (L - 1) / N_s) for i < N_s and b_{N_s} = L,
and O_i = 1 when the prefix sum of events rises over that range. Windows of one length share
their bin offsets, so each length costs one gather over all its starts.

Windows shorter than max(2, N_s) samples are rejected (``min_length`` below that raises): with
fewer samples than bins some bin would hold no sample, and its O_i would mean nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidData, InvalidParameter
from core.semantic.events import check_events, min_sequence_length
from core.semantic.psm import PSM, log_likelihood

__all__ = [
    "SubsequenceScores",
    "score_subsequences",
    "score_subsequences_naive",
    "window_bin_bounds",
]


@dataclass(frozen=True)
class SubsequenceScores:
    """Windows [start, end) of an event sequence with their PSM log-likelihoods, Eq. (15).

    Attributes:
        starts: (W,) first sample of each window.
        ends: (W,) one past the last sample (half-open, as recording labels are).
        scores: (W,) L* of the window [nats].
    """

    starts: NDArray[np.int64]
    ends: NDArray[np.int64]
    scores: NDArray[np.float64]

    def __len__(self) -> int:
        """W, the number of windows."""
        return int(self.starts.shape[0])

    def top(self, k: int) -> SubsequenceScores:
        """The k best windows, best first; ties go to the earlier start, then the earlier end.

        Raises:
            InvalidParameter: if k < 1.
        """
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
            raise InvalidParameter(f"k must be an integer >= 1, got {k!r}")
        order = np.lexsort((self.ends, self.starts, -self.scores))[:k]
        return SubsequenceScores(self.starts[order], self.ends[order], self.scores[order])

    def as_tuples(self) -> list[tuple[int, int, float]]:
        """The windows as (start, end, score) tuples, in stored order."""
        return [
            (int(s), int(e), float(v))
            for s, e, v in zip(self.starts, self.ends, self.scores, strict=True)
        ]


def window_bin_bounds(length: int, n_states: int) -> NDArray[np.int64]:
    """Bin edges b_0 .. b_{N_s} (sample offsets) of a uniformly phased window, Eq. (7)-(8).

    Bin i holds offsets b_i <= k < b_{i+1}.

    Args:
        length: L >= max(2, N_s).
        n_states: N_s.

    Returns:
        (N_s + 1,) increasing offsets, b_0 = 0 and b_{N_s} = L.
    """
    if length < min_sequence_length(n_states):
        raise InvalidParameter(
            f"window length {length} is below max(2, N_s) = {min_sequence_length(n_states)}"
        )
    i = np.arange(n_states + 1, dtype=np.int64)
    b = -((-i * (length - 1)) // n_states)  # ceil(i (L - 1) / N_s)
    b[-1] = length
    return b


def _check_lengths(n_samples: int, n_states: int, min_length: int, max_length: int) -> None:
    low = min_sequence_length(n_states)
    if min_length < low:
        raise InvalidParameter(
            f"min_length={min_length} is below max(2, N_s) = {low}: windows with fewer samples "
            "than bins are rejected"
        )
    if max_length < min_length:
        raise InvalidParameter(f"max_length={max_length} is below min_length={min_length}")
    if n_samples < min_length:
        raise InvalidData(f"the sequence has {n_samples} samples, fewer than min_length")


def score_subsequences(
    psm: PSM, events: ArrayLike, min_length: int, max_length: int
) -> SubsequenceScores:
    """L* of every window [s, e) with min_length <= e - s <= max_length, Eq. (9), (15).

    Args:
        psm: the action's model.
        events: (T,) event sequence in {0, 1}.
        min_length: shortest window [samples], >= max(2, N_s).
        max_length: longest window [samples]; lengths beyond T have no windows.

    Returns:
        All windows, ordered by length, then start.

    Raises:
        InvalidParameter: on bad lengths; InvalidData: on bad events or T < min_length.
    """
    e = check_events(events)
    n = psm.n_states
    _check_lengths(e.shape[0], n, min_length, max_length)
    prefix = np.concatenate([[0], np.cumsum(e, dtype=np.int64)])
    weight = np.log(psm.p_event) - np.log1p(-psm.p_event)
    base = float(np.log1p(-psm.p_event).sum())
    starts, ends, scores = [], [], []
    for length in range(min_length, min(max_length, e.shape[0]) + 1):
        s = np.arange(e.shape[0] - length + 1, dtype=np.int64)
        cum = prefix[s[:, None] + window_bin_bounds(length, n)[None, :]]
        obs = np.diff(cum, axis=1) > 0
        starts.append(s)
        ends.append(s + length)
        scores.append(obs @ weight + base)
    return SubsequenceScores(np.concatenate(starts), np.concatenate(ends), np.concatenate(scores))


def score_subsequences_naive(
    psm: PSM, events: ArrayLike, min_length: int, max_length: int
) -> SubsequenceScores:
    """The slow reference for :func:`score_subsequences`: slice each window, call Eq. (15)."""
    e = check_events(events)
    _check_lengths(e.shape[0], psm.n_states, min_length, max_length)
    rows = [
        (s, s + length, log_likelihood(psm, e[s : s + length]))
        for length in range(min_length, min(max_length, e.shape[0]) + 1)
        for s in range(e.shape[0] - length + 1)
    ]
    starts, ends, scores = zip(*rows, strict=True)
    return SubsequenceScores(
        np.array(starts, dtype=np.int64), np.array(ends, dtype=np.int64), np.array(scores)
    )

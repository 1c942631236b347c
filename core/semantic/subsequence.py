"""Scoring every subsequence of a long event sequence under a PSM (4.1.4, Fig. 18-19).

A window is a half-open sample range [start, end) of length L = end - start, phased uniformly,
Eq. (3): its sample start + k lies in bin floor(k N_s / (L - 1)), the last sample in the last
bin, exactly as :func:`core.semantic.events.observations` bins a sequence of its own. So bin i
covers the offsets [b_i, b_{i+1}) with b_i = ceil(i (L - 1) / N_s) for i < N_s and b_{N_s} = L,
and O_i = 1 when the prefix sum of events rises over that range.

Speed. L* = sum_i O_i (log p_i - log(1 - p_i)) + sum_i log(1 - p_i) (Eq. (15)) depends on the
window only through its observation vector O, written as the bit code c = sum_i O_i 2^i. Bin i
of a length-L window is the width-d_i run of samples from start + b_i, and "an event in a
width-d run from t" is one boolean table per width (only a few widths occur), so for one length
and one bin the O_i of *all* starts is one contiguous row of that table (a strided view, no
per-window gather). The codes of every window come from one gather of such rows (N_s per
length); L* is then read from a
table of the scores of the codes, computed once by the formula above. Equal codes get equal
scores bit for bit, and so do codes whose scores agree to round-off (:data:`TIE`: the same
weights summed in another order), so the PSM's tied runs (Fig. 19) are exact ties and
:attr:`SubsequenceScores.rank` (the dense rank of the score) orders the windows by one small
integer key. (Summing per window, as the references do, can split a tie by one ulp and so
order tied windows by round-off.) :func:`score_subsequences_by_length` (one gather per length,
the earlier fast path) and :func:`score_subsequences_naive` (Eq. (15) on each sliced window)
are the references it is tested against.

Windows shorter than max(2, N_s) samples are rejected (``min_length`` below that raises): with
fewer samples than bins some bin would hold no sample, and its O_i would mean nothing.

Memory. :func:`score_subsequences` holds every window at once: O(T x lengths), which for a
long recording and long windows is gigabytes. :func:`top_subsequences` returns the same k best
windows (equal to ``score_subsequences(...).top(k)``) in memory bounded independently of T and
of the number of lengths: the lengths go in chunks whose gather holds at most
:data:`CHUNK_ELEMENTS` cells (lengths x N_s x T), each chunk keeps its k best and those are
merged with the k best so far. Its time is still one pass over every window;
:func:`window_count` says how many there are before any is scored.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidData, InvalidParameter
from core.semantic.events import check_events, min_sequence_length
from core.semantic.psm import PSM, log_likelihood

__all__ = [
    "CHUNK_ELEMENTS",
    "MAX_CODE_STATES",
    "TIE",
    "SubsequenceScores",
    "score_subsequences",
    "top_subsequences",
    "window_count",
    "score_subsequences_by_length",
    "score_subsequences_naive",
    "window_bin_bounds",
    "window_codes",
]

MAX_CODE_STATES = 62  # O fits an int64 bit code; larger N_s take score_subsequences_by_length
TIE = 1e-10  # [nats] scores of different codes closer than this are one score (round-off)
_SMALL = np.iinfo(np.int16).max  # keys below this sort by radix (int16)
CHUNK_ELEMENTS = 1 << 22  # cells (lengths x N_s x T) one chunk of top_subsequences gathers


@dataclass(frozen=True)
class SubsequenceScores:
    """Windows [start, end) of an event sequence with their PSM log-likelihoods, Eq. (15).

    Attributes:
        starts: (W,) first sample of each window.
        ends: (W,) one past the last sample (half-open, as recording labels are).
        scores: (W,) L* of the window [nats].
        rank: (W,) optional integer key with the order of ``scores`` reversed: equal scores
            share a key and a higher score has a smaller one (dense rank). None: derived from
            ``scores`` when needed.
    """

    starts: NDArray[np.int64]
    ends: NDArray[np.int64]
    scores: NDArray[np.float64]
    rank: NDArray[np.int64] | None = field(default=None, compare=False, repr=False)

    def __len__(self) -> int:
        """W, the number of windows."""
        return int(self.starts.shape[0])

    def dense_rank(self) -> NDArray[np.int64]:
        """(W,) :attr:`rank`, or when None the dense rank of ``scores`` (equal scores, one rank)."""
        if self.rank is not None:
            return self.rank
        return np.unique(-self.scores, return_inverse=True)[1].reshape(-1).astype(np.int64)

    def order(self) -> NDArray[np.int64]:
        """(W,) indices of every window, best first; ties: the earlier start, then end."""
        key = self.dense_rank()
        return np.lexsort((_small(self.ends), _small(self.starts), _small(key)))

    def take(self, index: ArrayLike) -> SubsequenceScores:
        """The windows at ``index`` (an integer array), in that order."""
        i = np.asarray(index, dtype=np.int64)
        rank = None if self.rank is None else self.rank[i]
        return SubsequenceScores(self.starts[i], self.ends[i], self.scores[i], rank)

    def top(self, k: int) -> SubsequenceScores:
        """The k best windows, best first; ties go to the earlier start, then the earlier end.

        Raises:
            InvalidParameter: if k < 1.
        """
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
            raise InvalidParameter(f"k must be an integer >= 1, got {k!r}")
        return self.take(self.order()[:k])

    def as_tuples(self) -> list[tuple[int, int, float]]:
        """The windows as (start, end, score) tuples, in stored order."""
        return [
            (int(s), int(e), float(v))
            for s, e, v in zip(self.starts, self.ends, self.scores, strict=True)
        ]


def _small(a: NDArray) -> NDArray:
    """``a`` as int16 when its values allow it (numpy sorts int16 by radix), else unchanged."""
    if a.size and 0 <= a.min() and a.max() < _SMALL:
        return a.astype(np.int16)
    return a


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
    return _bin_bounds(np.array([length]), n_states)[0]


def _bin_bounds(lengths: NDArray[np.int64], n_states: int) -> NDArray[np.int64]:
    """Bin edges of windows of each length, (n_lengths, N_s + 1) (:func:`window_bin_bounds`)."""
    i = np.arange(n_states + 1, dtype=np.int64)
    b = -((-i[None] * (lengths[:, None] - 1)) // n_states)  # ceil(i (L - 1) / N_s)
    b[:, -1] = lengths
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


def _windows(n: int, lengths: NDArray[np.int64]) -> tuple[NDArray, NDArray, NDArray]:
    """Mask (n_lengths, T) of valid (length, start) cells, and the starts and ends kept."""
    cells = np.arange(n, dtype=np.int64)[None]
    valid = cells <= (n - lengths)[:, None]
    starts = np.broadcast_to(cells, valid.shape)[valid]
    return valid, starts, (cells + lengths[:, None])[valid]


def window_codes(
    events: NDArray[np.uint8], lengths: NDArray[np.int64], n_states: int
) -> NDArray[np.int64]:
    """The bit code sum_i O_i 2^i of every window of the given lengths (module docstring).

    Args:
        events: (T,) checked events.
        lengths: (n_L,) window lengths, each in [max(2, N_s), T].
        n_states: N_s <= :data:`MAX_CODE_STATES`.

    Returns:
        (n_L, T) codes; cell [l, s] is the window [s, s + lengths[l]) and cells with
        s > T - lengths[l] (no such window) hold arbitrary values.
    """
    n = events.shape[0]
    prefix = np.concatenate([[0], np.cumsum(events, dtype=np.int64)])
    bounds = _bin_bounds(lengths, n_states)
    widths, column = np.unique(np.diff(bounds, axis=1), return_inverse=True)
    column = column.reshape(len(lengths), n_states)
    t = np.arange(n + int(bounds[:, :-1].max()), dtype=np.int64)
    ahead = prefix[np.minimum(t[None] + widths[:, None], n)] - prefix[np.minimum(t, n)][None]
    dtype = np.int32 if n_states < 31 else np.int64
    bits = (ahead > 0).astype(dtype)[None] << np.arange(n_states, dtype=dtype)[:, None, None]
    runs = sliding_window_view(bits, n, axis=2)  # runs[i, u, b, s]: 2^i if an event in the run
    codes = runs[np.arange(n_states)[None], column, bounds[:, :-1]].sum(axis=1, dtype=dtype)
    return codes.astype(np.int64, copy=False)


def _code_table(psm: PSM, codes: NDArray[np.int64]) -> tuple[NDArray, NDArray, NDArray]:
    """L* of each code, Eq. (15), as (table, index of each code in it, dense rank of entries).

    Codes whose L* agree to :data:`TIE` (the same sum of weights added in another order, e.g.
    two bins with equal p_i) get one value, the largest of the group, and one rank.
    """
    n = psm.n_states
    if (1 << n) <= max(codes.size, 1024):
        present, index = np.arange(1 << n, dtype=np.int64), codes
    else:
        present, index = np.unique(codes, return_inverse=True)
    obs = ((present[:, None] >> np.arange(n)) & 1).astype(bool)
    weight = np.log(psm.p_event) - np.log1p(-psm.p_event)
    table = obs @ weight + float(np.log1p(-psm.p_event).sum())
    order = np.argsort(-table, kind="stable")
    value = table[order]
    first = np.concatenate([[True], value[:-1] - value[1:] > TIE])
    group = np.cumsum(first) - 1
    rank = np.empty(table.shape[0], dtype=np.int64)
    rank[order] = group
    table[order] = value[first][group]
    return table, index.reshape(-1), rank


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
        All windows, ordered by length, then start, with their :attr:`SubsequenceScores.rank`.

    Raises:
        InvalidParameter: on bad lengths; InvalidData: on bad events or T < min_length.
    """
    e = check_events(events)
    _check_lengths(e.shape[0], psm.n_states, min_length, max_length)
    if psm.n_states > MAX_CODE_STATES:
        return score_subsequences_by_length(psm, e, min_length, max_length)
    lengths = np.arange(min_length, min(max_length, e.shape[0]) + 1, dtype=np.int64)
    valid, starts, ends = _windows(e.shape[0], lengths)
    table, index, rank = _code_table(psm, window_codes(e, lengths, psm.n_states)[valid])
    return SubsequenceScores(starts, ends, table[index], rank[index])


def score_subsequences_by_length(
    psm: PSM, events: ArrayLike, min_length: int, max_length: int
) -> SubsequenceScores:
    """:func:`score_subsequences` by one gather of prefix sums per window length (no rank)."""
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


def window_count(n_samples: int, min_length: int, max_length: int) -> int:
    """W, the number of windows [s, e) with min_length <= e - s <= max_length in T samples."""
    hi = min(max_length, n_samples)
    if hi < min_length:
        return 0
    # sum over L = min..hi of (T - L + 1)
    n = hi - min_length + 1
    return n * (n_samples + 1) - (min_length + hi) * n // 2


def top_subsequences(
    psm: PSM, events: ArrayLike, min_length: int, max_length: int, k: int,
    chunk_elements: int = CHUNK_ELEMENTS,
) -> SubsequenceScores:
    """The k best windows, equal to ``score_subsequences(...).top(k)``, in bounded memory.

    Args:
        psm: the action's model.
        events: (T,) event sequence in {0, 1}.
        min_length: shortest window [samples], >= max(2, N_s).
        max_length: longest window [samples].
        k: how many windows, >= 1.
        chunk_elements: most cells one chunk gathers (lengths x N_s x T); memory is
            O(chunk_elements + k + T), whatever T and the number of lengths.

    Returns:
        The k best windows, best first (ties: the earlier start, then the earlier end).

    Raises:
        InvalidParameter: on bad lengths or k; InvalidData: on bad events or T < min_length.
    """
    e = check_events(events)
    n, t = psm.n_states, e.shape[0]
    _check_lengths(t, n, min_length, max_length)
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
        raise InvalidParameter(f"k must be an integer >= 1, got {k!r}")
    if n > MAX_CODE_STATES:
        return _top_by_length(psm, e, min_length, max_length, k)
    per_chunk = max(1, int(chunk_elements) // (n * t))
    kept = _Candidates.empty()
    for lo in range(min_length, min(max_length, t) + 1, per_chunk):
        hi = min(lo + per_chunk - 1, max_length, t)
        kept = kept.merge(_chunk_candidates(psm, e, lo, hi, k), psm, k)
    return kept.scores(psm).top(min(k, len(kept.starts)))


def _top_by_length(psm: PSM, e: NDArray[np.uint8], min_length: int, max_length: int,
                   k: int) -> SubsequenceScores:
    """:func:`top_subsequences` past :data:`MAX_CODE_STATES` bins: one length at a time."""
    kept: SubsequenceScores | None = None
    for length in range(min_length, min(max_length, e.shape[0]) + 1):
        found = score_subsequences_by_length(psm, e, length, length)
        if kept is not None:
            found = SubsequenceScores(*(np.concatenate([a, b]) for a, b in zip(
                (kept.starts, kept.ends, kept.scores), (found.starts, found.ends, found.scores),
                strict=True)))
        kept = found.take(found.order()[:k])
    assert kept is not None  # _check_lengths: at least one length
    return kept


@dataclass(frozen=True)
class _Candidates:
    """Windows kept so far, by their observation codes (scores come from one table)."""

    starts: NDArray[np.int64]
    ends: NDArray[np.int64]
    codes: NDArray[np.int64]

    @classmethod
    def empty(cls) -> _Candidates:
        none = np.zeros(0, dtype=np.int64)
        return cls(none, none, none)

    def scores(self, psm: PSM) -> SubsequenceScores:
        table, index, rank = _code_table(psm, self.codes)
        return SubsequenceScores(self.starts, self.ends, table[index], rank[index])

    def take(self, index: NDArray[np.int64]) -> _Candidates:
        return _Candidates(self.starts[index], self.ends[index], self.codes[index])

    def merge(self, other: _Candidates, psm: PSM, k: int) -> _Candidates:
        both = _Candidates(np.concatenate([self.starts, other.starts]),
                           np.concatenate([self.ends, other.ends]),
                           np.concatenate([self.codes, other.codes]))
        return both.take(both.scores(psm).order()[:k])


def _chunk_candidates(psm: PSM, e: NDArray[np.uint8], lo: int, hi: int, k: int) -> _Candidates:
    """The k best windows with lengths lo..hi, from one gather of their codes."""
    lengths = np.arange(lo, hi + 1, dtype=np.int64)
    valid, starts, ends = _windows(e.shape[0], lengths)
    codes = window_codes(e, lengths, psm.n_states)[valid]
    chunk = _Candidates(starts, ends, codes)
    return chunk.take(chunk.scores(psm).order()[:k])

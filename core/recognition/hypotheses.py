"""The windows the PSM passes to the PHMM (``selection``).

``"top"`` passes the 30 best windows by PSM score, as the thesis does. They come in tied runs (a
PSM cannot tell windows apart whose events fall into the same bins, Fig. 19), and the tied set
at the cut-off is often larger than what is left of the 30: every window scoring better than
the 30th is passed, and the rest are spread evenly over the windows tied with the 30th, in the
order of start, then end (:func:`spread_picks`), since the semantic level cannot rank them
(taking the first of them would pass only the earliest starts). ``"distinct"`` (default, an
addition) passes the 30 best that overlap no better window by more than IoU ``max_overlap`` =
0.5 (greedy non-maximum suppression, as in object detection), so they cover 30 places.

Long recordings. :func:`psm_hypotheses` scores the windows in chunks of consecutive starts,
at most :data:`MAX_CELLS` (start, length) cells at a time, so memory stays bounded by the chunk
whatever T. For ``"top"`` it selects exactly as one pass would, in two passes: each chunk's
windows better than its own k-th best and the counts of its best scores, from which the k-th
best score overall, the windows better than it and the number tied with it follow; then the
spread picks of the tied from the chunks holding them (N_s <= 10 scores every bit code from one
table, so equal windows score equally in every chunk). For ``"distinct"`` it
keeps the k best of each chunk, suppressed on its own first, then suppresses the survivors
together: a window can survive that one pass would have suppressed by a better window of a
neighbouring chunk that was itself suppressed there, so with more than one chunk the result
can differ from one pass; it always starts with the best window and keeps the overlap bound.

The PSM scores with its own phase mapping: a uniform one by its fixed bins
(:func:`core.semantic.subsequence.score_subsequences`), an arc-length one by the arc length of
the hand path over each window (:func:`core.semantic.path_windows.score_path_windows`; windows
over which the hand never moves have no phase and are not passed on).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidData, InvalidParameter
from core.semantic.path_windows import score_path_windows
from core.semantic.psm import PSM
from core.semantic.subsequence import TIE, SubsequenceScores, score_subsequences

__all__ = ["MAX_CELLS", "MAX_OVERLAP", "N_HYPOTHESES", "SELECTIONS", "check_hypotheses",
           "psm_hypotheses", "select_hypotheses", "spread_picks", "window_scores"]

N_HYPOTHESES = 30
SELECTIONS = ("distinct", "top")
MAX_OVERLAP = 0.5
MAX_CELLS = 2_000_000
"""Most (start, length) cells :func:`psm_hypotheses` scores at once (~5 arrays of 8 bytes each)."""


def select_hypotheses(
    scores: SubsequenceScores, k: int, selection: str = "distinct", max_overlap: float = MAX_OVERLAP
) -> SubsequenceScores:
    """The k windows passed to the PHMM, best first (module docstring).

    Args:
        scores: every window with its PSM score.
        k: how many.
        selection: ``"top"`` (the k best, the cut-off's ties spread) or ``"distinct"`` (greedy
            non-maximum suppression).
        max_overlap: the largest IoU a ``"distinct"`` window may have with a better one.

    Raises:
        InvalidParameter: on an unknown selection or max_overlap outside [0, 1).
    """
    if selection not in SELECTIONS:
        raise InvalidParameter(f"selection={selection!r} is unknown; allowed: {SELECTIONS}")
    if not 0.0 <= max_overlap < 1.0:
        raise InvalidParameter(f"max_overlap must lie in [0, 1), got {max_overlap!r}")
    if selection == "top" and (isinstance(k, bool) or not isinstance(k, int | np.integer)
                               or k < 1):
        raise InvalidParameter(f"k must be an integer >= 1, got {k!r}")
    if len(scores) == 0:
        return scores
    key = _order_key(scores)
    if selection == "top":
        if k < len(key):
            return scores.take(_top(scores, key, k))
        return scores.take(np.argsort(key))
    return scores.take(_suppress(scores, key, k, max_overlap))


def spread_picks(n_tied: int, need: int) -> NDArray[np.int64]:
    """Positions of ``need`` of ``n_tied`` tied windows, evenly spaced in their order.

    Pick j is j (n_tied - 1) / (need - 1) rounded half up, in integers: the first and the
    last tied window and the rest between at equal steps; one pick is the first. Distinct and
    increasing for need <= n_tied (the steps are >= 1).

    Raises:
        InvalidParameter: unless 1 <= need <= n_tied.
    """
    if not 1 <= need <= n_tied:
        raise InvalidParameter(f"need {need} picks of {n_tied} tied windows; allowed 1..{n_tied}")
    if need == 1:
        return np.zeros(1, dtype=np.int64)
    j = np.arange(need, dtype=np.int64)
    return (2 * j * (n_tied - 1) + (need - 1)) // (2 * (need - 1))


def _top(scores: SubsequenceScores, key: NDArray[np.int64], k: int) -> NDArray[np.int64]:
    """The k best windows, best first, the cut-off's ties spread (module docstring), k < W.

    Every window scoring better than the k-th best is kept; the rest of the k are spread
    over the windows tied with the k-th best (:func:`spread_picks`, in the order of ``key``).
    """
    kth = np.argpartition(key, k - 1)[:k]
    rank = scores.dense_rank()
    cut = int(rank[kth].max())
    better = np.flatnonzero(rank < cut)
    tied = np.flatnonzero(rank == cut)
    tied = tied[np.argsort(key[tied])]
    pick = tied[spread_picks(tied.size, k - better.size)]
    return np.concatenate([better[np.argsort(key[better])], pick])


def _order_key(scores: SubsequenceScores) -> NDArray[np.int64]:
    """(W,) distinct integers in the order of :meth:`SubsequenceScores.order`.

    Rank, then start, then end, so the best windows are found without sorting every window.
    """
    n = int(scores.ends.max()) + 1
    rank = scores.rank
    if rank is None or (int(rank.max()) + 1) * n * n >= 2**62:
        key = np.empty(len(scores), dtype=np.int64)
        key[scores.order()] = np.arange(len(scores))
        return key
    return (rank.astype(np.int64) * n + scores.starts) * n + scores.ends


def _suppress(scores: SubsequenceScores, key: NDArray[np.int64], k: int,
              max_overlap: float) -> NDArray[np.int64]:
    """Greedy NMS in the order of ``key``, at most k indices (tested against the plain loop).

    The best survivor (smallest key) is kept and drops the survivors it overlaps (itself
    included: IoU 1); only the survivors, carried as compact int32 arrays, are tested against
    the next, so the work shrinks as windows are suppressed, and no window is sorted. The
    IoU is inter / union with union = L + L_0 - inter (the same integers as
    max(e, e_0) - min(s, s_0)). For max_overlap = 0.5 (the default) the test is 2 inter <=
    union in integers, which decides as the division does: a quotient of integers below 2^52
    above 1/2 exceeds it by at least 1 / (2 union), more than half an ulp of 1/2.
    """
    half = max_overlap == 0.5 and scores.ends.max(initial=0) < 2**30  # 2 inter fits int32
    small = np.int32 if len(scores) < 2**31 and scores.ends.max(initial=0) < 2**31 else np.int64
    idx = np.arange(len(scores), dtype=small)
    starts: NDArray[np.signedinteger] = scores.starts.astype(small)
    ends: NDArray[np.signedinteger] = scores.ends.astype(small)
    lengths = ends - starts
    chosen: list[int] = []
    while idx.size and len(chosen) < k:
        j = int(np.argmin(key))
        chosen.append(int(idx[j]))
        s, e = starts[j], ends[j]
        inter = np.minimum(ends, e)
        inter -= np.maximum(starts, s)  # < 0: apart, the test holds
        union = lengths + (e - s)
        union -= inter
        if half:  # 2 inter <= union: the same test in integers (see the docstring)
            inter <<= 1
            keep = inter <= union
        else:
            keep = inter / union <= max_overlap
        idx, starts, ends, lengths, key = (idx[keep], starts[keep], ends[keep], lengths[keep],
                                           key[keep])
    return np.array(chosen, dtype=np.int64)


def check_hypotheses(n_hypotheses: int) -> None:
    """Raise InvalidParameter unless ``n_hypotheses`` is an integer >= 1."""
    if isinstance(n_hypotheses, bool) or not isinstance(n_hypotheses, int) or n_hypotheses < 1:
        raise InvalidParameter(f"n_hypotheses must be an integer >= 1, got {n_hypotheses!r}")


_NO_PATH = ("this PSM's phase is the arc length of the hand's path: its windows need the "
            "path, none was given")


def window_scores(psm: PSM, events: NDArray[np.uint8], path: NDArray[np.float64] | None,
                  min_length: int, max_length: int) -> SubsequenceScores:
    """Every window's L* under the PSM's own phase mapping (module docstring).

    Raises:
        InvalidData: an arc-length PSM without a path; as :func:`score_subsequences` /
            :func:`score_path_windows` otherwise.
    """
    if psm.phase == "uniform":
        return score_subsequences(psm, events, min_length, max_length)
    if path is None:
        raise InvalidData(_NO_PATH)
    return score_path_windows(psm, events, path, min_length, max_length)


_STILL = "the hand never moves in any window: an arc-length PSM has no phase to score"


def _some(found: SubsequenceScores) -> SubsequenceScores:
    if len(found) == 0:
        raise InvalidData(_STILL)
    return found


def _concat(parts: list[SubsequenceScores]) -> SubsequenceScores:
    return SubsequenceScores(np.concatenate([p.starts for p in parts]),
                             np.concatenate([p.ends for p in parts]),
                             np.concatenate([p.scores for p in parts]))


def psm_hypotheses(
    psm: PSM,
    events: NDArray[np.uint8],
    min_length: int,
    max_length: int,
    k: int,
    selection: str = "distinct",
    max_cells: int = MAX_CELLS,
    path: NDArray[np.float64] | None = None,
) -> SubsequenceScores:
    """The k windows the PSM passes on, scored in bounded chunks of starts (module docstring).

    Args:
        psm: the action's PSM.
        events: (T,) checked events.
        min_length: shortest window [samples].
        max_length: longest window [samples].
        k: how many.
        selection: one of :data:`SELECTIONS`.
        max_cells: most (start, length) cells scored at once, >= the number of lengths.
        path: (T, D) hand path [m] on the events' clock, read by an arc-length PSM.

    Raises:
        InvalidParameter / InvalidData: as :func:`score_subsequences` and
        :func:`select_hypotheses`; InvalidData: an arc-length PSM without a path, or a path
        that never moves.
    """
    if psm.phase == "arc_length" and path is None:
        raise InvalidData(_NO_PATH)
    n = events.shape[0]
    lengths = max(1, min(max_length, n) - min_length + 1)
    if n * lengths <= max_cells:
        return select_hypotheses(_some(window_scores(psm, events, path, min_length, max_length)), k,
                                 selection)
    step = max(1, max_cells // lengths)
    chunks = _Chunks(psm, events, path, min_length, max_length, step)
    if selection == "top":
        return _chunked_top(chunks, k)
    kept = []
    for first in chunks.firsts:
        own = chunks.scores(first)
        if len(own) == 0:  # an arc-length PSM: the hand rests through this chunk
            continue
        best = select_hypotheses(own, k, selection)
        kept.append(SubsequenceScores(best.starts + first, best.ends + first, best.scores))
    if not kept:
        raise InvalidData(_STILL)
    merged = _concat(kept)
    return select_hypotheses(merged, k, selection)


class _Chunks:
    """The windows of a long recording by chunks of ``step`` consecutive starts."""

    def __init__(self, psm: PSM, events: NDArray[np.uint8], path: NDArray[np.float64] | None,
                 min_length: int, max_length: int, step: int) -> None:
        self.psm, self.events, self.path = psm, events, path
        self.min_length, self.max_length, self.step = min_length, max_length, step
        self.firsts = range(0, events.shape[0] - min_length + 1, step)

    def scores(self, first: int) -> SubsequenceScores:
        """The windows starting in [first, first + step), starts relative to ``first``."""
        stop = first + self.step + self.max_length - 1
        path = None if self.path is None else self.path[first:stop]
        every = window_scores(self.psm, self.events[first:stop], path, self.min_length,
                              self.max_length)
        return every.take(np.flatnonzero(every.starts < self.step))


def _chunked_top(chunks: _Chunks, k: int) -> SubsequenceScores:
    """``"top"`` over chunks, exactly as one pass would select (tested).

    One pass keeps, per chunk, its windows better than its own k-th best score (all of them
    when it has at most k) and the count of each score from that k-th best up (at most k
    distinct scores). The k-th best score v over all windows is at least every chunk's own
    k-th best, so the windows better than v are among those kept and the windows tied with v
    (within :data:`core.semantic.subsequence.TIE`) among those counted. A second pass reads the
    spread picks of the tied from the chunks that hold them, in chunk order (start order).
    """
    kept: list[SubsequenceScores] = []
    counts: list[tuple[NDArray[np.float64], NDArray[np.int64]]] = []
    for first in chunks.firsts:
        own = chunks.scores(first)
        if len(own) == 0:  # an arc-length PSM: the hand rests through this chunk
            counts.append((np.zeros(0), np.zeros(0, np.int64)))
            continue
        m = min(k, len(own))
        kth = float(-np.partition(-own.scores, m - 1)[m - 1])  # the chunk's own k-th best
        up = own if len(own) <= k else own.take(np.flatnonzero(own.scores > kth + TIE))
        kept.append(SubsequenceScores(up.starts + first, up.ends + first, up.scores))
        values, n = np.unique(own.scores[own.scores >= kth - TIE], return_counts=True)
        counts.append((values, n))
    if not kept:
        raise InvalidData(_STILL)
    values = np.concatenate([v for v, _ in counts])
    n = np.concatenate([c for _, c in counts])
    order = np.argsort(-values, kind="stable")
    reached = np.cumsum(n[order])
    cut = float(values[order][min(int(np.searchsorted(reached, k)), len(order) - 1)])
    top = _concat(kept)
    top = top.take(np.flatnonzero(top.scores > cut + TIE))
    top = top.take(np.lexsort((top.ends, top.starts, -top.scores)))
    tied_counts = [int(c[np.abs(v - cut) <= TIE].sum()) for v, c in counts]
    need = min(k - len(top), sum(tied_counts))
    if need <= 0:
        return top
    picks = spread_picks(sum(tied_counts), need)
    offsets = np.concatenate([[0], np.cumsum(tied_counts)])
    parts = [top]
    for c, first in enumerate(chunks.firsts):
        mine = picks[(picks >= offsets[c]) & (picks < offsets[c + 1])] - offsets[c]
        if mine.size == 0:
            continue
        own = chunks.scores(first)
        tied = np.flatnonzero(np.abs(own.scores - cut) <= TIE)
        tied = tied[np.lexsort((own.ends[tied], own.starts[tied]))][mine]
        parts.append(SubsequenceScores(own.starts[tied] + first, own.ends[tied] + first,
                                       own.scores[tied]))
    return _concat(parts)

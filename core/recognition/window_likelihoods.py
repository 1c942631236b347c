"""PHMM log-likelihoods of many windows of one recording, from batched forward passes.

The PHMM's log emission matrix log b_i(x_t) (T, S) is computed once per recording and action
(theta is known); every window starting at s is a prefix of the forward pass from s, so one
batched pass per distinct start, reading slices of the emission matrix, scores them all
(:func:`prefix_log_likelihoods`). The pass is exact in log space (a left-right A has two terms
per state, combined by logaddexp; a general A by a log-sum-exp over predecessors), so the last
state's log alpha stays finite however far below the best state it falls. This log-space pass
is the reference the scaled fast path (:mod:`core.recognition.scaled_forward`,
:func:`fast_window_log_likelihoods`) is tested against.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidData, ShapeMismatch
from core.numerics import logsumexp, safe_log
from core.recognition.scaled_forward import scaled_window_log_likelihoods
from core.semantic.subsequence import SubsequenceScores
from core.trajectory.phmm import PHMM, is_bidiagonal

__all__ = [
    "all_window_log_likelihoods",
    "check_windows",
    "fast_window_log_likelihoods",
    "prefix_log_likelihoods",
    "window_log_likelihoods",
]


def prefix_log_likelihoods(
    phmm: PHMM,
    log_emis: NDArray[np.float64],
    starts: ArrayLike,
    max_length: int,
    final_state: bool = False,
) -> NDArray[np.float64]:
    """The log-likelihoods log p(X[s : s + l + 1]), all starts s and l < max_length, batched.

    Args:
        phmm: the model (pi, A are used; emissions come in ``log_emis``).
        log_emis: (T, S) log b_i(x_t) of the whole recording.
        starts: (R,) window starts.
        max_length: longest prefix [samples].
        final_state: take only paths ending in the last state (left-right end condition).

    Returns:
        (R, max_length); entries with s + l >= T are -inf.
    """
    s = np.asarray(starts, dtype=np.int64)
    every_step = np.broadcast_to(np.arange(s.shape[0]), (max_length, s.shape[0]))
    out = _forward_rows(phmm, log_emis, s, list(every_step), final_state)
    out[s[:, None] + np.arange(max_length)[None] >= log_emis.shape[0]] = -np.inf
    return out


def _forward_rows(
    phmm: PHMM,
    log_emis: NDArray[np.float64],
    starts: NDArray[np.int64],
    record: list[NDArray[np.int64]],
    final_state: bool,
) -> NDArray[np.float64]:
    """Batched forward passes from ``starts``; at step l, log p of rows ``record[l]`` is kept.

    Returns:
        (R, len(record)) with the recorded entries filled, -inf elsewhere.
    """
    n = log_emis.shape[0]
    out = np.full((starts.shape[0], len(record)), -np.inf)
    log_trans = safe_log(phmm.transmat)
    bidiagonal = is_bidiagonal(phmm.transmat)
    stay, move = np.diag(log_trans)[None], np.diag(log_trans, 1)[None]
    index = np.minimum(starts[None] + np.arange(len(record))[:, None], n - 1)  # (L, R)
    emis = log_emis[index]  # (L, R, S), gathered once
    alpha = safe_log(phmm.startprob)[None] + emis[0]
    new, moved = np.empty_like(alpha), np.empty_like(alpha[:, 1:])
    for step, rows in enumerate(record):
        if step > 0 and bidiagonal:
            np.add(alpha, stay, out=new)
            np.add(alpha[:, :-1], move, out=moved)
            np.logaddexp(new[:, 1:], moved, out=new[:, 1:])
            new += emis[step]
            alpha, new = new, alpha
        elif step > 0:
            alpha = logsumexp(alpha[:, :, None] + log_trans[None], axis=1) + emis[step]
        if rows.size:
            a = alpha[rows]
            out[rows, step] = a[:, -1] if final_state else logsumexp(a, axis=1)
    return out


def check_windows(
    starts: ArrayLike, ends: ArrayLike, n: int
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Window starts and ends (K,) as int64, 0 <= start < end <= n.

    Raises:
        ShapeMismatch: on unequal or non-1-D arrays; InvalidData: on an empty or outside window.
    """
    s = np.asarray(starts, dtype=np.int64)
    e = np.asarray(ends, dtype=np.int64)
    if s.shape != e.shape or s.ndim != 1:
        raise ShapeMismatch(f"starts {s.shape} and ends {e.shape} must be equal (K,) arrays")
    if s.size and (s.min() < 0 or np.any(e <= s) or e.max() > n):
        raise InvalidData(f"windows must satisfy 0 <= start < end <= T = {n}")
    return s, e


def window_log_likelihoods(
    phmm: PHMM,
    log_emis: NDArray[np.float64],
    starts: ArrayLike,
    ends: ArrayLike,
    final_state: bool = False,
) -> NDArray[np.float64]:
    """The log-likelihoods log p(X[s:e]) of K windows from one pass per distinct start, (K,).

    Raises:
        InvalidData: if a window is empty or leaves [0, T).
    """
    s, e = check_windows(starts, ends, log_emis.shape[0])
    if s.size == 0:
        return np.zeros(0)
    unique, row = np.unique(s, return_inverse=True)
    lengths = e - s
    key = np.unique((lengths - 1) * unique.size + row)  # (step, start row), sorted
    cuts = np.searchsorted(key, np.arange(1, int(lengths.max())) * unique.size)
    record = np.split(key % unique.size, cuts)  # rows whose window ends at each step
    table = _forward_rows(phmm, log_emis, unique, record, final_state)
    return table[row, lengths - 1]


def fast_window_log_likelihoods(
    phmm: PHMM,
    log_emis: NDArray[np.float64],
    starts: ArrayLike,
    ends: ArrayLike,
    final_state: bool = False,
) -> NDArray[np.float64]:
    """:func:`window_log_likelihoods` by the scaled bidiagonal solves, equal to round-off.

    A left-right A goes through :func:`core.recognition.scaled_forward
    .scaled_window_log_likelihoods`; the windows it cannot resolve (underflow), and every
    window of a general A, go through :func:`window_log_likelihoods`.

    Raises:
        InvalidData: if a window is empty or leaves [0, T).
    """
    s, e = check_windows(starts, ends, log_emis.shape[0])
    if s.size == 0 or not is_bidiagonal(phmm.transmat) or not np.all(np.isfinite(log_emis)):
        return window_log_likelihoods(phmm, log_emis, s, e, final_state)
    out, _ = scaled_window_log_likelihoods(phmm, log_emis, s, e, final_state)
    missing = np.isnan(out)
    if missing.any():
        out[missing] = window_log_likelihoods(phmm, log_emis, s[missing], e[missing], final_state)
    return out


def all_window_log_likelihoods(
    phmm: PHMM,
    log_emis: NDArray[np.float64],
    min_length: int,
    max_length: int,
    final_state: bool = False,
) -> SubsequenceScores:
    """The log-likelihood log p(X[s:e]) of every window of allowed length (PHMM-only)."""
    n = log_emis.shape[0]
    if n < min_length:
        raise InvalidData(f"the recording has {n} samples, fewer than min_length={min_length}")
    starts = np.arange(n - min_length + 1, dtype=np.int64)
    table = prefix_log_likelihoods(phmm, log_emis, starts, max_length, final_state)
    lengths = np.arange(min_length, max_length + 1)
    ss, ll = np.meshgrid(starts, lengths, indexing="ij")
    keep = ss + ll <= n
    scores = table[:, min_length - 1 :][keep]
    return SubsequenceScores(ss[keep], ss[keep] + ll[keep], scores)

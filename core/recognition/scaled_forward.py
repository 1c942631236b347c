"""Window log-likelihoods of a left-right PHMM without a Python loop over time.

For a bidiagonal A (stay a_jj or move on a_{j,j+1}) the forward recursion of state j is a
first-order linear recurrence in time once state j - 1 is known:

    alpha_t(j) = a_jj b_t(j) alpha_{t-1}(j) + a_{j-1,j} b_t(j) alpha_{t-1}(j-1),

so the forward pass is S triangular (bidiagonal) solves over time, one per state, each with one
right-hand side per window start (the coefficients a_jj b_t(j) depend on t only, not on the
start). The solves run in LAPACK (``dtbtrs``), so the cost is S calls on (T, R) arrays instead
of T Python steps.

Scaling. Every frame is divided by its best state's density, b~_t(j) = b_t(j) / max_i b_t(i),
and log alpha = log alpha~ + sum_{tau=s}^{t} log max_i b_tau(i). All coefficients are then in
[0, 1] and every quantity is a sum of non-negative products, so relative rounding errors stay at
a few hundred ulps and nothing overflows. Underflow is the only loss: a term below the smallest
double (~2e-308) is dropped, which changes a read-out by less than (T S R) 2e-308 in absolute
terms. A read-out of at least ``TINY`` = 1e-280 is therefore exact to round-off; smaller ones
(windows the model explains more than ~645 nats worse than the per-frame best state) are
returned as NaN with an upper bound log(2 TINY) + sum log max_i b, so a caller can tell whether
such a window could still matter and compute it in log space if it could
(:func:`core.recognition.extraction.fast_window_log_likelihoods`).

Two read-outs of the same solves: :func:`scaled_window_log_likelihoods` (K given windows, one
column per distinct start) and :func:`scaled_prefix_log_likelihoods` (every window from a run
of consecutive starts up to a maximum length: the refinement's neighbourhoods and the PHMM-only
baseline over all windows).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.linalg.lapack import dtbtrs

from core.errors import InvalidParameter
from core.trajectory.phmm import PHMM, is_bidiagonal

__all__ = ["BLOCK", "TINY", "scaled_prefix_log_likelihoods", "scaled_rectangle_log_likelihoods",
           "scaled_window_log_likelihoods"]

TINY = 1e-280
BLOCK = 64  # starts per solve in scaled_prefix_log_likelihoods (measured: 32-64 is fastest)


def _scaled_alphas(
    phmm: PHMM, emis: NDArray[np.float64], rows: NDArray[np.int64], final_state: bool
) -> NDArray[np.float64]:
    """Scaled forward variables summed over states (or the last state's), (n, R).

    State j's forward variables over time solve x_t = rhs_t + a_jj b~_t(j) x_{t-1}, rhs_t =
    a_{j-1,j} b~_t(j) x_{t-1}(j - 1) (+ pi_j b~_s(j) at each start s): one unit lower
    bidiagonal solve (LAPACK ``dtbtrs``) per state, all starts as columns. The right-hand
    sides are built in column-major buffers that the solve overwrites in place (two, swapped
    from state to state), so no array is allocated or copied per state.

    Args:
        phmm: a model with a bidiagonal transmat.
        emis: (n, S) scaled densities b~_t(j) of the frames spanned.
        rows: (R,) each start's frame index in ``emis``.
        final_state: keep the last state only.

    Raises:
        InvalidParameter: if LAPACK reports a failed solve.
    """
    n, n_states = emis.shape
    r = rows.shape[0]
    cols = np.arange(r)
    a, pi = phmm.transmat, phmm.startprob
    first = emis[rows]  # (R, S): each start's own frame
    prev, rhs = np.zeros((n, r), order="F"), np.zeros((n, r), order="F")
    total = None if final_state else np.zeros((n, r), order="F")
    band = np.ones((2, n), order="F")
    for j in range(n_states):
        if j > 0:
            rhs[0] = 0.0
            np.multiply(prev[:-1], (a[j - 1, j] * emis[1:, j])[:, None], out=rhs[1:])
        if pi[j] != 0.0:
            rhs[rows, cols] += pi[j] * first[:, j]
        np.multiply(emis[1:, j], -a[j, j], out=band[1, :-1])
        x, info = dtbtrs(band, rhs, uplo="L", diag="U", overwrite_b=1)
        if info != 0:
            raise InvalidParameter(f"the bidiagonal solve failed (LAPACK info {info})")
        prev, rhs = x, prev
        if total is not None:
            total += prev
    return prev if total is None else total


def scaled_window_log_likelihoods(
    phmm: PHMM,
    log_emis: NDArray[np.float64],
    starts: NDArray[np.int64],
    ends: NDArray[np.int64],
    final_state: bool = False,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The log-likelihoods log p(X[s:e]) of K windows by S scaled bidiagonal solves.

    Args:
        phmm: the model; its transmat must be bidiagonal.
        log_emis: (T, S) finite log b_i(x_t) of the whole recording.
        starts: (K,) window starts; windows must be non-empty and inside [0, T).
        ends: (K,) window ends (half-open).
        final_state: take only paths ending in the last state.

    Returns:
        (K,) the log-likelihoods, NaN where the read-out fell below :data:`TINY` (not exact),
        and (K,) an upper bound of each log-likelihood (valid for the NaN ones; the exact
        value elsewhere).

    Raises:
        InvalidParameter: if the transmat is not bidiagonal or an emission is not finite.
    """
    lo, hi = int(starts.min()), int(ends.max())
    span = log_emis[lo:hi]
    _check_scaled(phmm, span)
    best = span.max(axis=1)
    log_scale = np.concatenate([[0.0], np.cumsum(best)])
    unique, col = np.unique(starts, return_inverse=True)
    alpha = _scaled_alphas(phmm, np.exp(span - best[:, None]), unique - lo, final_state)
    value = alpha[ends - 1 - lo, col]
    ok = value >= TINY
    scale = log_scale[ends - lo] - log_scale[starts - lo]
    out = np.full(starts.shape[0], np.nan)
    out[ok] = np.log(value[ok]) + scale[ok]
    return out, np.where(ok, out, np.log(2.0 * TINY) + scale)


def scaled_rectangle_log_likelihoods(
    phmm: PHMM,
    log_emis: NDArray[np.float64],
    first: int,
    last: int,
    end_lo: int,
    end_hi: int,
    final_state: bool = False,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The log-likelihoods log p(X[s:e]), every first <= s <= last and end_lo <= e <= end_hi.

    The same solves and read-out as :func:`scaled_window_log_likelihoods` for those windows
    (one column per start, the frames [first, end_hi)), returned as a table.

    Args:
        phmm: the model; its transmat must be bidiagonal.
        log_emis: (T, S) log b_i(x_t); finite over the frames spanned.
        first: the first start, 0 <= first <= last.
        last: the last start, < end_hi.
        end_lo: the first end.
        end_hi: the last end, <= T.
        final_state: take only paths ending in the last state.

    Returns:
        (R, E) log-likelihoods (R = last - first + 1 starts, E = end_hi - end_lo + 1 ends), NaN
        where the read-out fell below :data:`TINY`, -inf where e <= s (no window), and (R, E)
        upper bounds (the exact value where resolved).

    Raises:
        InvalidParameter: if the transmat is not bidiagonal, an emission spanned is not finite
            or the ranges are out of order.
    """
    if not 0 <= first <= last < end_hi <= log_emis.shape[0] or end_lo > end_hi:
        raise InvalidParameter(
            f"need 0 <= first = {first} <= last = {last} < end_hi = {end_hi} <= T = "
            f"{log_emis.shape[0]} and end_lo = {end_lo} <= end_hi"
        )
    alpha, log_scale, rows = _span_solves(phmm, log_emis, first, end_hi, last, final_state)
    ends = np.arange(end_lo, end_hi + 1) - first  # one past the window's last frame, in the span
    inside = ends[None] > rows[:, None]
    value = alpha[np.maximum(ends - 1, 0)[None], rows[:, None]]
    scale = log_scale[np.maximum(ends, 0)][None] - log_scale[rows][:, None]
    return _read_out(value, scale, inside)


def _span_solves(phmm: PHMM, log_emis: NDArray[np.float64], first: int, stop: int, last: int,
                 final_state: bool
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """The scaled solves over frames [first, stop), one column per start first..last.

    Returns:
        alpha (stop - first, R) scaled forward values, log_scale (stop - first + 1,) the
        cumulative log of the per-frame scales, rows (R,) the starts' offsets in the span.
    """
    span = log_emis[first:stop]
    _check_scaled(phmm, span)
    best = span.max(axis=1)
    log_scale = np.concatenate([[0.0], np.cumsum(best)])
    rows = np.arange(last - first + 1)
    alpha = _scaled_alphas(phmm, np.exp(span - best[:, None]), rows, final_state)
    return alpha, log_scale, rows


def _read_out(value: NDArray[np.float64], scale: NDArray[np.float64],
              inside: NDArray[np.bool_]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Log-likelihoods (NaN below :data:`TINY`, -inf outside) and their upper bounds."""
    ok = inside & (value >= TINY)
    out = np.full(value.shape, np.nan)
    out[ok] = np.log(value[ok]) + scale[ok]
    bound = np.where(ok, out, np.log(2.0 * TINY) + scale)
    out[~inside] = -np.inf
    bound[~inside] = -np.inf
    return out, bound


def _check_scaled(phmm: PHMM, span: NDArray[np.float64]) -> None:
    if not is_bidiagonal(phmm.transmat):
        raise InvalidParameter("the scaled forward needs a bidiagonal (left-right) transmat")
    if not np.all(np.isfinite(span)):
        raise InvalidParameter("the scaled forward needs finite log emissions")


def scaled_prefix_log_likelihoods(
    phmm: PHMM,
    log_emis: NDArray[np.float64],
    first: int,
    last: int,
    max_length: int,
    final_state: bool = False,
    block: int = BLOCK,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The log-likelihoods log p(X[s : s + l + 1]), every start first <= s <= last, l < max_length.

    The same solves as :func:`scaled_window_log_likelihoods`, one column per start, read at
    every length: the scaled counterpart of
    :func:`core.recognition.extraction.prefix_log_likelihoods`. Starts go in blocks of
    ``block``, each solved over its own frames only (block + max_length - 1 of them), so the
    work is about T (block + max_length) S per pass instead of T^2 S for all starts at once.

    Args:
        phmm: the model; its transmat must be bidiagonal.
        log_emis: (T, S) log b_i(x_t); finite over the frames spanned.
        first: the first start, 0 <= first <= last < T.
        last: the last start.
        max_length: the longest window [samples], >= 1.
        final_state: take only paths ending in the last state.
        block: starts per solve, >= 1.

    Returns:
        (R, max_length) log-likelihoods (R = last - first + 1), NaN where the read-out fell
        below :data:`TINY` and -inf where s + l >= T (no such window), and (R, max_length)
        upper bounds (the exact value where resolved).

    Raises:
        InvalidParameter: if the transmat is not bidiagonal, an emission spanned is not
            finite, or the starts, max_length or block are out of range.
    """
    n = log_emis.shape[0]
    if not 0 <= first <= last < n or max_length < 1 or block < 1:
        raise InvalidParameter(
            f"need 0 <= first = {first} <= last = {last} < T = {n}, max_length >= 1 and "
            f"block >= 1, got max_length = {max_length}, block = {block}"
        )
    parts = [_prefix_block(phmm, log_emis, a, min(last, a + block - 1), max_length, final_state)
             for a in range(first, last + 1, block)]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def _prefix_block(
    phmm: PHMM,
    log_emis: NDArray[np.float64],
    first: int,
    last: int,
    max_length: int,
    final_state: bool,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`scaled_prefix_log_likelihoods` for one block of starts, in one set of solves."""
    n = log_emis.shape[0]
    stop = min(n, last + max_length)
    alpha, log_scale, rows = _span_solves(phmm, log_emis, first, stop, last, final_state)
    t = rows[:, None] + np.arange(max_length)[None]  # the window's last frame, in the span
    inside = t < stop - first
    t = np.minimum(t, stop - first - 1)
    value = alpha[t, rows[:, None]]
    scale = log_scale[t + 1] - log_scale[rows][:, None]
    return _read_out(value, scale, inside)

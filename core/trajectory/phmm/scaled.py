"""The forward and backward recursions of one sequence as a few banded solves (any A).

The forward recursion alpha_t(j) = b_t(j) sum_i A_ij alpha_{t-1}(i) is linear in alpha: written
for all (t, j) at once, with the unknown alpha_t(j) at index n = t S + j, it is a unit lower
triangular banded system (alpha_t(j) depends on alpha_{t-1}(i), index n - S - j + i, so the
band is at most 2 S - 1 wide), solved by one LAPACK call (``dtbtrs``) instead of T Python steps.

Scaling. Every frame is divided by its best state's density, b~_t(j) = b_t(j) / max_i b_t(i), so
every coefficient lies in [0, 1] and nothing overflows; the time axis is cut into blocks of at
most :data:`BLOCK` frames, and the first row of each block is computed in log space from the
previous block's last row and scaled to a largest entry of 1. So alpha_t = alpha^_t exp(c_t)
with the returned alpha^ (T, S) and log scale c (T,), and every quantity is a sum of
non-negative products (relative rounding errors of a few hundred ulps). Underflow is the only
loss, and it is avoided: a block ends early, before its first row whose sum falls below
:data:`TINY` (the frames explained ~645 nats worse than the best state per frame since the
block began), and the next block starts from the row before. Only a frame that no state can
emit (every reachable state's log density -inf) is reported as a failure (None); callers then
use the log-space recursions of :mod:`core.trajectory.phmm.forward`, which are also the
references these are tested against.

The backward recursion is the forward recursion of the time-reversed chain: v_t = b_t beta_t
obeys v_t(j) = b_t(j) sum_i A_ji v_{t+1}(i) with v_{T-1} = b_{T-1}, so the same solves with A^T
give v, and beta_t = A v_{t+1}.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg.lapack import dtbtrs

__all__ = ["BLOCK", "TINY", "ScaledPosteriors", "scaled_forward", "scaled_log_likelihood",
           "scaled_posteriors"]

BLOCK = 64
"""Frames per banded solve (the carry is renormalised between blocks)."""
TINY = 1e-280
"""Smallest row sum of alpha^ that is exact to round-off (module docstring)."""


@dataclass(frozen=True)
class ScaledPosteriors:
    """State posteriors of one sequence from the scaled recursions.

    Attributes:
        gamma: (T, S) P(state_t = i | X).
        xi: (S, S) sum_t P(state_t = i, state_t+1 = j | X).
        log_likelihood: log p(X) [nats].
    """

    gamma: NDArray[np.float64]
    xi: NDArray[np.float64]
    log_likelihood: float


def _band(transmat: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray, int]:
    """Nonzero entries (i, j, A_ij) of A and the band width kd = S + max(j - i)."""
    i, j = np.nonzero(transmat)
    kd = transmat.shape[0] + int((j - i).max()) if i.size else transmat.shape[0]
    return i, j, transmat[i, j], kd


def scaled_forward(
    startprob: NDArray[np.float64],
    transmat: NDArray[np.float64],
    log_emis: NDArray[np.float64],
    block: int = BLOCK,
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """The forward variables as alpha^ (T, S) and log scales c (T,): log alpha = log alpha^ + c.

    Args:
        startprob: pi (S,).
        transmat: A (S, S).
        log_emis: (T, S) log b_i(x_t), finite maxima per frame.
        block: frames per banded solve.

    Returns:
        (alpha^, c), or None when a row of alpha^ fell below :data:`TINY` (module docstring).
    """
    n, s = log_emis.shape
    best = log_emis.max(axis=1)
    if not np.all(np.isfinite(best)):
        return None
    emis = np.exp(log_emis - best[:, None])  # b~, in [0, 1]
    i, j, a, kd = _band(transmat)
    rows, offset = s + j - i, np.arange(n - 1)[:, None] * s + i[None]
    ab = np.zeros((kd + 1, n * s), order="F")
    ab[0] = 1.0
    ab[rows[None, :], offset] = -(a[None] * emis[1:, j])
    alpha = np.empty((n, s))
    log_c = np.cumsum(best)
    shift, t0 = 0.0, 0
    with np.errstate(divide="ignore"):
        log_inject = np.log(startprob) + log_emis[0] - best[0]
    while t0 < n:
        top = float(log_inject.max())
        if not np.isfinite(top):
            return None  # no state can emit the frame
        shift += top  # the block's first row scaled to a largest entry of 1
        t1 = min(n, t0 + block)
        rhs = np.zeros(((t1 - t0) * s, 1))
        rhs[:s, 0] = np.exp(log_inject - top)
        x, info = dtbtrs(ab[:, t0 * s:t1 * s], rhs, uplo="L", diag="U")
        if info != 0:
            return None
        rows = x.reshape(t1 - t0, s)
        low = np.flatnonzero(~(rows.sum(axis=1) >= TINY))
        if low.size:  # end the block before its first row out of range; restart from there
            t1 = t0 + int(low[0])
            rows = rows[: t1 - t0]
        alpha[t0:t1] = rows
        log_c[t0:t1] += shift
        if t1 < n:
            total = float(rows[-1].sum())
            shift += np.log(total)
            with np.errstate(divide="ignore"):
                log_inject = np.log(transmat.T @ (rows[-1] / total)) + log_emis[t1] - best[t1]
        t0 = t1
    return alpha, log_c


def scaled_log_likelihood(
    startprob: NDArray[np.float64], transmat: NDArray[np.float64], log_emis: NDArray[np.float64]
) -> float | None:
    """The log-likelihood log sum_j alpha_{T-1}(j) [nats] by :func:`scaled_forward`, or None."""
    out = scaled_forward(startprob, transmat, log_emis)
    if out is None:
        return None
    alpha, log_c = out
    return float(np.log(alpha[-1].sum()) + log_c[-1])


def scaled_posteriors(
    startprob: NDArray[np.float64], transmat: NDArray[np.float64], log_emis: NDArray[np.float64]
) -> ScaledPosteriors | None:
    """gamma, sum_t xi_t and log p(X) of one sequence by scaled solves, or None (underflow).

    Each time step's posteriors are normalised on their own, so the scales of alpha^ and of
    the backward variables need not match: gamma_t = alpha^_t beta^_t / (alpha^_t . beta^_t),
    xi_t = alpha^_t A v^_t+1 / (alpha^_t . A v^_t+1) with beta^_t = A v^_t+1.
    """
    forward = scaled_forward(startprob, transmat, log_emis)
    if forward is None:
        return None
    alpha, log_c = forward
    ll = float(np.log(alpha[-1].sum()) + log_c[-1])
    n = log_emis.shape[0]
    if n == 1:
        return ScaledPosteriors(alpha / alpha.sum(), np.zeros_like(transmat), ll)
    backward = scaled_forward(np.ones(transmat.shape[0]), transmat.T, log_emis[::-1])
    if backward is None:
        return None
    v = backward[0][::-1]  # v^_t, t = 0 .. T-1
    beta = v[1:] @ transmat.T  # beta^_t = A v^_t+1, t = 0 .. T-2
    norm = np.einsum("ts,ts->t", alpha[:-1], beta)
    if not norm.min() >= TINY:
        return None
    gamma = np.empty_like(alpha)
    gamma[:-1] = alpha[:-1] * beta / norm[:, None]
    gamma[-1] = alpha[-1] / alpha[-1].sum()
    xi = transmat * ((alpha[:-1] / norm[:, None]).T @ v[1:])
    return ScaledPosteriors(gamma, xi, ll)

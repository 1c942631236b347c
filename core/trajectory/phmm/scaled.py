"""The forward and backward recursions of one sequence as a few banded solves (any A).

The forward recursion alpha_t(j) = b_t(j) sum_i A_ij alpha_{t-1}(i) is linear in alpha: written
for all (t, j) at once, with the unknown alpha_t(j) at index n = t S + j, it is a unit lower
triangular banded system (alpha_t(j) depends on alpha_{t-1}(i), index n - S - j + i, so the
band is at most 2 S - 1 wide), solved by one LAPACK call (``dtbtrs``) instead of T Python steps.

Scaling. Every frame is divided by its best state's density, b~_t(j) = b_t(j) / max_i b_t(i), so
every coefficient lies in [0, 1] and nothing overflows; the time axis is cut into blocks of at
most :data:`BLOCK` frames, and the first row of each block is computed in log space from the
previous block's last row (divided by its sum) and scaled to a largest entry of 1. So
alpha_t = alpha^_t exp(c_t) with the returned alpha^ (T, S) and log scale c (T,). A block ends
early, before its first row whose sum falls below :data:`TINY`, and the next one starts from
the row before, so no row underflows as a whole.

Error bound. Every quantity is a sum of non-negative products, so rounding errors are a few
hundred ulps relative; the only other loss is underflow, a term below the smallest normal
double (:data:`UNDERFLOW`) dropped or rounded absolutely. Such losses add at most 2 S^2
UNDERFLOW per frame to the l1 error of a row, and the recursion never grows an l1 error (b~ and
the rows of A are at most 1); at a block boundary the error is divided by the row sum and
multiplied by the first row's scale. :class:`ScaledForward` carries this bound per row, and its
read-outs are None when the bound exceeds :data:`REL_TOL` of the value read (a path far below
the best one early on that dominates later: mass dropped early can matter then). Callers then use
the log-space recursions of :mod:`core.trajectory.phmm.forward`, which are also the references
these are tested against.

The backward recursion is the forward recursion of the time-reversed chain: v_t = b_t beta_t
obeys v_t(j) = b_t(j) sum_i A_ji v_{t+1}(i) with v_{T-1} = b_{T-1}, so the same solves with A^T
give v, and beta_t = A v_{t+1}.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg.lapack import dtbtrs

__all__ = ["BLOCK", "REL_TOL", "TINY", "UNDERFLOW", "ScaledForward", "ScaledPosteriors",
           "scaled_forward", "scaled_log_likelihood", "scaled_posteriors"]

BLOCK = 64
"""Frames per banded solve (the carry is renormalised between blocks)."""
TINY = 1e-280
"""A block ends before a row whose sum falls below this."""
UNDERFLOW = 2.3e-308
"""The smallest normal double (rounded up): below it a result loses absolute precision."""
REL_TOL = 1e-13
"""Read-outs whose error bound exceeds this share of their value are refused (None)."""


@dataclass(frozen=True)
class ScaledForward:
    """The scaled forward variables of one sequence (module docstring).

    Attributes:
        alpha: alpha^ (T, S); alpha_t = alpha^_t exp(log_scale_t).
        log_scale: c (T,).
        error: (T,) a bound of the l1 error of each row of alpha^ (in alpha^'s units).
    """

    alpha: NDArray[np.float64]
    log_scale: NDArray[np.float64]
    error: NDArray[np.float64]

    def log_likelihood(self, final_state: bool = False) -> float | None:
        """The log-likelihood (paths ending in the last state with ``final_state``), or None.

        In nats.

        None when the error bound exceeds :data:`REL_TOL` of the value read.
        """
        value = float(self.alpha[-1, -1] if final_state else self.alpha[-1].sum())
        if not value > 0.0 or self.error[-1] > REL_TOL * value:
            return None
        return float(np.log(value) + self.log_scale[-1])

    def exact(self) -> bool:
        """Whether every row's error bound is within :data:`REL_TOL` of its sum."""
        return bool(np.all(self.error <= REL_TOL * self.alpha.sum(axis=1)))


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
) -> ScaledForward | None:
    """The forward variables as alpha^ (T, S), log scales c (T,) and error bounds (T,).

    Args:
        startprob: pi (S,).
        transmat: A (S, S).
        log_emis: (T, S) log b_i(x_t).
        block: frames per banded solve.

    Returns:
        The scaled forward variables, or None when a frame has no finite log density or no
        reachable state can emit it.
    """
    n, s = log_emis.shape
    best = log_emis.max(axis=1)
    if not np.all(np.isfinite(best)):
        return None
    emis = np.exp(log_emis - best[:, None])  # b~, in [0, 1]
    i, j, a, kd = _band(transmat)
    ab = np.zeros((kd + 1, n * s), order="F")
    ab[0] = 1.0
    for ii, jj, aa in zip(i.tolist(), j.tolist(), a.tolist(), strict=True):
        # the coefficient of alpha_{t-1}(i) in the equation of alpha_t(j), t = 1 .. T-1
        ab[s + jj - ii, ii:(n - 1) * s:s] = -aa * emis[1:, jj]
    alpha, error = np.empty((n, s)), np.empty(n)
    log_c = np.cumsum(best)
    shift, carried, t0 = 0.0, 0.0, 0
    per_frame = 2 * s * s * UNDERFLOW
    with np.errstate(divide="ignore"):
        log_inject = np.log(startprob) + log_emis[0] - best[0]
    while t0 < n:
        top = float(log_inject.max())
        if not np.isfinite(top):
            return None  # no reachable state can emit the frame
        shift += top  # the block's first row scaled to a largest entry of 1
        with np.errstate(over="ignore"):  # an error far above the new row: inf, inexact
            start_error = (carried * np.exp(-top) if carried > 0 else 0.0) + s * UNDERFLOW
        t1 = min(n, t0 + block)
        rhs = np.zeros(((t1 - t0) * s, 1))
        rhs[:s, 0] = np.exp(log_inject - top)
        x, info = dtbtrs(ab[:, t0 * s:t1 * s], rhs, uplo="L", diag="U")
        if info != 0:
            return None
        part = x.reshape(t1 - t0, s)
        low = np.flatnonzero(~(part.sum(axis=1) >= TINY))
        if low.size and low[0] > 0:  # end the block before its first row out of range
            t1 = t0 + int(low[0])
            part = part[: t1 - t0]
        alpha[t0:t1] = part
        error[t0:t1] = start_error + per_frame * np.arange(1, t1 - t0 + 1)
        log_c[t0:t1] += shift
        if t1 < n:
            total = float(part[-1].sum())
            shift += np.log(total)
            with np.errstate(over="ignore"):
                carried = error[t1 - 1] / total
            with np.errstate(divide="ignore"):
                log_inject = np.log(transmat.T @ (part[-1] / total)) + log_emis[t1] - best[t1]
        t0 = t1
    return ScaledForward(alpha, log_c, error)


def scaled_log_likelihood(
    startprob: NDArray[np.float64], transmat: NDArray[np.float64], log_emis: NDArray[np.float64]
) -> float | None:
    """The log-likelihood log sum_j alpha_{T-1}(j) [nats] by :func:`scaled_forward`, or None."""
    out = scaled_forward(startprob, transmat, log_emis)
    return None if out is None else out.log_likelihood()


def scaled_posteriors(
    startprob: NDArray[np.float64], transmat: NDArray[np.float64], log_emis: NDArray[np.float64],
    final_state: bool = False,
) -> ScaledPosteriors | None:
    """gamma, sum_t xi_t and log p(X) of one sequence by scaled solves, or None (inexact).

    With ``final_state`` only the paths that end in the last state count (beta_{T-1} = e_S).

    Each time step's posteriors are normalised on their own, so the scales of alpha^ and of
    the backward variables need not match: gamma_t = alpha^_t beta^_t / (alpha^_t . beta^_t),
    xi_t = alpha^_t A v^_t+1 / (alpha^_t . A v^_t+1) with beta^_t = A v^_t+1.
    """
    forward = scaled_forward(startprob, transmat, log_emis)
    if forward is None or not forward.exact():
        return None
    alpha = forward.alpha
    ll = forward.log_likelihood(final_state)
    if ll is None:
        return None
    n, s = log_emis.shape
    end = np.eye(s)[-1] if final_state else np.ones(s)  # beta_{T-1}
    if n == 1:
        return ScaledPosteriors(alpha * end / (alpha * end).sum(), np.zeros_like(transmat), ll)
    backward = scaled_forward(end, transmat.T, log_emis[::-1])
    if backward is None or not backward.exact():
        return None
    v = backward.alpha[::-1]  # v^_t, t = 0 .. T-1
    beta = v[1:] @ transmat.T  # beta^_t = A v^_t+1, t = 0 .. T-2
    norm = np.einsum("ts,ts->t", alpha[:-1], beta)
    if not norm.min() >= TINY:
        return None
    gamma = np.empty_like(alpha)
    gamma[:-1] = alpha[:-1] * beta / norm[:, None]
    gamma[-1] = alpha[-1] * end / (alpha[-1] * end).sum()
    xi = transmat * ((alpha[:-1] / norm[:, None]).T @ v[1:])
    return ScaledPosteriors(gamma, xi, ll)

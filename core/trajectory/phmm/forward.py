"""PHMM emissions and the forward-backward recursions in log space (notation: the package doc).

The forward algorithm runs in log space: log alpha_t(j) = logsumexp_i (log alpha_{t-1}(i) +
log A_ij) + log b_j(x_t), exact for every state however unlikely (no underflow to zero); a
left-right A has two terms per state, combined by logaddexp.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidData
from core.numerics import logsumexp, safe_log

__all__ = ["backward_log", "forward_log", "gaussian_factors", "gaussian_log_emissions",
           "is_bidiagonal"]

_LOG_2PI = float(np.log(2.0 * np.pi))


def gaussian_factors(
    covars: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Inverse Cholesky factors L_i^-1 (S, D, D) and log-determinants log |Sigma_i| (S,).

    Raises:
        InvalidData: if a covariance is not positive definite.
    """
    try:
        chol = np.linalg.cholesky(covars)
    except np.linalg.LinAlgError:
        bad = [i for i in range(len(covars)) if np.any(np.linalg.eigvalsh(covars[i]) <= 0)]
        raise InvalidData(f"covariances of states {bad} are not positive definite") from None
    log_det = 2.0 * np.log(np.diagonal(chol, axis1=1, axis2=2)).sum(axis=1)
    return np.linalg.inv(chol), log_det


def gaussian_log_emissions(
    X: NDArray[np.float64],  # noqa: N803
    means: NDArray[np.float64],
    covars: NDArray[np.float64],
    factors: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
) -> NDArray[np.float64]:
    """Per-frame log densities log N(x_t; mu_i, Sigma_i), (T, S), by Cholesky factors.

    Args:
        X: (T, D) observations.
        means: (S, D).
        covars: (S, D, D) symmetric positive definite.
        factors: :func:`gaussian_factors` of ``covars``, when already at hand.

    Raises:
        InvalidData: if a covariance is not positive definite.
    """
    inv_chol, log_det = gaussian_factors(covars) if factors is None else factors
    z = np.matmul(X[None] - means[:, None], np.swapaxes(inv_chol, 1, 2))  # (S, T, D)
    maha = np.square(z).sum(axis=2).T  # (T, S)
    return -0.5 * (maha + log_det[None] + X.shape[1] * _LOG_2PI)


def forward_log(
    startprob: NDArray[np.float64], transmat: NDArray[np.float64], log_emis: NDArray[np.float64]
) -> tuple[NDArray[np.float64], float]:
    """The forward algorithm in log space.

    Args:
        startprob: pi (S,).
        transmat: A (S, S).
        log_emis: (T, S) log b_i(x_t).

    Returns:
        log alpha (T, S) and log p(X) = logsumexp(log alpha_{T-1}) [nats].
    """
    log_alpha = np.empty_like(log_emis)
    log_alpha[0] = safe_log(startprob) + log_emis[0]
    log_trans = safe_log(transmat)
    if is_bidiagonal(transmat):
        stay, move = np.diag(log_trans), np.diag(log_trans, 1)
        for t in range(1, log_emis.shape[0]):
            prev = log_alpha[t - 1]
            log_alpha[t, 0] = prev[0] + stay[0]
            log_alpha[t, 1:] = np.logaddexp(prev[1:] + stay[1:], prev[:-1] + move)
            log_alpha[t] += log_emis[t]
    else:
        for t in range(1, log_emis.shape[0]):
            log_alpha[t] = logsumexp(log_alpha[t - 1][:, None] + log_trans, axis=0) + log_emis[t]
    return log_alpha, float(logsumexp(log_alpha[-1]))


def backward_log(
    transmat: NDArray[np.float64], log_emis: NDArray[np.float64], final_state: bool = False
) -> NDArray[np.float64]:
    """The backward algorithm in log space: log beta (T, S).

    log beta_{T-1} = 0, or with ``final_state`` 0 for the last state and -inf for the others
    (only paths that end in the last state count).
    """
    log_beta = np.zeros_like(log_emis)
    if final_state:
        log_beta[-1, :-1] = -np.inf
    log_trans = safe_log(transmat)
    bidiagonal = is_bidiagonal(transmat)
    stay, move = np.diag(log_trans), np.diag(log_trans, 1)
    for t in range(log_emis.shape[0] - 2, -1, -1):
        v = log_emis[t + 1] + log_beta[t + 1]
        if bidiagonal:
            log_beta[t, -1] = stay[-1] + v[-1]
            log_beta[t, :-1] = np.logaddexp(stay[:-1] + v[:-1], move + v[1:])
        else:
            log_beta[t] = logsumexp(log_trans + v[None], axis=1)
    return log_beta


def is_bidiagonal(transmat: NDArray[np.float64]) -> bool:
    """Whether A only stays or moves one state on (the left-right structure)."""
    upper = np.eye(transmat.shape[0], dtype=bool) | np.eye(transmat.shape[0], k=1, dtype=bool)
    return bool(np.all(transmat[~upper] == 0.0))

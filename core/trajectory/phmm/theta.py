"""Estimating theta of one sequence by EM, as Wilson & Bobick do.

With the state posteriors gamma fixed, the expected log-likelihood is quadratic in theta and its
maximiser is

    theta = (sum gamma_ti W_i^T Sigma_i^-1 W_i)^-1 sum gamma_ti W_i^T Sigma_i^-1 (x_t - b_i),

sums over t and i. The matrix I = sum gamma W^T Sigma^-1 W is singular in the directions of
theta no state depends on (a coordinate of the object position that never varied in training,
so W learned nothing about it). With a ``center`` (e.g. the training thetas' mean), the step
solves (I + r I_P) theta = h + r center instead, r = :data:`CENTER_RIDGE` times the largest
eigenvalue of I: directions the sequence informs move by a relative 1e-6 at most, the others
stay at the center instead of running off.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidParameter, ShapeMismatch
from core.trajectory.phmm.model import (
    PHMM,
    check_sequence,
    check_theta,
    posteriors,
    uniform_alignment,
)

__all__ = ["CENTER_RIDGE", "ThetaEstimate", "estimate_theta"]

CENTER_RIDGE = 1e-6
"""The pull towards ``center``, relative to the largest eigenvalue of the information."""


@dataclass(frozen=True)
class ThetaEstimate:
    """theta estimated from one sequence by EM (:func:`estimate_theta`).

    Attributes:
        theta: (P,) the estimate.
        log_likelihood: log p(X | theta) [nats] (of the paths ending in the last state with
            ``final_state``).
        information: (P, P) sum gamma W^T Sigma^-1 W at the estimate (observed information of
            the complete data; its inverse approximates the estimate's covariance).
        n_iter: EM iterations run.
    """

    theta: NDArray[np.float64]
    log_likelihood: float
    information: NDArray[np.float64]
    n_iter: int


def _theta_step(
    model: PHMM, X: NDArray[np.float64], gamma: NDArray[np.float64],  # noqa: N803
    center: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The theta maximising the expected log-likelihood for fixed gamma (module docstring)."""
    prec_w = np.linalg.solve(model.covars, model.W)  # Sigma^-1 W, (S, D, P)
    occ = gamma.sum(axis=0)
    info = np.einsum("s,sdp,sdq->pq", occ, model.W, prec_w)
    resid = gamma.T @ X - occ[:, None] * model.b  # sum_t gamma_ti (x_t - b_i), (S, D)
    rhs = np.einsum("sdp,sd->p", prec_w, resid)
    if center is None:
        return np.linalg.solve(info, rhs), info
    ridge = CENTER_RIDGE * max(float(np.linalg.eigvalsh(info).max()), 1e-300)
    return np.linalg.solve(info + ridge * np.eye(info.shape[0]), rhs + ridge * center), info


def estimate_theta(
    model: PHMM,
    X: ArrayLike,  # noqa: N803
    starts: ArrayLike | None = None,
    n_iter: int = 50,
    tol: float = 1e-6,
    center: ArrayLike | None = None,
    final_state: bool = False,
) -> ThetaEstimate:
    """Estimate theta of one sequence by EM (Wilson & Bobick), keeping the best of several starts.

    EM on theta finds a local maximum. Two runs: one from the equal-split alignment (theta from
    aligning the sequence's S equal parts with the S states), one from the candidate in
    ``starts`` with the highest likelihood (a screen by one forward pass each, e.g. over the
    training thetas); the run with the higher log-likelihood is returned.

    Args:
        model: a trained PHMM with P >= 1.
        X: (T, D) the sequence.
        starts: optional (K, P) candidate initial thetas.
        n_iter: most EM iterations per start.
        tol: stop a run when the log-likelihood gains less than this [nats].
        center: (P,) where theta stays in the directions the sequence does not inform
            (module docstring); None: no pull (a singular information is then an error).
        final_state: count only the paths that end in the last state (a left-right model
            scored with that end condition): the posteriors and the likelihood maximised are
            those of such paths.

    Raises:
        InvalidParameter: if P = 0 or W carries no information on theta (singular matrix).
    """
    x = check_sequence(X, model.n_dims)
    if model.n_params < 1:
        raise InvalidParameter("the model has no parameter to estimate (P = 0)")
    mid = None if center is None else check_theta(center, model.n_params)
    try:
        first, _ = _theta_step(model, x, uniform_alignment(x.shape[0], model.n_states), mid)
        initial = [first]
        if starts is not None:
            extra = np.asarray(starts, dtype=np.float64)
            if extra.ndim != 2 or extra.shape[1] != model.n_params:
                raise ShapeMismatch(
                    f"starts must have shape (K, {model.n_params}), got {extra.shape}"
                )
            screen = [model.log_likelihood(x, check_theta(th, model.n_params), final_state)
                      for th in extra]
            initial.append(extra[int(np.argmax(screen))])
        runs = [_theta_em(model, x, th, n_iter, tol, mid, final_state) for th in initial]
    except np.linalg.LinAlgError:
        raise InvalidParameter("W carries no information on theta: singular matrix") from None
    return max(runs, key=lambda r: r.log_likelihood)


def _theta_em(
    model: PHMM, x: NDArray[np.float64], theta: NDArray[np.float64], n_iter: int, tol: float,
    center: NDArray[np.float64] | None, final_state: bool,
) -> ThetaEstimate:
    """One EM run on theta: posteriors at theta, then the closed-form theta step."""
    ll_prev, n_done, info = -np.inf, 0, np.zeros((model.n_params, model.n_params))
    while n_done < n_iter:
        n_done += 1
        gamma, _, ll = posteriors(model, x, theta, final_state)
        new_theta, info = _theta_step(model, x, gamma, center)
        if ll - ll_prev < tol:
            break
        ll_prev, theta = ll, new_theta
    return ThetaEstimate(theta, model.log_likelihood(x, theta, final_state), info, n_done)


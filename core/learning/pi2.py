"""PI2 (Theodorou, Buchli & Schaal 2010) as used in Algorithm 1 of the thesis (Sec. 3.2).

Two changes from the original, both from the thesis:

1. No control-cost term in S: S_k(n) = r_k(N + 1) + sum_{j=n}^{N} r_k(j). A task that wants
   to penalise the parameters puts that into its own per-step cost (the via-point task does).
2. The update runs over the N_b best trials of the whole history, and each trial's exploration
   is measured from the *current* policy, eps_k = theta_k - theta_i. Past trials are reused.

Temperature: at every step n the costs are normalised over the K trials,
P_k(n) proportional to exp(-h (S_k(n) - min_k S(n)) / (max_k S(n) - min_k S(n))), with h = 10 as in
Theodorou et al. 2010. When all S_k(n) are equal the weights are uniform, 1/K.

Update (INDEX.md, "PI2 as used here"):
    M(n) = Psi(n) Psi(n)^T / (Psi(n)^T Psi(n))
    dtheta_n = sum_k P_k(n) M(n) (theta_k - theta_i)
    dtheta_j = sum_n (N + 1 - n) Psi_j(n) dtheta_{n,j} / sum_n (N + 1 - n) Psi_j(n)
    theta_{i+1} = theta_i + dtheta
Each of the D parameter groups (rows of theta) is projected with the same M(n).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.errors import InvalidParameter, ShapeMismatch
from core.learning.protocols import (
    best_trials,
    check_costs,
    check_psi,
    check_theta,
    sum_to_go,
    total_cost,
)

__all__ = ["PI2", "cost_to_go", "pi2_probabilities", "pi2_update"]


def cost_to_go(costs: np.ndarray) -> np.ndarray:
    """S_k(n) = r_k(N + 1) + sum_{j=n}^{N} r_k(j), without a control-cost term.

    Args:
        costs: (K, N + 1) per-step costs, terminal cost last.

    Returns:
        (K, N) cost-to-go at each of the N steps.
    """
    return sum_to_go(costs)


def pi2_probabilities(costs: np.ndarray, h: float = 10.0) -> np.ndarray:
    """Per-step trial weights P_k(n) of PI2 with the min-max normalised temperature.

    Args:
        costs: (K, N + 1) per-step costs, terminal cost last.
        h: sharpness of exp(-h (S - min S) / (max S - min S)), dimensionless (> 0).

    Returns:
        (K, N) weights, each column summing to 1 (uniform where all S_k(n) are equal).

    Raises:
        InvalidParameter: if ``h`` is not positive.
    """
    if not h > 0:
        raise InvalidParameter(f"h must be > 0, got {h}")
    s = cost_to_go(costs)
    lo = np.min(s, axis=0, keepdims=True)
    span = np.max(s, axis=0, keepdims=True) - lo
    scaled = np.divide(s - lo, span, out=np.zeros_like(s), where=span > 0)
    e = np.exp(-h * scaled)
    return e / np.sum(e, axis=0, keepdims=True)


def pi2_update(
    theta: np.ndarray,
    thetas: np.ndarray,
    costs: np.ndarray,
    psi: np.ndarray,
    h: float = 10.0,
) -> np.ndarray:
    """One PI2 parameter update from K trials, measured from the current policy.

    Args:
        theta: (D, M) current policy theta_i.
        thetas: (K, D, M) parameters of the trials used for the update (e.g. the N_b best).
        costs: (K, N + 1) their per-step costs, terminal cost last.
        psi: (N, M) basis activations Psi(n).
        h: temperature sharpness (see :func:`pi2_probabilities`).

    Returns:
        (D, M) the updated policy theta_{i+1}.

    Raises:
        ShapeMismatch: if the shapes disagree.
    """
    theta = check_theta(theta)
    trials = np.asarray(thetas, dtype=float)
    if trials.ndim != 3 or trials.shape[1:] != theta.shape:
        raise ShapeMismatch(f"thetas must have shape (K, *{theta.shape}), got {trials.shape}")
    psi = check_psi(psi, theta.shape[1])
    n = psi.shape[0]
    costs = check_costs(costs, trials.shape[0], n)
    p = pi2_probabilities(costs, h)  # (K, N)
    eps = trials - theta  # (K, D, M)
    norm2 = np.sum(psi * psi, axis=1)  # (N,)
    proj = np.einsum("nm,kdm->knd", psi, eps) / norm2[None, :, None]  # (K, N, D)
    coef = np.einsum("kn,knd->nd", p, proj)  # (N, D): dtheta_n = coef[n, d] * psi[n]
    w = (n - np.arange(n)).astype(float)[:, None] * psi  # (N, M): (N + 1 - n) Psi_j(n)
    dtheta = np.einsum("nd,nm->dm", coef, w * psi) / np.sum(w, axis=0)[None, :]
    return theta + dtheta


@dataclass(frozen=True)
class PI2:
    """PI2 with reuse of the N_b best past trials (Algorithm 1).

    Attributes:
        n_best: N_b, how many of the best trials of the whole history enter an update.
        h: temperature sharpness, 10 as in Theodorou et al. 2010.
    """

    n_best: int = 10
    h: float = 10.0

    def __post_init__(self) -> None:
        if self.n_best < 1:
            raise InvalidParameter(f"n_best must be >= 1, got {self.n_best}")
        if not self.h > 0:
            raise InvalidParameter(f"h must be > 0, got {self.h}")

    def update(
        self, theta: np.ndarray, thetas: np.ndarray, costs: np.ndarray, psi: np.ndarray
    ) -> np.ndarray:
        """Update ``theta`` from the N_b best of all past trials.

        Args:
            theta: (D, M) current policy.
            thetas: (H, D, M) every past trial's parameters.
            costs: (H, N + 1) their per-step costs.
            psi: (N, M) basis activations.

        Returns:
            (D, M) the new policy.
        """
        keep = best_trials(total_cost(costs), self.n_best)
        return pi2_update(theta, np.asarray(thetas)[keep], np.asarray(costs)[keep], psi, self.h)

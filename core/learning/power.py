"""PoWER (Kober & Peters 2009) with per-step rewards and importance sampling of the best trials.

The extended formulation (thesis Sec. 3.2.3, ref. [120]) credits each step with the reward to
go, Q_k(n) = sum_{s=n}^{N+1} r_k(s) (terminal reward included), and weights the exploration
eps_k = theta_k - theta_i of each trial k by it:

    theta_{i+1} = theta_i + [sum_k sum_n W(n) Q_k(n)]^{-1} [sum_k sum_n W(n) eps_k Q_k(n)],
    W(n) = Psi(n) Psi(n)^T / (Psi(n)^T Sigma Psi(n)).

With isotropic exploration Sigma = sigma^2 I, which we assume, sigma^2 cancels and W(n) is the
projection M(n) of PI2. The update is applied to each of the D parameter groups with the same
W(n). Importance sampling: only the N_b trials of the whole history with the highest total
reward enter the update. PoWER maximises reward, which must be non-negative: Eq. (75) gives
one way to make such rewards from a constraint signal (:func:`indicator_reward`).

When every one of the N_b best trials has reward 0 (each of them failed, e.g. a transfer that
already leaves its support), the update is undetermined: :meth:`PoWER.step` then keeps the
policy and says so in its :class:`PowerStep`, instead of raising.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.errors import InvalidData, InvalidParameter, ShapeMismatch
from core.learning.protocols import (
    best_trials,
    check_costs,
    check_psi,
    check_theta,
    sum_to_go,
    total_cost,
)

__all__ = ["PoWER", "PowerStep", "reward_to_go", "power_update", "indicator_reward"]


def reward_to_go(rewards: np.ndarray) -> np.ndarray:
    """Q_k(n) = sum_{s=n}^{N+1} r_k(s), the terminal reward included.

    Args:
        rewards: (K, N + 1) per-step rewards, terminal reward last.

    Returns:
        (K, N) reward to go at each of the N steps.
    """
    return sum_to_go(rewards)


def indicator_reward(b: np.ndarray, gamma: float = 1.0) -> np.ndarray:
    """Eq. (75): r(n) = 0 where the constraint is violated (b > 0), gamma where b <= 0.

    Args:
        b: (...) constraint-violation signal b(x_n) (task units; > 0 means violated).
        gamma: reward of a step that keeps the constraint (> 0).

    Raises:
        InvalidParameter: if ``gamma`` is not positive.
    """
    if not gamma > 0:
        raise InvalidParameter(f"gamma must be > 0, got {gamma}")
    return np.where(np.asarray(b, dtype=float) > 0, 0.0, gamma)


def power_update(
    theta: np.ndarray, thetas: np.ndarray, rewards: np.ndarray, psi: np.ndarray
) -> np.ndarray:
    """One PoWER update from K trials with per-step rewards.

    Args:
        theta: (D, M) current policy theta_i.
        thetas: (K, D, M) parameters of the trials used (e.g. the N_b best).
        rewards: (K, N + 1) their per-step rewards (>= 0), terminal reward last.
        psi: (N, M) basis activations Psi(n).

    Returns:
        (D, M) the updated policy.

    Raises:
        ShapeMismatch: if the shapes disagree.
        InvalidData: if a reward is negative, or the rewards are too few to fix the update
            (the weighted sum of W(n) is singular, e.g. all rewards zero).
    """
    theta = check_theta(theta)
    trials = np.asarray(thetas, dtype=float)
    if trials.ndim != 3 or trials.shape[1:] != theta.shape:
        raise ShapeMismatch(f"thetas must have shape (K, *{theta.shape}), got {trials.shape}")
    psi = check_psi(psi, theta.shape[1])
    rewards = check_costs(rewards, trials.shape[0], psi.shape[0])
    if np.any(rewards < 0):
        raise InvalidData(f"PoWER needs rewards >= 0, got a minimum of {rewards.min():.6g}")
    q = reward_to_go(rewards)  # (K, N)
    w = psi[:, :, None] * psi[:, None, :] / np.sum(psi * psi, axis=1)[:, None, None]  # (N, M, M)
    a = np.einsum("n,nij->ij", np.sum(q, axis=0), w)
    b = np.einsum("kn,nij,kdj->di", q, w, trials - theta)
    if np.linalg.cond(a) > 1e12:
        raise InvalidData(
            "PoWER update is undetermined: the reward-weighted basis matrix is singular"
            f" (condition number {np.linalg.cond(a):.3g}); are all rewards zero?"
        )
    return theta + np.linalg.solve(a, b.T).T


@dataclass(frozen=True)
class PoWER:
    """PoWER with importance sampling of the N_b best past trials.

    Attributes:
        n_best: N_b, how many trials of the whole history (highest total reward) are used.
    """

    n_best: int = 10

    def __post_init__(self) -> None:
        if self.n_best < 1:
            raise InvalidParameter(f"n_best must be >= 1, got {self.n_best}")

    def step(
        self, theta: np.ndarray, thetas: np.ndarray, rewards: np.ndarray, psi: np.ndarray
    ) -> PowerStep:
        """Update ``theta`` from the N_b most rewarded of all past trials, or keep it.

        Args:
            theta: (D, M) current policy.
            thetas: (H, D, M) every past trial's parameters.
            rewards: (H, N + 1) their per-step rewards (>= 0).
            psi: (N, M) basis activations.

        Returns:
            The new policy; when every one of the N_b best trials has reward 0 the policy is
            ``theta`` unchanged, ``updated`` is False and ``message`` says why.

        Raises:
            ShapeMismatch, InvalidData: as :func:`power_update` (a negative reward, shapes).
        """
        r = np.asarray(rewards, dtype=float)
        keep = best_trials(-total_cost(r), self.n_best)
        if r.ndim == 2 and len(keep) and not np.any(r[keep]):
            kept = check_theta(theta).copy()
            check_costs(r, r.shape[0], r.shape[1] - 1)
            return PowerStep(kept, False, f"all {len(keep)} best trials have reward 0: no "
                             "update is determined, the policy is kept")
        return PowerStep(power_update(theta, np.asarray(thetas)[keep], r[keep], psi), True, "")

    def update(
        self, theta: np.ndarray, thetas: np.ndarray, rewards: np.ndarray, psi: np.ndarray
    ) -> np.ndarray:
        """:meth:`step`'s new policy (D, M) alone (``theta`` itself if all rewards are 0)."""
        return self.step(theta, thetas, rewards, psi).theta


@dataclass(frozen=True)
class PowerStep:
    """The outcome of one :meth:`PoWER.step`.

    Attributes:
        theta: (D, M) the policy after the step.
        updated: whether PoWER changed it (False when all the trials it uses have reward 0).
        message: why it was kept ("" when updated).
    """

    theta: np.ndarray
    updated: bool
    message: str

"""What a learner sees: a parameter array, basis activations per step, and per-step costs.

A learner (PI2, PoWER, Algorithm 1) never sees a DMP or a MuJoCo model. A task hands it a
:class:`PolicySearchProblem`:

- ``theta0`` (D, M): the initial policy. D independent groups (e.g. one per joint) of M
  parameters each, all sharing the same basis: row d holds the weights of DOF d.
- ``psi`` (N, M): basis activations Psi(n) at the N time steps of a trial (for a DMP, the
  normalised kernels, optionally times the phase x). Every group uses the same activations.
- ``rollout``: a function from K parameter arrays (K, D, M) to costs (K, N + 1): columns
  ``0 .. N-1`` are the intermediate costs r(n), column ``N`` is the terminal cost r(N + 1).

The total cost of a trial is C = sum_{n=1}^{N+1} r(n) (Algorithm 1).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from core.errors import InvalidData, InvalidParameter, ShapeMismatch

__all__ = [
    "Rollout",
    "PolicySearchProblem",
    "check_theta",
    "check_psi",
    "check_costs",
    "total_cost",
    "sum_to_go",
    "best_trials",
]

Rollout = Callable[[np.ndarray], np.ndarray]
"""Batched trial: thetas (K, D, M) -> costs (K, N + 1), terminal cost in the last column."""


def check_theta(theta: np.ndarray, name: str = "theta") -> np.ndarray:
    """Return ``theta`` as a finite float array of shape (D, M).

    Raises:
        ShapeMismatch: if it is not two-dimensional or empty.
        InvalidData: if it holds NaN or inf.
    """
    arr = np.asarray(theta, dtype=float)
    if arr.ndim != 2 or arr.size == 0:
        raise ShapeMismatch(f"{name} must have shape (D, M) with D, M >= 1, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidData(f"{name} must be finite, got NaN or inf")
    return arr


def check_psi(psi: np.ndarray, n_params: int) -> np.ndarray:
    """Return basis activations ``psi`` (N, M) checked against M = ``n_params``.

    Raises:
        ShapeMismatch: if the shape is not (N, n_params).
        InvalidData: if an activation is negative or non-finite, or a row or column is all
            zero.
    """
    arr = np.asarray(psi, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != n_params or arr.shape[0] == 0:
        raise ShapeMismatch(f"psi must have shape (N, {n_params}), got {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise InvalidData("psi must be finite and non-negative")
    if np.any(np.sum(arr, axis=1) <= 0):
        bad = int(np.flatnonzero(np.sum(arr, axis=1) <= 0)[0])
        raise InvalidData(f"psi row {bad} is all zero; every step needs an active basis")
    if np.any(np.sum(arr, axis=0) <= 0):
        bad = int(np.flatnonzero(np.sum(arr, axis=0) <= 0)[0])
        raise InvalidData(f"psi column {bad} is all zero; every parameter needs an active step")
    return arr


def check_costs(costs: np.ndarray, n_trials: int, n_steps: int) -> np.ndarray:
    """Return per-step costs (K, N + 1) checked against K = ``n_trials``, N = ``n_steps``.

    Raises:
        ShapeMismatch: if the shape is not (n_trials, n_steps + 1).
        InvalidData: if a cost is NaN or inf.
    """
    arr = np.asarray(costs, dtype=float)
    if arr.shape != (n_trials, n_steps + 1):
        raise ShapeMismatch(
            f"costs must have shape (K, N + 1) = ({n_trials}, {n_steps + 1}), got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise InvalidData("costs must be finite, got NaN or inf")
    return arr


def total_cost(costs: np.ndarray) -> np.ndarray:
    """Total cost C = sum_{n=1}^{N+1} r(n) of each trial (Algorithm 1).

    Args:
        costs: (K, N + 1) per-step costs, terminal cost last.

    Returns:
        (K,) total costs.
    """
    return np.sum(np.asarray(costs, dtype=float), axis=-1)


def sum_to_go(values: np.ndarray) -> np.ndarray:
    """sum_{j=n}^{N+1} v_k(j) at each of the N steps, the terminal value included.

    The cost-to-go of PI2 and the reward-to-go of PoWER.

    Args:
        values: (K, N + 1) per-step costs or rewards, terminal value last.

    Returns:
        (K, N) the sum from each step to the end.
    """
    v = np.asarray(values, dtype=float)
    return np.cumsum(v[:, -2::-1], axis=1)[:, ::-1] + v[:, -1:]


def best_trials(totals: np.ndarray, n_best: int) -> np.ndarray:
    """Indices of the ``n_best`` lowest total costs, best first (ties keep history order).

    Args:
        totals: (H,) total costs of every past trial.
        n_best: N_b, how many to keep; at most H are returned.

    Raises:
        InvalidParameter: if ``n_best`` < 1.
    """
    if n_best < 1:
        raise InvalidParameter(f"n_best must be >= 1, got {n_best}")
    order = np.argsort(np.asarray(totals, dtype=float), kind="stable")
    return order[:n_best]


@dataclass(frozen=True)
class PolicySearchProblem:
    """A policy search task as a learner sees it.

    Attributes:
        theta0: (D, M) initial policy theta_1.
        psi: (N, M) basis activations Psi(n) per time step, shared by the D groups.
        rollout: batched trial function, thetas (K, D, M) -> costs (K, N + 1).
    """

    theta0: np.ndarray
    psi: np.ndarray
    rollout: Rollout

    def __post_init__(self) -> None:
        theta = check_theta(self.theta0, "theta0")
        object.__setattr__(self, "theta0", theta)
        object.__setattr__(self, "psi", check_psi(self.psi, theta.shape[1]))

    @property
    def n_steps(self) -> int:
        """N, the number of intermediate cost steps of a trial."""
        return int(self.psi.shape[0])

    def evaluate(self, thetas: np.ndarray) -> np.ndarray:
        """Run K trials and return their checked per-step costs (K, N + 1).

        Args:
            thetas: (K, D, M) parameter arrays.

        Raises:
            ShapeMismatch: if ``thetas`` or the returned costs have the wrong shape.
        """
        arr = np.asarray(thetas, dtype=float)
        if arr.ndim != 3 or arr.shape[1:] != self.theta0.shape:
            raise ShapeMismatch(
                f"thetas must have shape (K, {self.theta0.shape[0]}, {self.theta0.shape[1]}),"
                f" got {arr.shape}"
            )
        return check_costs(self.rollout(arr), arr.shape[0], self.n_steps)

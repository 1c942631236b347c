"""Fixtures of the learner tests: a small quadratic policy search problem."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from core.learning import PolicySearchProblem

N_STEPS = 20
N_BASIS = 4
N_GROUPS = 2


def gaussian_psi(n_steps: int = N_STEPS, n_basis: int = N_BASIS) -> np.ndarray:
    """Normalised Gaussian activations (N, M) spread over the steps."""
    t = np.linspace(0.0, 1.0, n_steps)[:, None]
    c = np.linspace(0.0, 1.0, n_basis)[None, :]
    g = np.exp(-0.5 * ((t - c) / (0.6 / n_basis)) ** 2)
    return g / g.sum(axis=1, keepdims=True)


def target() -> np.ndarray:
    return np.array([[1.0, -0.5, 2.0, 0.3], [-1.0, 0.7, 0.0, 1.5]])


def tracking_costs(thetas: np.ndarray, psi: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """r(n) = sum_d (Psi(n) . (theta_d - goal_d))^2, terminal cost 0: (K, N + 1)."""
    y = np.einsum("nm,kdm->knd", psi, thetas - goal)
    step = np.sum(y**2, axis=2)
    return np.concatenate([step, np.zeros((len(thetas), 1))], axis=1)


def quadratic_problem() -> PolicySearchProblem:
    psi = gaussian_psi()
    goal = target()
    return PolicySearchProblem(
        theta0=np.zeros_like(goal), psi=psi, rollout=lambda th: tracking_costs(th, psi, goal)
    )


@pytest.fixture
def quad() -> SimpleNamespace:
    """The quadratic problem's helpers: gaussian_psi, target, tracking_costs, quadratic_problem."""
    return SimpleNamespace(
        gaussian_psi=gaussian_psi,
        target=target,
        tracking_costs=tracking_costs,
        quadratic_problem=quadratic_problem,
    )

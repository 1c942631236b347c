"""PI2 with reuse of the best past trials (Algorithm 1)."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidParameter, ShapeMismatch
from core.learning import PI2, cost_to_go, pi2_probabilities, pi2_update, total_cost


def _reference_update(theta, thetas, costs, psi, h):
    """The PI2 update written out loop by loop from INDEX.md (slow, independent)."""
    k_trials, n = len(thetas), psi.shape[0]
    s = np.array([[costs[k, n] + costs[k, j:n].sum() for j in range(n)] for k in range(k_trials)])
    dtheta_n = np.zeros((n, *theta.shape))
    for j in range(n):
        col = s[:, j]
        span = col.max() - col.min()
        e = np.exp(-h * (col - col.min()) / span) if span > 0 else np.ones(k_trials)
        p = e / e.sum()
        m = np.outer(psi[j], psi[j]) / (psi[j] @ psi[j])
        for k in range(k_trials):
            for d in range(theta.shape[0]):
                dtheta_n[j, d] += p[k] * m @ (thetas[k, d] - theta[d])
    out = theta.copy()
    for d in range(theta.shape[0]):
        for m_ in range(theta.shape[1]):
            w = np.array([(n - j) * psi[j, m_] for j in range(n)])
            out[d, m_] += np.sum(w * dtheta_n[:, d, m_]) / np.sum(w)
    return out


def test_update_matches_loop_reference(quad):
    rng = np.random.default_rng(1)
    psi = quad.gaussian_psi()
    theta = rng.normal(size=(2, psi.shape[1]))
    thetas = theta + rng.normal(size=(7, *theta.shape))
    costs = rng.uniform(0.0, 3.0, size=(7, psi.shape[0] + 1))
    fast = pi2_update(theta, thetas, costs, psi, h=10.0)
    np.testing.assert_allclose(fast, _reference_update(theta, thetas, costs, psi, 10.0), atol=1e-12)


def test_cost_to_go_includes_terminal_and_later_steps():
    costs = np.array([[1.0, 2.0, 3.0, 10.0]])
    np.testing.assert_array_equal(cost_to_go(costs), [[16.0, 15.0, 13.0]])


def test_probabilities_sum_to_one_and_favour_low_cost():
    rng = np.random.default_rng(2)
    costs = rng.uniform(size=(5, 9))
    p = pi2_probabilities(costs)
    np.testing.assert_allclose(p.sum(axis=0), 1.0)
    s = cost_to_go(costs)
    assert np.all(np.argmax(p, axis=0) == np.argmin(s, axis=0))


def test_equal_costs_leave_theta_at_the_exploration_average(quad):
    rng = np.random.default_rng(3)
    psi = quad.gaussian_psi()
    theta = rng.normal(size=(2, psi.shape[1]))
    eps = rng.normal(size=(4, *theta.shape))
    thetas = theta + np.concatenate([eps, -eps])  # antithetic: exploration averages to 0
    costs = np.ones((8, psi.shape[0] + 1))
    np.testing.assert_allclose(pi2_update(theta, thetas, costs, psi), theta, atol=1e-12)
    # and in general the update is the one of the mean trial
    lopsided = theta + rng.normal(size=(5, *theta.shape))
    same = np.ones((5, psi.shape[0] + 1))
    np.testing.assert_allclose(
        pi2_update(theta, lopsided, same, psi),
        pi2_update(theta, lopsided.mean(axis=0)[None], same[:1], psi),
        atol=1e-12,
    )


def test_single_basis_single_trial_moves_to_that_trial():
    psi = np.ones((6, 1))
    theta = np.array([[0.0], [1.0]])
    trial = np.array([[[2.0], [-1.0]]])
    new = pi2_update(theta, trial, np.zeros((1, 7)), psi)
    np.testing.assert_allclose(new, trial[0])


def test_pi2_lowers_the_cost_of_a_quadratic_problem(quad):
    problem = quad.quadratic_problem()
    rng = np.random.default_rng(4)
    learner = PI2(n_best=10)
    theta = problem.theta0
    all_thetas, all_costs = [], []
    first = float(total_cost(problem.evaluate(theta[None]))[0])
    for _ in range(40):
        trials = theta + 0.5 * rng.standard_normal((10, *theta.shape))
        all_thetas.extend(trials)
        all_costs.extend(problem.evaluate(trials))
        theta = learner.update(theta, np.stack(all_thetas), np.stack(all_costs), problem.psi)
    last = float(total_cost(problem.evaluate(theta[None]))[0])
    assert last < 0.05 * first
    # it approached the known optimum
    goal = quad.target()
    assert np.linalg.norm(theta - goal) < 0.2 * np.linalg.norm(problem.theta0 - goal)


def test_reuse_selects_the_best_trials_of_the_history(quad):
    psi = quad.gaussian_psi()
    goal = quad.target()
    rng = np.random.default_rng(5)
    theta = np.zeros_like(goal)
    thetas = theta + rng.normal(size=(12, *goal.shape))
    costs = quad.tracking_costs(thetas, psi, goal)
    keep = np.argsort(total_cost(costs))[:4]
    np.testing.assert_allclose(
        PI2(n_best=4).update(theta, thetas, costs, psi),
        pi2_update(theta, thetas[keep], costs[keep], psi),
    )


def test_bad_arguments_are_rejected(quad):
    psi = quad.gaussian_psi()
    with pytest.raises(InvalidParameter, match="n_best"):
        PI2(n_best=0)
    with pytest.raises(InvalidParameter, match="h must"):
        pi2_probabilities(np.zeros((2, 3)), h=0.0)
    with pytest.raises(ShapeMismatch, match="costs"):
        pi2_update(np.zeros((2, 4)), np.zeros((3, 2, 4)), np.zeros((3, 5)), psi)

"""PoWER with per-step rewards and importance sampling."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidData, InvalidParameter
from core.learning import PoWER, indicator_reward, power_update, reward_to_go, total_cost


def _rewards(quad, thetas, psi, goal):
    """Positive per-step rewards exp(-cost) of the tracking problem, terminal reward 0."""
    c = quad.tracking_costs(thetas, psi, goal)
    r = np.exp(-c)
    r[:, -1] = 0.0
    return r


def _reference_update(theta, thetas, rewards, psi):
    n = psi.shape[0]
    q = np.array([[rewards[k, j:].sum() for j in range(n)] for k in range(len(thetas))])
    out = theta.copy()
    for d in range(theta.shape[0]):
        a = np.zeros((psi.shape[1],) * 2)
        b = np.zeros(psi.shape[1])
        for j in range(n):
            w = np.outer(psi[j], psi[j]) / (psi[j] @ psi[j])
            for k in range(len(thetas)):
                a += w * q[k, j]
                b += w @ (thetas[k, d] - theta[d]) * q[k, j]
        out[d] += np.linalg.solve(a, b)
    return out


def test_update_matches_loop_reference(quad):
    rng = np.random.default_rng(1)
    psi = quad.gaussian_psi()
    theta = rng.normal(size=(2, psi.shape[1]))
    thetas = theta + rng.normal(size=(6, *theta.shape))
    rewards = rng.uniform(0.1, 1.0, size=(6, psi.shape[0] + 1))
    np.testing.assert_allclose(
        power_update(theta, thetas, rewards, psi),
        _reference_update(theta, thetas, rewards, psi),
        atol=1e-10,
    )


def test_reward_to_go_counts_the_terminal_reward():
    np.testing.assert_array_equal(reward_to_go(np.array([[1.0, 2.0, 5.0]])), [[8.0, 7.0]])


def test_single_trial_update_moves_to_it(quad):
    psi = quad.gaussian_psi()
    theta = np.zeros((2, psi.shape[1]))
    trial = np.ones((1, *theta.shape))
    new = power_update(theta, trial, np.ones((1, psi.shape[0] + 1)), psi)
    np.testing.assert_allclose(new, trial[0], atol=1e-12)


def test_power_lowers_the_cost_of_a_quadratic_problem(quad):
    psi = quad.gaussian_psi()
    goal = quad.target()
    rng = np.random.default_rng(7)
    learner = PoWER(n_best=10)
    theta = np.zeros_like(goal)
    hist_t, hist_r = [], []
    first = float(total_cost(quad.tracking_costs(theta[None], psi, goal))[0])
    for _ in range(40):
        trials = theta + 0.5 * rng.standard_normal((10, *theta.shape))
        hist_t.extend(trials)
        hist_r.extend(_rewards(quad, trials, psi, goal))
        theta = learner.update(theta, np.stack(hist_t), np.stack(hist_r), psi)
    last = float(total_cost(quad.tracking_costs(theta[None], psi, goal))[0])
    assert last < 0.05 * first


def test_indicator_reward_eq75():
    np.testing.assert_array_equal(indicator_reward(np.array([-1.0, 0.0, 0.2]), 3.0), [3, 3, 0])
    with pytest.raises(InvalidParameter, match="gamma"):
        indicator_reward(np.zeros(2), 0.0)


def test_negative_or_all_zero_rewards_are_rejected(quad):
    psi = quad.gaussian_psi()
    theta = np.zeros((2, psi.shape[1]))
    trials = np.ones((2, *theta.shape))
    with pytest.raises(InvalidData, match="rewards >= 0"):
        power_update(theta, trials, -np.ones((2, psi.shape[0] + 1)), psi)
    with pytest.raises(InvalidData, match="singular"):
        power_update(theta, trials, np.zeros((2, psi.shape[0] + 1)), psi)


def test_all_zero_rewards_keep_the_policy_and_say_so(quad):
    psi = quad.gaussian_psi()
    rng = np.random.default_rng(3)
    theta = rng.normal(size=(2, psi.shape[1]))
    trials = theta + rng.normal(size=(5, *theta.shape))
    zero = np.zeros((5, psi.shape[0] + 1))
    step = PoWER(n_best=3).step(theta, trials, zero, psi)
    assert not step.updated
    assert "reward 0" in step.message and "kept" in step.message
    np.testing.assert_array_equal(step.theta, theta)
    assert step.theta is not theta
    np.testing.assert_array_equal(PoWER(n_best=3).update(theta, trials, zero, psi), theta)
    some = zero.copy()
    some[4, -1] = 1.0  # one rewarded trial (terminal reward): PoWER moves to it
    moved = PoWER(n_best=3).step(theta, trials, some, psi)
    assert moved.updated and moved.message == ""
    np.testing.assert_allclose(moved.theta, trials[4], atol=1e-9)
    with pytest.raises(InvalidData, match="rewards >= 0"):
        PoWER(n_best=3).step(theta, trials, -np.ones_like(zero), psi)

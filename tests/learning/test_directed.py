"""Algorithm 1: knowledge base first, ILC while the cost decreases, then random for good."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidParameter, ShapeMismatch
from core.learning import (
    PHASE_ILC,
    PHASE_KNOWLEDGE_BASE,
    PHASE_RANDOM,
    DirectedExplorationConfig,
    PolicySearchProblem,
    directed_exploration,
    mean_switch_iteration,
    switch_iteration,
)


def _scripted_problem(ilc_costs: list[float], other: float = 50.0):
    """Costs read from theta[0, 0]: the ILC step counts up, so its trials cost ilc_costs[k].

    Any other theta (knowledge base, random) costs ``other``.
    """
    psi = np.ones((3, 1))

    def rollout(thetas):
        step = thetas[:, 0, 0]
        c = np.array([ilc_costs[int(s)] if s >= 0 and s == int(s) else other for s in step])
        return np.concatenate([np.zeros((len(thetas), 3)), c[:, None]], axis=1)

    problem = PolicySearchProblem(theta0=np.zeros((1, 1)), psi=psi, rollout=rollout)
    return problem, lambda th: th + 1.0


def test_knowledge_base_then_ilc_then_random_for_good():
    # ILC trials 1, 2, 3 decrease the cost, trial 4 does not; later costs (random) are lower still
    costs = [10.0, 8.0, 6.0, 4.0, 4.5, 0.1, 0.1]
    problem, ilc = _scripted_problem(costs)
    kb = [np.full((1, 1), -7.5), np.full((1, 1), -3.5)]  # not integers >= 0: cost 50
    config = DirectedExplorationConfig(iterations=12, n_best=100, exploration_std=0.3)
    res = directed_exploration(
        problem, config, np.random.default_rng(0), knowledge_base=kb, ilc_step=ilc
    )
    expected = [PHASE_KNOWLEDGE_BASE] * 2 + [PHASE_ILC] * 4 + [PHASE_RANDOM] * 6
    assert res.phase.tolist() == expected
    assert res.switch_iteration == 7
    # the first ILC trial started from the best trial so far (theta_1, cost 10), then chained
    np.testing.assert_allclose(res.thetas[3:7, 0, 0], [1.0, 2.0, 3.0, 4.0])
    np.testing.assert_allclose(res.trial_cost[2:6], [8.0, 6.0, 4.0, 4.5])


def test_never_returns_to_ilc_even_when_random_trials_improve():
    calls = []

    def ilc(theta):
        calls.append(theta.copy())
        return theta + 1.0  # cost 5 > cost 3 of theta_1: the first ILC trial fails

    problem, _ = _scripted_problem([3.0, 5.0], other=0.01)  # random trials improve a lot
    config = DirectedExplorationConfig(iterations=8, n_best=100, exploration_std=0.5)
    res = directed_exploration(problem, config, np.random.default_rng(1), ilc_step=ilc)
    assert len(calls) == 1
    assert res.phase.tolist() == [PHASE_ILC] + [PHASE_RANDOM] * 7


def test_plain_pi2_learns_and_counts_rollouts(quad):
    problem = quad.quadratic_problem()
    config = DirectedExplorationConfig(
        iterations=30, n_best=10, exploration_std=0.5, rollouts_per_iteration=10
    )
    rows = []
    res = directed_exploration(
        problem, config, np.random.default_rng(2), on_iteration=lambda i, m: rows.append((i, m))
    )
    assert res.switch_iteration == 1 and np.all(res.phase == PHASE_RANDOM)
    np.testing.assert_array_equal(res.rollouts, 1 + 10 * np.arange(1, 31))
    assert res.policy_cost[-1] < 0.05 * res.initial_cost
    assert [i for i, _ in rows] == list(range(1, 31))
    assert np.all(np.diff(res.best_cost) <= 0)
    goal = quad.target()
    assert np.linalg.norm(res.theta - goal) < np.linalg.norm(problem.theta0 - goal)


def test_policy_stays_theta1_until_n_best_trials_exist(quad):
    problem = quad.quadratic_problem()
    config = DirectedExplorationConfig(iterations=3, n_best=5, exploration_std=0.5)
    res = directed_exploration(problem, config, np.random.default_rng(3))
    # 1 + 3 trials < 5: the policy never moved, so every policy cost equals the initial one
    np.testing.assert_allclose(res.policy_cost, res.initial_cost)


def test_same_seed_same_run_and_stop_request(quad):
    problem = quad.quadratic_problem()
    config = DirectedExplorationConfig(iterations=5, n_best=4, rollouts_per_iteration=3)
    a = directed_exploration(problem, config, np.random.default_rng(9))
    b = directed_exploration(problem, config, np.random.default_rng(9))
    np.testing.assert_array_equal(a.thetas, b.thetas)
    stopped = directed_exploration(
        problem, config, np.random.default_rng(9), should_stop=lambda: True
    )
    assert stopped.phase.size == 0 and len(stopped.thetas) == 1


def test_bad_configuration_is_rejected(quad):
    with pytest.raises(InvalidParameter, match="iterations"):
        DirectedExplorationConfig(iterations=0)
    with pytest.raises(InvalidParameter, match="std_decay"):
        DirectedExplorationConfig(std_decay=1.5)
    problem = quad.quadratic_problem()
    with pytest.raises(ShapeMismatch, match="knowledge-base"):
        directed_exploration(
            problem,
            DirectedExplorationConfig(),
            np.random.default_rng(0),
            knowledge_base=[np.zeros((3, 3))],
        )


def _cliff_problem():
    """C = -theta_0 (faster is better), +100 once |theta_1| > 0.01 (a cliff, like a spill)."""
    psi = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]])

    def rollout(thetas):
        t = thetas[:, 0]
        c = -t[:, 0] + 100.0 * (np.abs(t[:, 1]) > 0.01)
        return np.concatenate([np.zeros((len(thetas), 3)), c[:, None]], axis=1)

    return PolicySearchProblem(theta0=np.zeros((1, 2)), psi=psi, rollout=rollout)


def test_an_adapted_exploration_shape_gets_further_along_a_cliff():
    problem = _cliff_problem()
    progress = {}
    for rate in (0.0, 0.3):
        config = DirectedExplorationConfig(
            iterations=40, n_best=5, exploration_std=0.05, shape_rate=rate
        )
        runs = [directed_exploration(problem, config, np.random.default_rng(s)) for s in range(10)]
        progress[rate] = np.mean([-r.best_cost[-1] for r in runs])
        for r in runs:
            s = r.exploration_shape
            if rate == 0.0:
                np.testing.assert_array_equal(s, np.ones((1, 2)))  # Sigma = std^2 I
            else:
                assert np.all((s >= 1 / 3 - 1e-12) & (s <= 3 + 1e-12))
    # the fixed Sigma spends half its noise on the cliff's parameter (measured: 0.09 vs 0.21)
    assert progress[0.3] > 1.5 * progress[0.0]


def test_bad_shape_settings_are_rejected():
    with pytest.raises(InvalidParameter, match="shape_rate"):
        DirectedExplorationConfig(shape_rate=1.5)
    with pytest.raises(InvalidParameter, match="shape_bound"):
        DirectedExplorationConfig(shape_bound=0.5)


def test_a_run_that_never_switches_says_none_and_means_leave_it_out():
    assert switch_iteration(np.array([PHASE_KNOWLEDGE_BASE, PHASE_ILC, PHASE_RANDOM])) == 3
    assert switch_iteration(np.array([PHASE_ILC, PHASE_ILC])) is None
    assert switch_iteration(np.array([], dtype=int)) is None
    assert mean_switch_iteration([3, None, 5]) == 4.0
    assert mean_switch_iteration([None, None]) is None
    with pytest.raises(ShapeMismatch, match="phase"):
        switch_iteration(np.zeros((2, 3), dtype=int))

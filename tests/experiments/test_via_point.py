"""The via-point experiment: costs, ILC step, a small reproducible run, plots."""

from __future__ import annotations

import json

import numpy as np
import pytest

from core.config import make_config
from core.errors import ExperimentError, InvalidParameter
from core.experiments.via_point import (
    ViaPointConfig,
    ViaPointTask,
    plot_via_point,
    rollouts_to_reach,
    run_via_point,
)

SMALL = make_config(ViaPointConfig, {"series": 1, "learner.iterations": 15,
                                     "learner.rollouts_per_iteration": 5})


@pytest.fixture(scope="module")
def task() -> ViaPointTask:
    return ViaPointTask(SMALL)


@pytest.fixture(scope="module")
def small_run():
    rows = []
    result = run_via_point(SMALL, on_progress=lambda step, m: rows.append((step, m)))
    return result, rows


def test_linear_map_equals_the_dmp_rollout(task):
    thetas = np.random.default_rng(0).normal(0, 20, size=(3, 10, 5))
    q, qdd = task.joints(thetas)
    ref = task.dmp.rollout(SMALL.dmp.dt, weights=thetas)
    np.testing.assert_allclose(q, ref.position, atol=1e-9)
    np.testing.assert_allclose(qdd, ref.acceleration, atol=1e-6)


def test_costs_match_a_loop_reference_with_pinocchio_kinematics(task):
    theta = np.random.default_rng(1).normal(0, 20, size=(10, 5))
    q, qdd = task.joints(theta[None])
    r = np.zeros(len(task.t))
    for n in range(len(task.t)):
        num = sum(
            (11 - i) * (0.1 * qdd[0, n, i - 1] ** 2 + 0.5 * theta[i - 1] @ theta[i - 1])
            for i in range(1, 11)
        )
        r[n] = num / 55.0
    tip = task.arm.tip_position(q[0, 30])  # t = 300 ms
    assert task.t[30] == pytest.approx(0.3)
    r[30] += 1e8 * ((0.5 - tip[0]) ** 2 + (0.5 - tip[1]) ** 2)
    costs = task.costs(theta[None])[0]
    np.testing.assert_allclose(costs[:-1], r, rtol=1e-12)
    assert costs[-1] == 0.0


def test_task_starts_extended_and_ends_in_the_half_circle(task):
    q, _ = task.joints(np.zeros((1, 10, 5)))
    np.testing.assert_allclose(q[0, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(task.arm.tip_position(q[0, 0]), [1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(q[0, -1], task.dmp.goal, atol=1e-2)


def test_ilc_step_pulls_the_tip_towards_the_via_point(task):
    theta = np.zeros((10, 5))
    d0 = task.via_distance(theta)
    d1 = task.via_distance(task.ilc_step(theta))
    # the Cartesian update moves the via-time sample by eta * e: (1 - 0.4) of the miss remains;
    # IK and the 5-kernel refit only approximate it
    assert d1 < 0.75 * d0


def test_small_run_lowers_the_cost_and_reports_progress_in_order(small_run):
    result, rows = small_run
    for c in result.curves:
        assert c.policy_cost[0, -1] < 0.5 * c.initial_cost[0]
        assert np.all(np.diff(c.policy_cost[0]) <= 0.05 * c.initial_cost[0])  # no blow-up
    # early on, directed exploration is far ahead of plain PI2 (the point of Algorithm 1)
    assert (
        result.method("directed").policy_cost[0, -1] < 0.1 * result.method("pi2").policy_cost[0, -1]
    )
    assert [s for s, _ in rows] == list(range(1, 2 * SMALL.learner.iterations + 1))
    assert all({"iteration", "cost_mean", "phase", "method", "series"} <= set(m) for _, m in rows)
    directed = result.method("directed")
    phases = directed.phase[0]
    switch = directed.switch_iteration[0]
    assert np.all(phases[: switch - 1] == 1) and np.all(phases[switch - 1 :] == 2)
    assert np.all(result.method("pi2").phase == 2)


def test_small_run_is_reproducible_from_its_seed(small_run):
    result, _ = small_run
    again = run_via_point(SMALL)
    a, b = result.to_dict(), again.to_dict()
    a.pop("wall_s"), b.pop("wall_s")
    assert a == b
    other = run_via_point(make_config(ViaPointConfig, {
        "series": 1, "learner.iterations": 15, "learner.rollouts_per_iteration": 5, "seed": 1,
        "methods": ["pi2"]}))
    assert other.method("pi2").policy_cost.tolist() != result.method("pi2").policy_cost.tolist()


def test_result_is_json_safe_and_plots_are_written(small_run, tmp_path):
    result, _ = small_run
    text = json.dumps(result.to_dict())
    assert json.loads(text)["summary"]["threshold"] > 0
    paths = plot_via_point(result, tmp_path)
    assert [p.name for p in paths] == ["via_point_arm.png", "via_point_cost.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in paths)


def test_rollouts_to_reach_counts_trials_until_the_threshold(small_run):
    result, _ = small_run
    c = result.method("pi2")
    never = rollouts_to_reach(c, -1.0)
    assert np.all(np.isnan(never))
    first = rollouts_to_reach(c, float(c.policy_cost[0, 0]))
    assert first[0] == c.rollouts[0, 0]


def test_a_series_that_never_leaves_the_ilc_phase_reports_no_switch():
    cfg = make_config(ViaPointConfig, {"series": 1, "methods": ["directed"],
                                       "learner.iterations": 3, "learner.n_best": 4,
                                       "learner.rollouts_per_iteration": 4, "seed": 2})
    result = run_via_point(cfg)
    directed = result.method("directed")
    assert np.all(directed.phase == 1)  # three ILC steps, each lowering the cost
    assert directed.switch_iteration == (None,)
    summary = result.summary()["directed"]
    assert summary["switch_iteration_mean"] is None and summary["switched_series"] == 0
    assert json.loads(json.dumps(result.to_dict()))["curves"][0]["switch_iteration"] == [None]


def test_bad_config_and_cancellation():
    with pytest.raises(InvalidParameter, match="methods"):
        ViaPointConfig(methods=("cmaes",))
    with pytest.raises(InvalidParameter, match="via_time"):
        make_config(ViaPointConfig, {"costs.via_time": 0.9})
    with pytest.raises(ExperimentError, match="cancelled"):
        run_via_point(SMALL, should_stop=lambda: True)

import json
from dataclasses import replace

import pytest

from core.errors import InvalidParameter
from core.experiments.humanoid_imitation import (
    HumanoidConfig,
    Measures,
    _chosen_iteration,
    plot_humanoid,
    run_humanoid,
)


@pytest.mark.parametrize("change", [
    {"motions": ("dance",)}, {"motions": ()}, {"scale_pairing": "other"},
    {"control_rate": 100.0}, {"iterations": 0}, {"zmp_weight_waving": 1.5},
    {"cog_exploration": -0.1}, {"feedforward_exploration": -1.0},
])
def test_config_rejects_bad_values(change):
    with pytest.raises(InvalidParameter):
        HumanoidConfig(**change)


@pytest.fixture(scope="module")
def run():
    calls = []
    config = HumanoidConfig(motions=("waving_squat",), iterations=2, rollouts=1)
    result = run_humanoid(config, lambda step, metrics: calls.append((step, metrics)))
    return config, result, calls


def test_progress_is_reported_once_per_iteration_in_order(run):
    config, _, calls = run
    assert [step for step, _ in calls] == list(range(config.iterations * len(config.motions)))
    assert all(isinstance(v, float) for _, m in calls for v in m.values())


def test_balanced_transfer_stands_and_keeps_the_zmp_inside(run):
    _, result, _ = run
    for m in result.motions:
        assert not m.balanced.fell
        assert m.balanced.zmp_inside_fraction == 1.0


def test_rewards_follow_eq_64(run):
    _, result, _ = run
    for m in result.motions:
        r = m.balanced
        lam = m.zmp_weight
        expected = lam / (1 + m.alpha * r.delta_zmp) + (1 - lam) / (1 + m.beta * r.delta_d)
        assert r.reward == pytest.approx(expected, rel=1e-12)
        assert m.direct.reward == 0.0 or m.direct.zmp_inside_fraction == 1.0


def test_result_is_json_and_plots_are_png(run, tmp_path):
    _, result, _ = run
    doc = json.loads(json.dumps(result.to_dict(), allow_nan=False))
    assert doc["motions"][0]["motion"] == "waving_squat"
    paths = plot_humanoid(result, tmp_path)
    assert len(paths) == 3
    for path in paths:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_delta_d_is_measured_on_the_executed_joints_and_the_command_is_kept_apart():
    from dataclasses import replace

    import numpy as np

    from core.experiments import humanoid_imitation as hi
    from core.sim.humanoid import Humanoid

    config = HumanoidConfig(motions=("boxing",))
    scene = hi._scene(Humanoid(), "boxing", config, np.random.default_rng(5))
    balanced, _, _, _ = hi._balanced_references(scene)
    measured, rollout = hi._play(scene, balanced)
    command = balanced[scene.start::scene.up]
    idx = np.arange(scene.start, rollout.planned, scene.up)
    executed = np.mean(np.sum((rollout.q[idx] - scene.q_d) ** 2, axis=1))
    assert measured.delta_d == pytest.approx(executed, rel=1e-12)
    assert measured.delta_d_command == pytest.approx(
        np.mean(np.sum((command - scene.q_d) ** 2, axis=1)), rel=1e-12)
    q = rollout.q.copy()
    q[idx] = scene.q_d
    perfect = hi._measure(scene, replace(rollout, q=q), command)
    assert perfect.delta_d == 0.0
    assert perfect.delta_d_command == measured.delta_d_command
    assert perfect.delta_zmp == measured.delta_zmp


def test_measured_cog_shift_cancels_part_of_the_cop_error_it_was_fitted_to():
    import numpy as np

    from core.experiments import humanoid_imitation as hi
    from core.sim.humanoid import Humanoid

    config = HumanoidConfig(motions=("waving_squat",))
    scene = hi._scene(Humanoid(), "waving_squat", config, np.random.default_rng(5))
    balanced, _, shift, _ = hi._balanced_references(scene)
    policy = hi._policy(scene, balanced, config.n_basis, config.n_blend)
    prober = hi._Prober(scene, policy, balanced[: scene.start])
    zero = np.zeros_like(policy.balanced_weights)
    error, rollout = prober.error(zero)
    shifts = hi._cog_shifts(scene, error, shift, float(np.mean(rollout.com[:, 2])))
    cog = hi._cancelling(scene, prober, zero, error, shifts, policy)
    after, moved = prober.error(cog)
    cut = slice(scene.start, None)
    assert not moved.fell
    assert np.mean(np.sum(after[cut] ** 2, axis=1)) < 0.7 * np.mean(np.sum(error[cut] ** 2,
                                                                              axis=1))


def test_the_handed_over_policy_never_balances_worse_than_the_balanced_transfer(run):
    config, _, _ = run
    last = run_humanoid(replace(config, keep_balance=False))
    assert all(m.chosen_iteration == config.iterations for m in last.motions)
    result = run_humanoid(replace(config, iterations=3, rollouts=2, n_best=2))  # the default
    for m in result.motions:
        chosen = m.curve[m.chosen_iteration]
        assert chosen.delta_zmp <= m.curve[0].delta_zmp
        better = [c for c in m.curve if c.delta_zmp <= m.curve[0].delta_zmp and not c.fell]
        assert chosen.reward == max(c.reward for c in better)
        assert m.learned.delta_zmp == pytest.approx(chosen.delta_zmp, rel=1e-9)  # replayed


def test_chosen_iteration_is_the_best_admissible_one_or_the_last():
    def measures(zmp: float, reward: float, fell: bool = False) -> Measures:
        return Measures(fell, 1.0, zmp, 1.0, 1.0, 0.0, reward)

    curve = [measures(1.0, 0.5), measures(1.2, 0.9), measures(0.9, 0.7), measures(0.8, 0.8, True),
             measures(1.0, 0.6)]
    assert _chosen_iteration(curve, keep_balance=True) == 2
    assert _chosen_iteration(curve, keep_balance=False) == 4
    assert _chosen_iteration(curve[:2], keep_balance=True) == 0

import json
from dataclasses import replace

import pytest

from core.config import config_to_dict, make_config, unbounded_fields
from core.errors import InvalidParameter
from core.experiments.humanoid import (
    HumanoidConfig,
    LearnerConfig,
    Measures,
    plot_humanoid,
    run_humanoid,
)
from core.experiments.humanoid.learning import chosen_iteration


@pytest.mark.parametrize("change", [
    {"motions": ("dance",)}, {"motions": ()}, {"reward.scale_pairing": "other"},
    {"control_rate": 100.0}, {"learner.iterations": 0}, {"reward.zmp_weight": 1.5},
    {"stance.min_width": 0.4, "stance.max_width": 0.3}, {"exploration.legs_share": 1.5},
    {"exploration.cog": -0.1}, {"exploration.feedforward": -1.0},
])
def test_config_rejects_bad_values(change):
    with pytest.raises(InvalidParameter):
        make_config(HumanoidConfig, change)


def test_every_config_field_declares_its_bounds():
    assert unbounded_fields(HumanoidConfig) == []


def test_nested_and_dotted_configs_round_trip():
    nested = {"seed": 3, "motions": ["boxing"], "learner": {"iterations": 5, "n_best": 4},
              "exploration": {"std": 0.25, "cog": 0.5}, "reward": {"scale_pairing": "msp"},
              "tracker": {"filter_cutoff": 2.5}, "policy": {"n_blend": 6}}
    dotted = {"seed": "3", "motions": "boxing", "learner.iterations": "5",
              "learner.n_best": "4", "exploration.std": "0.25", "exploration.cog": "0.5",
              "reward.scale_pairing": "msp", "tracker.filter_cutoff": "2.5",
              "policy.n_blend": "6"}
    config = make_config(HumanoidConfig, nested)
    assert make_config(HumanoidConfig, dotted) == config
    assert make_config(HumanoidConfig, config_to_dict(config)) == config
    assert config.learner.iterations == 5 and config.learner.rollouts == 4  # default kept
    assert make_config(HumanoidConfig, config_to_dict(HumanoidConfig())) == HumanoidConfig()


@pytest.mark.parametrize(("values", "words"), [
    ({"learner.iterations": 0}, ["learner.iterations", ">= 1", "got 0"]),
    ({"learner": {"rollouts": 1000}}, ["learner.rollouts", "<= 64", "got 1000"]),
    ({"exploration.std": 0.0}, ["exploration.std", "> 0.0"]),
    ({"reward.zmp_weight": 1.5}, ["reward.zmp_weight", "<= 1.0"]),
    ({"reward.scale_pairing": "other"}, ["reward.scale_pairing", "one of", "'initial'"]),
    ({"tracker.filter_cutoff": 15.0}, ["tracker.filter_cutoff", "< 15.0"]),
    ({"control_rate": 960.0}, ["control_rate", "<= 480.0"]),
    ({"control_rate": 100.0}, ["control_rate", "whole multiple", "30 Hz"]),
    ({"stance.max_stagger": 0.5}, ["stance.max_stagger", "<= 0.35"]),
    ({"demonstration.recording": "../x"}, ["demonstration.recording"]),
    ({"motions": ["dance"]}, ["motions[0]", "one of", "'boxing'"]),
    ({"replay_every": -1}, ["replay_every", ">= 0"]),
])
def test_out_of_bounds_values_name_the_path_and_the_bound(values, words):
    with pytest.raises(InvalidParameter) as info:
        make_config(HumanoidConfig, values)
    for word in words:
        assert word in str(info.value)


@pytest.fixture(scope="module")
def run():
    calls = []
    config = HumanoidConfig(motions=("waving_squat",),
                            learner=LearnerConfig(iterations=2, rollouts=1))
    result = run_humanoid(config, lambda step, metrics: calls.append((step, metrics)))
    return config, result, calls


def test_progress_is_reported_once_per_iteration_in_order(run):
    config, _, calls = run
    steps = config.learner.iterations * len(config.motions)
    assert [step for step, _ in calls] == list(range(steps))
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

    from core.experiments.humanoid.measures import measure
    from core.experiments.humanoid.plant import balanced_references, play
    from core.experiments.humanoid.scene import motion_scene
    from core.experiments.humanoid.sources import builtin_demonstrator
    from core.sim.humanoid import Humanoid

    config = HumanoidConfig(motions=("boxing",))
    demo = builtin_demonstrator("boxing", np.random.default_rng(5), config)
    scene = motion_scene(Humanoid(), demo, config)
    balanced, _, _, _ = balanced_references(scene)
    measured, rollout = play(scene, balanced)
    command = balanced[scene.start::scene.up]
    idx = np.arange(scene.start, rollout.planned, scene.up)
    executed = np.mean(np.sum((rollout.q[idx] - scene.q_d) ** 2, axis=1))
    assert measured.delta_d == pytest.approx(executed, rel=1e-12)
    assert measured.delta_d_command == pytest.approx(
        np.mean(np.sum((command - scene.q_d) ** 2, axis=1)), rel=1e-12)
    q = rollout.q.copy()
    q[idx] = scene.q_d
    perfect = measure(scene, replace(rollout, q=q), command)
    assert perfect.delta_d == 0.0
    assert perfect.delta_d_command == measured.delta_d_command
    assert perfect.delta_zmp == measured.delta_zmp


def test_measured_cog_shift_cancels_part_of_the_cop_error_it_was_fitted_to():
    import numpy as np

    from core.experiments.humanoid.plant import balanced_references
    from core.experiments.humanoid.policy import balanced_policy
    from core.experiments.humanoid.scene import motion_scene
    from core.experiments.humanoid.sources import builtin_demonstrator
    from core.experiments.humanoid.whole_body import Prober, cancelling, cog_shifts
    from core.sim.humanoid import Humanoid

    config = HumanoidConfig(motions=("waving_squat",))
    demo = builtin_demonstrator("waving_squat", np.random.default_rng(5), config)
    scene = motion_scene(Humanoid(), demo, config)
    balanced, _, shift, _ = balanced_references(scene)
    policy = balanced_policy(scene, balanced, config.policy.basis_rate, config.policy.n_blend)
    prober = Prober(scene, policy, balanced[: scene.start])
    zero = np.zeros_like(policy.balanced_weights)
    error, rollout = prober.error(zero)
    shifts = cog_shifts(scene, error, shift, float(np.mean(rollout.com[:, 2])))
    cog = cancelling(scene, prober, zero, error, shifts, policy)
    after, moved = prober.error(cog)
    cut = slice(scene.start, None)
    assert not moved.fell
    assert np.mean(np.sum(after[cut] ** 2, axis=1)) < 0.7 * np.mean(np.sum(error[cut] ** 2,
                                                                              axis=1))


def test_the_handed_over_policy_never_balances_worse_than_the_balanced_transfer(run):
    config, _, _ = run
    last = run_humanoid(replace(config, learner=replace(config.learner, keep_balance=False)))
    assert all(m.chosen_iteration == config.learner.iterations for m in last.motions)
    result = run_humanoid(replace(config, learner=replace(config.learner, iterations=3,
                                                          rollouts=2, n_best=2)))  # the default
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
    assert chosen_iteration(curve, keep_balance=True) == 2
    assert chosen_iteration(curve, keep_balance=False) == 4
    assert chosen_iteration(curve[:2], keep_balance=True) == 0

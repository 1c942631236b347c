"""PoWER on the blend parameters, from the balanced DMP (thesis Section 4.2, Algorithm 1).

Each trial plays the policy's DMP open loop (no balance controller). PoWER gets per-step
rewards: Eq. (64) evaluated on each sample's squared errors, divided by the number of samples
(their sum is the per-sample mean of (64)); a discarded trial (fallen, or ZMP outside the
polygon) gets 0. As in Algorithm 1, the policy stays at its start until N_b trials exist.
Each iteration runs ``rollouts`` exploring trials and then the current policy once, to measure
it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from core.balance import Rollout
from core.experiments.humanoid.config import HumanoidConfig
from core.experiments.humanoid.measures import measure_steps
from core.experiments.humanoid.plant import play, rollout
from core.experiments.humanoid.policy import (
    Policy,
    balanced_policy,
    directions,
    exploration_std,
    legs_share,
)
from core.experiments.humanoid.results import Measures
from core.experiments.humanoid.scene import MotionScene
from core.experiments.humanoid.whole_body import whole_body_rows
from core.learning import PoWER

__all__ = ["Learned", "learn", "chosen_iteration"]

Report = Callable[[Measures, np.ndarray], None]
"""Called after each iteration with the current policy's Measures and commands (T, 23)."""


@dataclass(frozen=True)
class Learned:
    """What PoWER learned for one motion.

    Attributes:
        initial: the balanced DMP's Measures (theta = 0).
        learned: the handed-over policy's Measures, replayed.
        curve: the current policy's Measures per iteration (index 0: ``initial``).
        chosen: the iteration handed over (:func:`chosen_iteration`).
        q_learned: (T, 23) [rad] the handed-over policy's commands at the tracker samples.
        kept_updates: PoWER updates that kept the policy because every trial they would use
            had reward 0 (each fell or left its support).
        legs_share: the legs' share of the balanced DMP's Delta_d (their exploration follows).
    """

    initial: Measures
    learned: Measures
    curve: tuple[Measures, ...]
    chosen: int
    q_learned: np.ndarray
    kept_updates: int = 0
    legs_share: float = 0.0


class _Trials:
    """Plays theta's references and keeps every trial's theta and per-step rewards."""

    def __init__(self, scene: MotionScene, policy: Policy, preroll: np.ndarray) -> None:
        self.scene, self.policy, self.preroll = scene, policy, preroll
        self.theta: list[np.ndarray] = []
        self.reward: list[np.ndarray] = []

    def __call__(self, params: np.ndarray) -> tuple[Measures, Rollout]:
        scene = self.scene
        ref = self.policy.references(self.preroll, params)
        played = rollout(scene, ref)
        measures, steps = measure_steps(scene, played, ref[scene.start::scene.up])
        self.theta.append(params)
        self.reward.append(np.append(steps, 0.0))
        return measures, played


def learn(scene: MotionScene, balanced: np.ndarray, null: np.ndarray, shift: np.ndarray,
          cfg: HumanoidConfig, rng: np.random.Generator, report: Report) -> Learned:
    """PoWER from the balanced DMP of q_r ``balanced`` (T_c, 23) [rad].

    Args:
        scene: the motion's scene.
        balanced: q_r of the balanced transfer (T_c, 23) [rad].
        null: its null-space target (T_c, 23) [rad].
        shift: the controller's CoG shift maps (T_c, 23, 2) [rad / m].
        cfg: the configuration (``policy``, ``learner``, ``exploration``).
        rng: PoWER's exploration noise.
        report: called once per iteration.
    """
    policy = balanced_policy(scene, balanced, cfg.policy.basis_rate, cfg.policy.n_blend)
    preroll = balanced[: scene.start]
    n_rows = len(exploration_std(cfg.exploration, False))
    theta = np.zeros((n_rows, cfg.policy.n_blend))
    policy = replace(policy, directions=np.zeros((n_rows, *policy.balanced_weights.shape)))
    trial = _Trials(scene, policy, preroll)
    initial, initial_rollout = trial(theta)  # theta = 0: the balanced DMP, any directions
    samples = np.arange(scene.start, len(initial_rollout.t), scene.up)
    share = legs_share(initial_rollout.q[samples], scene.q_d)
    sigma = exploration_std(cfg.exploration, share >= cfg.exploration.legs_share)
    policy = replace(policy, directions=np.concatenate([
        directions(scene, policy, balanced, null),
        whole_body_rows(scene, policy, balanced, shift, preroll, initial_rollout)]))
    trial.policy = policy
    learner = PoWER(n_best=cfg.learner.n_best)
    curve, thetas, kept = [initial], [theta], 0
    for _ in range(cfg.learner.iterations):
        for _ in range(cfg.learner.rollouts):
            trial(theta + rng.normal(0.0, 1.0, theta.shape) * sigma[:, None])
        if len(trial.theta) >= cfg.learner.n_best:  # as Algorithm 1: wait for N_b trials
            step = learner.step(theta, np.array(trial.theta), np.array(trial.reward),
                                policy.psi)
            theta, kept = step.theta, kept + (not step.updated)
        curve.append(trial(theta)[0])
        thetas.append(theta)
        report(curve[-1], policy.references(preroll, theta)[scene.start::scene.up])
    chosen = chosen_iteration(curve, cfg.learner.keep_balance)
    learned_ref = policy.references(preroll, thetas[chosen])
    learned, _ = play(scene, learned_ref)
    return Learned(initial, learned, tuple(curve), chosen, learned_ref[scene.start::scene.up],
                   kept, share)


def chosen_iteration(curve: list[Measures], keep_balance: bool) -> int:
    """The iterate to hand over: the last, or the best admissible one (``keep_balance``).

    Admissible: iterate 0, and every iterate that did not fall and whose Delta_ZMP does not
    exceed iterate 0's; among them the highest reward wins (ties: the later one).
    """
    if not keep_balance:
        return len(curve) - 1
    limit = curve[0].delta_zmp
    admissible = [0] + [k for k, m in enumerate(curve[1:], 1)
                        if not m.fell and m.delta_zmp <= limit]
    return max(admissible, key=lambda k: (curve[k].reward, k))

"""The humanoid imitation experiment (thesis Sections 3.1 and 4.2) as one function.

For each motion: the demonstration (:mod:`.demonstration`), then in MuJoCo from the same
standing start (a) the direct copy and the balanced transfer (:mod:`.plant`), (b) the balanced
transfer encoded as a DMP (:mod:`.policy`) and improved by PoWER (:mod:`.learning`) under
reward (64) (:mod:`.reward`), all measured on the same rollouts (:mod:`.measures`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from core.experiments.humanoid.config import SAMPLE_RATE, HumanoidConfig
from core.experiments.humanoid.demonstration import Demonstrator
from core.experiments.humanoid.learning import Report, learn
from core.experiments.humanoid.measures import measure, zmp_path
from core.experiments.humanoid.plant import balanced_references, direct, play
from core.experiments.humanoid.results import PLOT_JOINTS, HumanoidResult, Measures, MotionResult
from core.experiments.humanoid.scene import MotionScene, motion_scene
from core.experiments.humanoid.sources import demonstrators
from core.experiments.replay import g1_replay, replay_due
from core.sim.humanoid import G1_JOINTS, Humanoid

__all__ = ["run_humanoid"]

ProgressFn = Callable[[int, dict[str, Any]], None]


class _Progress:
    """Numbers the learning iterations of all motions and reports each to ``on_progress``."""

    def __init__(self, config: HumanoidConfig, on_progress: ProgressFn | None) -> None:
        self.config, self.on_progress, self.step = config, on_progress, 0

    def reporter(self, motion_index: int, scene: MotionScene) -> Report:
        """The report callback of one motion's learning."""
        def call(m: Measures, q_cmd: np.ndarray) -> None:
            if self.on_progress is not None:
                self.on_progress(self.step, self._metrics(motion_index, scene, m, q_cmd))
            self.step += 1
        return call

    def _metrics(self, motion_index: int, scene: MotionScene, m: Measures, q_cmd: np.ndarray
                 ) -> dict[str, Any]:
        metrics: dict[str, Any] = {"motion": float(motion_index), "delta_d": m.delta_d,
                                   "delta_zmp": m.delta_zmp, "reward": m.reward,
                                   "fell": float(m.fell)}
        iterations = self.config.learner.iterations
        if replay_due(self.config.replay_every, self.step % iterations + 1, iterations):
            metrics["replay"] = g1_replay(q_cmd, SAMPLE_RATE, scene.qpos0[:7]).to_dict()
        return metrics


def _run_motion(h: Humanoid, index: int, demonstrator: Demonstrator, config: HumanoidConfig,
                rng: np.random.Generator, progress: _Progress) -> tuple[MotionResult, np.ndarray]:
    """Parts (a) and (b) for one motion; also the controller's step times (T_c, 2) [s]."""
    scene = motion_scene(h, demonstrator, config)
    direct_measures, direct_rollout = direct(scene)
    balanced_ref, null_ref, shift, times = balanced_references(scene)
    balanced, balanced_rollout = play(scene, balanced_ref)
    if config.reward.scale_pairing == "initial":
        scene = replace(scene, alpha=1.0 / balanced.delta_zmp, beta=1.0 / balanced.delta_d)
        balanced = measure(scene, balanced_rollout, balanced_ref[scene.start::scene.up])
    out = learn(scene, balanced_ref, null_ref, shift, config, rng,
                progress.reporter(index, scene))
    cols = [G1_JOINTS.index(n) for n in PLOT_JOINTS]
    feet = scene.feet
    result = MotionResult(
        motion=scene.name, source=scene.source,
        stance={"robot": (feet.stagger, feet.width), "demonstrator": feet.demonstrated},
        fall_height=scene.fall.min_pelvis_height, legs_share=out.legs_share,
        kept_updates=out.kept_updates, rollouts=scene.tally.rollouts,
        lifts=scene.plan.changes,
        zmp_weight=scene.zmp_weight, alpha=scene.alpha, beta=scene.beta,
        direct=direct_measures, balanced=balanced, initial=out.initial, learned=out.learned,
        curve=out.curve, chosen_iteration=out.chosen,
        t=np.arange(len(scene.q_d)) / SAMPLE_RATE, plot_joints=PLOT_JOINTS,
        q_demo=scene.q_d[:, cols], q_balanced=balanced_ref[scene.start::scene.up][:, cols],
        q_learned=out.q_learned[:, cols], zmp_direct=zmp_path(scene, direct_rollout),
        zmp_balanced=zmp_path(scene, balanced_rollout), polygon=scene.polygon, msp=scene.msp)
    return result, times


def run_humanoid(config: HumanoidConfig = HumanoidConfig(),
                 on_progress: ProgressFn | None = None) -> HumanoidResult:
    """Run parts (a) and (b) for the demonstration of ``config``, or each built-in motion.

    Args:
        config: the experiment configuration.
        on_progress: called once per learning iteration (over all motions, in order) with a
            running step index from 0 and that iteration's current-policy measures (and
            its "replay" when ``config.replay_every`` asks for it).

    Returns:
        The result (JSON via ``to_dict``).
    """
    h = Humanoid()
    rng = np.random.default_rng(config.seed)
    progress = _Progress(config, on_progress)
    results, step_times = [], []
    for i, demonstrator in enumerate(demonstrators(config, rng)):
        result, times = _run_motion(h, i, demonstrator, config, rng, progress)
        results.append(result)
        step_times.append(times)
    wall, cpu = np.concatenate(step_times).T * 1e6
    return HumanoidResult(config, tuple(results), float(wall.mean()),
                          float(np.percentile(wall, 99)), float(wall.max()),
                          float(np.median(wall)), float(cpu.mean()))

"""What the humanoid imitation experiment measures and returns (frozen, JSON via ``to_dict``)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from core.experiments.humanoid.config import HumanoidConfig
from core.jsonsafe import jsonable

__all__ = ["Measures", "MotionResult", "HumanoidResult", "PLOT_JOINTS"]

PLOT_JOINTS = ("r_shoulder_pitch_joint", "r_shoulder_roll_joint", "r_shoulder_yaw_joint",
               "r_elbow_pitch_joint", "l_shoulder_pitch_joint", "l_elbow_pitch_joint",
               "torso_joint", "l_leg_knee_joint")
"""Joints shown in the Fig. 26/29-like plots (SFE, SAA, HR, EB of each arm, TR, knee)."""


@dataclass(frozen=True)
class Measures:
    """Balance and fidelity of one run in MuJoCo.

    Attributes:
        fell: the robot fell.
        zmp_inside_fraction: share of samples with the pendulum ZMP inside the polygon.
        delta_zmp: Eq. (65) with the sensors' CoP [m^2].
        delta_d: Eq. (66) with the joints the robot executed (measured in MuJoCo) [rad^2].
        delta_d_command: Eq. (66) with the joints commanded to the servos instead [rad^2].
        max_zmp_distance: largest |CoP - MSP| [m].
        reward: Eq. (64) (0 for a discarded trial).
    """

    fell: bool
    zmp_inside_fraction: float
    delta_zmp: float
    delta_d: float
    delta_d_command: float
    max_zmp_distance: float
    reward: float


@dataclass(frozen=True)
class MotionResult:
    """Everything measured for one motion.

    Attributes:
        motion: its name.
        source: where it comes from.
        stance: the feet's (stagger, width) [m] on the robot, and the demonstrator's.
        fall_height: the pelvis height below which the robot has fallen [m].
        legs_share: the legs' share of the balanced DMP's Delta_d.
        kept_updates: PoWER updates that kept the policy (all their trials had reward 0).
        rollouts: every rollout played for this motion, probes included.
        lifts: the feet the support plan lifts (0: both feet stay down).
        zmp_weight: lambda used.
        alpha: scale of Delta_ZMP in Eq. (64) [1 / m^2].
        beta: scale of Delta_d in Eq. (64) [1 / rad^2].
        direct: the direct copy.
        balanced: the balanced transfer (Eq. (63)).
        initial: the DMP of the balanced transfer before learning.
        learned: the learned DMP (the policy of iteration ``chosen_iteration``).
        curve: per iteration, the current policy's Measures (index 0: before learning).
        chosen_iteration: the iterate handed over (see ``LearnerConfig.keep_balance``).
        t: sample times (T,) [s] of the motion on the experiment's 30 Hz clock.
        plot_joints: joint names of the traces.
        q_demo, q_balanced, q_learned: traces (T, J) [rad] of ``plot_joints``.
        zmp_direct, zmp_balanced: pendulum ZMP paths (T, 2) [m] (NaN after a fall).
        polygon: stance support polygon (M, 2) [m]; msp (2,) [m].
    """

    motion: str
    source: str
    stance: dict[str, tuple[float, float]]
    fall_height: float
    legs_share: float
    kept_updates: int
    rollouts: int
    lifts: int
    zmp_weight: float
    alpha: float
    beta: float
    direct: Measures
    balanced: Measures
    initial: Measures
    learned: Measures
    curve: tuple[Measures, ...]
    chosen_iteration: int
    t: np.ndarray
    plot_joints: tuple[str, ...]
    q_demo: np.ndarray
    q_balanced: np.ndarray
    q_learned: np.ndarray
    zmp_direct: np.ndarray
    zmp_balanced: np.ndarray
    polygon: np.ndarray
    msp: np.ndarray


@dataclass(frozen=True)
class HumanoidResult:
    """Result of :func:`~core.experiments.humanoid.run.run_humanoid`.

    Attributes:
        config: the configuration run.
        motions: one result per motion, in config order.
        controller_step_us: mean wall time of one balance-controller step [us].
        controller_step_p99_us: 99th percentile of the step time [us].
        controller_step_max_us: slowest step [us] (the first steps warm caches up).
        controller_step_median_us: median wall time of a step [us].
        controller_step_cpu_us: mean CPU time of a step [us] (its thread's): the wall time
            less the time other processes held the core during the step.
    """

    config: HumanoidConfig
    motions: tuple[MotionResult, ...]
    controller_step_us: float
    controller_step_p99_us: float
    controller_step_max_us: float
    controller_step_median_us: float
    controller_step_cpu_us: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form (arrays as nested lists, NaN as None)."""
        return jsonable({"config": asdict(self.config), "motions": [asdict(m) for m in
                           self.motions], "controller_step_us": self.controller_step_us,
                           "controller_step_p99_us": self.controller_step_p99_us,
                           "controller_step_max_us": self.controller_step_max_us,
                           "controller_step_median_us": self.controller_step_median_us,
                           "controller_step_cpu_us": self.controller_step_cpu_us})

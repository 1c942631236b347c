"""The scene of one motion: the robot, its standing start, the demonstration and the clocks."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.balance import TRACKER_FPS, BalanceController, polygon_center
from core.experiments.humanoid.config import HumanoidConfig
from core.experiments.humanoid.demonstration import BLEND, STAND, demonstrated_joints
from core.experiments.humanoid.reward import reward_scales
from core.sim.humanoid import Humanoid

__all__ = ["MotionScene", "motion_scene"]


@dataclass(frozen=True)
class MotionScene:
    """What every rollout of one motion shares.

    Attributes:
        h: the G1.
        qpos0: the standing start (MuJoCo qpos).
        rate: control rate [Hz].
        up: control samples per tracker sample.
        start: first control sample of the motion (after the stand and the blend-in).
        q_d: (T, 23) [rad] demonstrated joints at the tracker samples.
        polygon: (M, 2) [m] stance support polygon.
        msp: (2,) [m] its centre, the MSP.
        alpha: scale of Delta_ZMP in Eq. (64) [1 / m^2] (NaN until set, ``"initial"``).
        beta: scale of Delta_d in Eq. (64) [1 / rad^2] (likewise).
        zmp_weight: lambda of Eq. (64) for this motion.
    """

    h: Humanoid
    qpos0: np.ndarray
    rate: float
    up: int
    start: int
    q_d: np.ndarray
    polygon: np.ndarray
    msp: np.ndarray
    alpha: float
    beta: float
    zmp_weight: float


def motion_scene(h: Humanoid, motion: str, cfg: HumanoidConfig, rng: np.random.Generator
                 ) -> MotionScene:
    """Demonstrate ``motion`` (drawing the tracker noise from ``rng``) and set up its scene."""
    q_d = demonstrated_joints(h, motion, cfg.tracker, rng)
    q0 = h.stance_joints()
    qpos0 = h.standing_qpos(q0)
    polygon = BalanceController(h, qpos0).polygon
    msp = polygon_center(polygon)
    alpha, beta = reward_scales(cfg.reward.scale_pairing, h, polygon)
    up = round(cfg.control_rate / TRACKER_FPS)
    start = round(STAND * cfg.control_rate) + round(BLEND * cfg.control_rate)
    return MotionScene(h, qpos0, cfg.control_rate, up, start, q_d, polygon, msp, alpha, beta,
                       cfg.reward.zmp_weight(motion))

"""The scene of one motion: the robot, its stance, the demonstration, the clocks, the fall rule."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from core.balance import (
    BalanceController,
    FallRule,
    SkeletonTracks,
    fall_rule,
    polygon_center,
)
from core.balance.stance import (
    DEFAULT_WIDTH,
    FeetPlacement,
    StanceLimits,
    demonstrated_feet,
    heading,
    place_feet,
    stance_configuration,
)
from core.balance.support import SupportLimits, SupportPlan, double_support, support_plan
from core.experiments.humanoid.config import SAMPLE_RATE, HumanoidConfig
from core.experiments.humanoid.demonstration import (
    BLEND,
    STAND,
    Demonstrator,
    demonstrated_joints,
)
from core.experiments.humanoid.reward import reward_scales
from core.sim.humanoid import Humanoid

__all__ = ["MotionScene", "Tally", "motion_scene", "robot_stance", "STANCE_WINDOW"]

STANCE_WINDOW = 0.25  # [s] of the demonstration's start that places the stance


@dataclass
class Tally:
    """How many rollouts one motion has played (every one, probes included)."""

    rollouts: int = 0


@dataclass(frozen=True)
class MotionScene:
    """What every rollout of one motion shares.

    Attributes:
        h: the G1.
        name: the motion's name.
        source: where it comes from.
        q0: (23,) [rad] the stance joints.
        qpos0: the standing start (MuJoCo qpos).
        feet: where the feet stand.
        fall: when a rollout has fallen.
        rate: control rate [Hz].
        up: control samples per sample of the experiment's clock.
        start: first control sample of the motion (after the stand and the blend-in).
        q_d: (T, 23) [rad] demonstrated joints on the experiment's clock.
        polygon: (M, 2) [m] the stance's support polygon.
        msp: (2,) [m] its centre, the MSP.
        alpha: scale of Delta_ZMP in Eq. (64) [1 / m^2] (NaN until set, ``"initial"``).
        beta: scale of Delta_d in Eq. (64) [1 / rad^2] (likewise).
        zmp_weight: lambda of Eq. (64).
        plan: the support plan on the experiment's clock (both feet down throughout unless
            ``support.change``).
        lead: how long before a lift the CoG moves over the stance foot [s].
        tally: the rollouts played so far (:func:`~core.experiments.humanoid.plant.rollout`
            counts them).
    """

    h: Humanoid
    name: str
    source: str
    q0: np.ndarray
    qpos0: np.ndarray
    feet: FeetPlacement
    fall: FallRule
    rate: float
    up: int
    start: int
    q_d: np.ndarray
    polygon: np.ndarray
    msp: np.ndarray
    alpha: float
    beta: float
    zmp_weight: float
    plan: SupportPlan
    lead: float
    tally: Tally


def robot_stance(h: Humanoid, demonstrator: Demonstrator, q_first: np.ndarray,
                 cfg: HumanoidConfig) -> tuple[FeetPlacement, np.ndarray, np.ndarray]:
    """The feet placed from the demonstrator's start, and the stance's q0 and qpos0.

    The start is the mean of the hips and ankles over the first :data:`STANCE_WINDOW` (tracker
    noise averages out). The legs' IK is pulled towards the first demonstrated posture
    ``q_first`` (23,) [rad]; the other joints are those of ``q_first``.
    """
    limits = StanceLimits(cfg.stance.min_width, cfg.stance.max_width, cfg.stance.max_stagger,
                          cfg.stance.max_yaw)
    n = max(1, round(STANCE_WINDOW * demonstrator.tracks.fps))
    hips = demonstrator.hips[:n].mean(axis=0)
    person, leg = demonstrated_feet(demonstrator.ankles[:n].mean(axis=0), hips)
    feet = (place_feet(person, leg, limits, _feet_yaw(demonstrator.tracks, n, hips))
            if cfg.stance.from_demonstrator else FeetPlacement(0.0, DEFAULT_WIDTH, person, 1.0))
    q0, qpos0 = stance_configuration(h, feet, q_first)
    return feet, q0, qpos0


def _feet_yaw(tracks: SkeletonTracks, n: int, hips: np.ndarray) -> tuple[float, float]:
    """The tracked feet's yaw from the heading [rad] over the first n samples (0 untracked)."""
    if "l_foot" not in tracks.parts:
        return 0.0, 0.0
    yaw = heading(hips[0], hips[1])
    out = []
    for foot in ("l_foot", "r_foot"):
        x = tracks.orientation[:n, tracks.part(foot)]
        forward = Rotation.from_quat(x, scalar_first=True).apply([1.0, 0.0, 0.0]).mean(axis=0)
        out.append(float(np.angle(np.exp(1j * (np.arctan2(forward[1], forward[0]) - yaw)))))
    return out[0], out[1]


def motion_scene(h: Humanoid, demonstrator: Demonstrator, cfg: HumanoidConfig) -> MotionScene:
    """Retarget ``demonstrator``, place the robot's stance from it, and set up its scene."""
    q_d = demonstrated_joints(h, demonstrator, cfg.tracker.filter_cutoff)
    feet, q0, qpos0 = robot_stance(h, demonstrator, q_d[0], cfg)
    polygon = BalanceController(h, qpos0).polygon
    msp = polygon_center(polygon)
    alpha, beta = reward_scales(cfg.reward.scale_pairing, h, polygon)
    up = round(cfg.control_rate / SAMPLE_RATE)
    start = round(STAND * cfg.control_rate) + round(BLEND * cfg.control_rate)
    plan = _plan(demonstrator, feet, cfg, len(q_d))
    return MotionScene(h, demonstrator.name, demonstrator.source, q0, qpos0, feet,
                       fall_rule(h), cfg.control_rate, up, start, q_d, polygon, msp, alpha,
                       beta, cfg.reward.zmp_weight, plan, cfg.support.lead, Tally())


def _plan(demonstrator: Demonstrator, feet: FeetPlacement, cfg: HumanoidConfig, n: int
          ) -> SupportPlan:
    """The demonstrator's support plan on the experiment's clock (n samples)."""
    if not cfg.support.change:
        return double_support(n, SAMPLE_RATE)
    s = cfg.support
    limits = SupportLimits(s.lift_height, s.lift_speed, s.min_swing, s.reach_x,
                           cfg.stance.min_width, s.max_width, s.max_height)
    plan = support_plan(demonstrator.ankles, demonstrator.hips, demonstrator.tracks.fps,
                        SAMPLE_RATE, feet.scale, limits)
    return SupportPlan(plan.phase[:n], plan.swing[:n], plan.rate)

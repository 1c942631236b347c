"""The G1's deepest balanced squat, measured in MuJoCo: the lowest base height that is no fall.

A squat pose bends both knees by the same angle, the ankles as far as the shins may tilt
(half the knee, or the ankle's limit), and the hips so that the soles stay level; the pelvis
then pitches forward until the CoG is over the middle of the feet (:func:`squat_pose`). The
robot is sent from its standing pose into each squat of a ladder of knee angles (a raised-cosine
ramp, then a hold) and the squat holds when the robot does not fall (no body but the soles
touches the floor), every sole sensor still carries load at the end, and the sensors' CoP
(Eq. (67)) stays inside the support polygon. The deepest squat that holds gives the height of
the pelvis below which the robot has fallen (:func:`deepest_squat`): a balanced deep squat is
no fall, whatever its depth.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from core.balance.playback import FallRule, play_references
from core.balance.zmp import center_of_pressure, inside_polygon, support_polygon
from core.errors import InvalidParameter
from core.sim.humanoid import G1_JOINTS, Humanoid

__all__ = ["SquatDepth", "squat_pose", "holds_squat", "deepest_squat", "fall_rule",
           "SQUAT_KNEES", "FALL_MARGIN"]

SQUAT_KNEES = tuple(float(k) for k in np.round(np.arange(0.5, 2.55, 0.1), 2))
"""Knee angles [rad] of the squat ladder, shallow to deep (the knee's limit is 2.545 rad)."""
FALL_MARGIN = 0.03  # [m] the fall height lies this far below the deepest squat's pelvis
_RAMP, _HOLD, _RATE = 2.5, 1.5, 120.0  # [s], [s], [Hz]
_LOADED = 2.0  # [N] a sole sensor carries load above this force
_MAX_PITCH = 1.2  # [rad] the most the pelvis pitches forward to bring the CoG over the feet


@dataclass(frozen=True)
class SquatDepth:
    """The deepest squat the robot holds.

    Attributes:
        knee: its knee angle [rad].
        pelvis_height: the pelvis's height above the floor at the end of the hold [m].
        knees_tried: every knee angle of the ladder tried, shallow to deep [rad].
        held: whether each of them held.
    """

    knee: float
    pelvis_height: float
    knees_tried: tuple[float, ...]
    held: tuple[bool, ...]


def squat_pose(h: Humanoid, knee: float) -> tuple[np.ndarray, np.ndarray]:
    """Joints q (23,) [rad] and MuJoCo qpos of a squat with level soles, CoG over the feet.

    Args:
        h: the G1.
        knee: knee flexion [rad], within the knee's limits.

    Raises:
        InvalidParameter: the knee angle is outside the knee's limits.
    """
    k = G1_JOINTS.index("l_leg_knee_joint")
    if not h.lower[k] <= knee <= h.upper[k]:
        raise InvalidParameter(f"knee {knee} rad is outside the knee's limits "
                               f"[{h.lower[k]:.3f}, {h.upper[k]:.3f}] rad")
    a = G1_JOINTS.index("l_leg_ankle_pitch_joint")
    ankle = max(-knee / 2, h.lower[a] + 1e-3)
    lo, hi = 0.0, _MAX_PITCH  # the CoG moves forward as the pelvis pitches forward
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _pose(h, knee, ankle, mid)[2] < 0 else (lo, mid)
    q, qpos, _ = _pose(h, knee, ankle, 0.5 * (lo + hi))
    return q, qpos


def _pose(h: Humanoid, knee: float, ankle: float, pitch: float
          ) -> tuple[np.ndarray, np.ndarray, float]:
    """Squat joints, qpos with the soles on the floor, and the CoG's x minus the soles' middle."""
    q = h.stance_joints()
    for s in "lr":
        q[G1_JOINTS.index(f"{s}_leg_knee_joint")] = knee
        q[G1_JOINTS.index(f"{s}_leg_ankle_pitch_joint")] = ankle
        q[G1_JOINTS.index(f"{s}_leg_hip_pitch_joint")] = -knee - ankle - pitch
    quat = Rotation.from_rotvec([0.0, pitch, 0.0]).as_quat(scalar_first=True)
    qpos = h.qpos_from_joints(q, np.zeros(3), quat)
    data = _scratch(h)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(h.model, data)
    qpos[2] -= float(h.sole_points(data)[..., 2].min())
    data.qpos[:] = qpos
    mujoco.mj_kinematics(h.model, data)
    mujoco.mj_comPos(h.model, data)
    dx = float(data.subtree_com[h.base_body][0] - h.sole_points(data)[..., 0].mean())
    return q, qpos, dx


_DATA: dict[int, mujoco.MjData] = {}


def _scratch(h: Humanoid) -> mujoco.MjData:
    return _DATA.setdefault(id(h.model), mujoco.MjData(h.model))


def holds_squat(h: Humanoid, knee: float) -> tuple[bool, float]:
    """Whether the robot, sent from standing into the squat of ``knee``, holds it; pelvis z [m].

    Holding: no fall by contact (any body but the soles on the floor), every sole sensor loaded
    at the end, and the sensors' CoP inside the support polygon on every sample of the hold.
    """
    q0 = h.stance_joints()
    target, _ = squat_pose(h, knee)
    n_ramp, n_hold = round(_RAMP * _RATE), round(_HOLD * _RATE)
    w = 0.5 * (1.0 - np.cos(np.pi * np.arange(1, n_ramp + 1) / n_ramp))
    ref = np.vstack([q0 + w[:, None] * (target - q0), np.tile(target, (n_hold, 1))])
    rollout = play_references(h, h.standing_qpos(q0), ref, _RATE,
                              fall=FallRule(min_pelvis_height=0.0))
    pelvis = rollout.pelvis_height
    if rollout.fell:
        return False, float(pelvis[-1]) if len(pelvis) else 0.0
    hold = slice(n_ramp, None)
    forces, points = rollout.sole_forces[hold], rollout.sole_points[hold]
    cop = center_of_pressure(points.reshape(-1, 8, 3), forces.reshape(-1, 8))
    polygon = support_polygon(points[-1].reshape(-1, 3))
    held = bool((forces[-1] > _LOADED).all() and inside_polygon(cop, polygon).all())
    return held, float(pelvis[-1])


def deepest_squat(h: Humanoid, knees: tuple[float, ...] = SQUAT_KNEES) -> SquatDepth:
    """The deepest squat of the ladder ``knees`` (shallow to deep) that the robot holds.

    The deepest rung is tried first, then the ladder is bisected between the deepest rung known
    to hold and the shallowest known not to (a deeper squat needs more knee torque and more
    ankle tilt, so holding is taken to be monotonic in depth).

    Raises:
        InvalidParameter: the ladder is empty or its first squat does not hold.
    """
    if not knees:
        raise InvalidParameter("the squat ladder has no knee angle")
    tried: dict[int, tuple[bool, float]] = {}

    def attempt(i: int) -> bool:
        tried[i] = holds_squat(h, knees[i])
        return tried[i][0]

    lo, hi = -1, len(knees) - 1  # knees[lo] holds (-1: none known), knees[hi] to decide
    if not attempt(hi):
        while hi - lo > 1:
            mid = (lo + hi) // 2
            lo, hi = (mid, hi) if attempt(mid) else (lo, mid)
    else:
        lo = hi
    if lo < 0:
        raise InvalidParameter(f"the robot does not hold even the squat of knee {knees[0]} rad")
    order = sorted(tried)
    return SquatDepth(knees[lo], tried[lo][1], tuple(knees[i] for i in order),
                      tuple(tried[i][0] for i in order))


@cache
def _fall_height(timestep: float) -> float:
    return deepest_squat(Humanoid(timestep)).pelvis_height - FALL_MARGIN


def fall_rule(h: Humanoid) -> FallRule:
    """The fall rule of ``h``, its squat height measured once per process.

    A body other than the soles on the floor, or the pelvis below its deepest balanced squat's
    height minus :data:`FALL_MARGIN`.
    """
    return FallRule(min_pelvis_height=_fall_height(float(h.model.opt.timestep)))

"""The robot's stance placed from the demonstrator's: where the feet stand, within limits.

A person rarely stands with the feet side by side: a guard, a lunge, a relaxed stance staggers
them. The demonstrator's feet are read from the ankles (world positions [m], z up) in the
person's heading frame (x forward, perpendicular to the hip line; y left), each foot turned as
the person's (within ``max_yaw``), scaled by the ratio of the robot's leg length to the
person's and clamped to :class:`StanceLimits` (the robot's feet must neither collide nor stand
beyond a safe reach). The robot's starting configuration is then
found by inverse kinematics on the pinocchio model (:func:`stance_configuration`): both soles
flat on the floor at the placed positions, the CoG over the middle of the feet, and, in the
null space of those tasks, the legs as near as they can be to a hint (the retargeted first
posture of the demonstration).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from core.errors import InvalidData, InvalidParameter
from core.sim.humanoid import FOOT_BODIES, G1_JOINTS, Humanoid

__all__ = ["StanceLimits", "FeetPlacement", "heading", "demonstrated_feet", "place_feet",
           "stance_configuration", "ROBOT_LEG_LENGTH", "DEFAULT_WIDTH"]

ROBOT_LEG_LENGTH = 0.58  # [m] the G1's hip-to-ankle distance with the legs straight
DEFAULT_WIDTH = 0.236  # [m] lateral distance of the foot centres in the G1's default stance
_IK_ITERATIONS, _IK_TOLERANCE, _IK_DAMPING = 300, 1e-7, 1e-6


@dataclass(frozen=True)
class StanceLimits:
    """How far the robot's feet may be placed from each other (in the heading frame).

    Attributes:
        min_width: least lateral distance of the foot centres [m] (the soles must not touch).
        max_width: largest lateral distance [m].
        max_stagger: largest fore-aft distance [m] (a step the legs reach while both soles
            stay flat).
        max_yaw: the most a foot turns from the heading [rad].
    """

    min_width: float = 0.16
    max_width: float = 0.36
    max_stagger: float = 0.24
    max_yaw: float = 0.4

    def __post_init__(self) -> None:
        if not 0.0 < self.min_width <= self.max_width or self.max_stagger < 0.0:
            raise InvalidParameter(f"stance limits min_width {self.min_width} <= max_width "
                                   f"{self.max_width} (both > 0) and max_stagger "
                                   f"{self.max_stagger} >= 0 m are needed")


@dataclass(frozen=True)
class FeetPlacement:
    """Where the robot's feet stand, relative to the middle between them.

    Attributes:
        stagger: left foot's x minus the right foot's [m] (positive: left foot ahead).
        width: left foot's y minus the right foot's [m] (> 0).
        demonstrated: the person's (stagger, width) [m], unscaled, for reports.
        scale: robot leg length / the person's.
        yaw: (left, right) feet turned about z [rad] from the heading (positive: to the left).
    """

    stagger: float
    width: float
    demonstrated: tuple[float, float]
    scale: float
    yaw: tuple[float, float] = (0.0, 0.0)

    def offsets(self) -> np.ndarray:
        """Foot-centre offsets (2, 2) [m] of the left and right foot from their middle."""
        half = 0.5 * np.array([self.stagger, self.width])
        return np.array([half, -half])


def heading(l_hip: np.ndarray, r_hip: np.ndarray) -> float:
    """The person's heading [rad] about z: x forward is perpendicular to the hip line (r -> l).

    Raises:
        InvalidData: the hips coincide in the horizontal plane.
    """
    across = np.asarray(l_hip, dtype=float)[:2] - np.asarray(r_hip, dtype=float)[:2]
    if np.linalg.norm(across) < 1e-6:
        raise InvalidData("the hips coincide seen from above: no heading")
    return float(np.arctan2(-across[0], across[1]))


def demonstrated_feet(ankles: np.ndarray, hips: np.ndarray) -> tuple[tuple[float, float], float]:
    """The person's feet (stagger, width) [m] in the heading frame and leg length [m].

    Args:
        ankles: (2, 3) left and right ankle [m].
        hips: (2, 3) left and right hip joint [m].

    Raises:
        InvalidData: non-finite points, or hips that give no heading.
    """
    ankles, hips = np.asarray(ankles, dtype=float), np.asarray(hips, dtype=float)
    if not (np.isfinite(ankles).all() and np.isfinite(hips).all()):
        raise InvalidData("ankles and hips must be finite")
    yaw = heading(hips[0], hips[1])
    c, s = np.cos(yaw), np.sin(yaw)
    d = ankles[0, :2] - ankles[1, :2]
    local = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
    leg = float(np.mean(np.linalg.norm(hips - ankles, axis=1)))
    return (float(local[0]), float(local[1])), leg


def place_feet(demonstrated: tuple[float, float], person_leg: float,
               limits: StanceLimits = StanceLimits(), yaw: tuple[float, float] = (0.0, 0.0)
               ) -> FeetPlacement:
    """The robot's feet: the person's (stagger, width) scaled by the leg ratio, then clamped.

    ``yaw`` [rad], the person's feet turned from the heading, is clamped to ``max_yaw``.

    Raises:
        InvalidData: a person's leg length that is not positive.
    """
    if not person_leg > 0:
        raise InvalidData(f"the person's leg length {person_leg} m must be > 0")
    scale = ROBOT_LEG_LENGTH / person_leg
    stagger = float(np.clip(scale * demonstrated[0], -limits.max_stagger, limits.max_stagger))
    width = float(np.clip(scale * demonstrated[1], limits.min_width, limits.max_width))
    turned = tuple(float(np.clip(a, -limits.max_yaw, limits.max_yaw)) for a in yaw)
    return FeetPlacement(stagger, width, demonstrated, scale, (turned[0], turned[1]))


def _legs(h: Humanoid) -> np.ndarray:
    return np.array([i for i, n in enumerate(G1_JOINTS) if "_leg_" in n])


def stance_configuration(h: Humanoid, feet: FeetPlacement, hint: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Joints q (23,) [rad] and MuJoCo qpos (nq,) of the stance ``feet``, soles on the floor.

    Damped Gauss-Newton on the pinocchio model over the base and the 12 leg joints: primary
    tasks both foot frames (flat, heading +x, at ``feet``'s positions around the origin, at
    their standing height) and the CoG's x, y over the origin (the middle of the feet, which is
    the support polygon's centre for two congruent, parallel soles); secondary task the leg
    joints towards ``hint`` (23,) (its other joints are kept). Joints stay inside their limits;
    a placement may leave a leg joint at one (the back ankle of a wide stagger, at its
    dorsiflexion limit, when the hint asks for more): the balance controller holds such a
    joint there and keeps the feet with the others (:mod:`core.balance.controller`).

    Raises:
        InvalidData: the IK does not reach the feet within 1 mm (a placement out of reach).
    """
    model, data = h.pin_model, h.pin_model.createData()
    hint = np.clip(np.asarray(hint, dtype=float), h.lower + 1e-3, h.upper - 1e-3)
    standing = h.pin_configuration(h.standing_qpos(h.stance_joints()))
    pin.framesForwardKinematics(model, data, standing)
    ids = [model.getFrameId(FOOT_BODIES[s], pin.BODY) for s in "lr"]
    offsets = feet.offsets()
    goals = []
    for k, fid in enumerate(ids):
        goal = data.oMf[fid].copy()
        turn = pin.utils.rotate("z", feet.yaw[k])
        shift = turn[:2, :2] @ _sole_middle_offset(h, k)
        goal.translation = np.array([*offsets[k] + shift, goal.translation[2]])
        goal.rotation = turn @ goal.rotation
        goals.append(goal)
    q = standing.copy()
    q[h.pin_q_index] = np.where(np.isin(np.arange(h.njoints), _legs(h)), q[h.pin_q_index], hint)
    cols = np.concatenate([np.arange(6), h.pin_v_index[_legs(h)]])
    for k in range(_IK_ITERATIONS):
        err, jac = _tasks(model, data, q, ids, goals, cols)
        if np.linalg.norm(err) < _IK_TOLERANCE:
            break
        pulled = k < _IK_ITERATIONS // 2  # then the tasks alone: the damped null space leaks
        step = _step(jac, err, cols, h, q, hint if pulled else q[h.pin_q_index])
        v = np.zeros(model.nv)
        v[cols] = step
        q = pin.integrate(model, q, v)
        q[h.pin_q_index] = np.clip(q[h.pin_q_index], h.lower + 1e-3, h.upper - 1e-3)
    err, _ = _tasks(model, data, q, ids, goals, cols)
    if np.linalg.norm(err[:12]) > 1e-3:
        raise InvalidData(f"the stance stagger {feet.stagger:.3f} m, width {feet.width:.3f} m "
                          f"is out of the legs' reach (foot error {np.linalg.norm(err[:12]):.4f})")
    return q[h.pin_q_index].copy(), _qpos_on_floor(h, q)


def _sole_middle_offset(h: Humanoid, side: int) -> np.ndarray:
    """Horizontal offset (2,) [m] from a sole's sensor middle to its foot frame, standing."""
    data = mujoco.MjData(h.model)
    data.qpos[:] = h.standing_qpos(h.stance_joints())
    mujoco.mj_kinematics(h.model, data)
    foot = data.xpos[h.model.body(FOOT_BODIES["lr"[side]]).id][:2]
    return foot - h.sole_points(data)[side, :, :2].mean(axis=0)


def _tasks(model: pin.Model, data: pin.Data, q: np.ndarray, ids: list[int],
           goals: list[pin.SE3], cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Stacked errors (14,) of both feet (6 each, local log) and the CoG's x, y, and Jacobians."""
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    errs, jacs = [], []
    for fid, goal in zip(ids, goals, strict=True):
        err = pin.log6(data.oMf[fid].actInv(goal)).vector
        jl = pin.Jlog6(data.oMf[fid].actInv(goal))
        jf = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL)
        errs.append(err)
        jacs.append(jl @ jf)
    com = pin.centerOfMass(model, data, q)
    jcom = pin.jacobianCenterOfMass(model, data, q)
    errs.append(-com[:2])
    jacs.append(jcom[:2])
    return np.concatenate(errs), np.vstack(jacs)[:, cols]


def _step(jac: np.ndarray, err: np.ndarray, cols: np.ndarray, h: Humanoid, q: np.ndarray,
          hint: np.ndarray) -> np.ndarray:
    """Gauss-Newton step on the tasks; the legs' pull towards the hint in their null space."""
    jac_pinv = jac.T @ np.linalg.inv(jac @ jac.T + _IK_DAMPING * np.eye(len(jac)))
    primary = jac_pinv @ err
    null = np.eye(len(cols)) - jac_pinv @ jac
    pull = np.zeros(len(cols))
    legs = _legs(h)
    pull[6:] = 0.5 * (hint[legs] - q[h.pin_q_index[legs]])
    return primary + null @ pull


def _qpos_on_floor(h: Humanoid, q: np.ndarray) -> np.ndarray:
    """MuJoCo qpos of pinocchio configuration ``q``, lowered so the lowest sole touches."""
    qpos = np.zeros(h.model.nq)
    qpos[:3], qpos[3:7] = q[:3], q[[6, 3, 4, 5]]
    qpos[h.qpos_index] = q[h.pin_q_index]
    data = mujoco.MjData(h.model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(h.model, data)
    qpos[2] -= float(h.sole_points(data)[..., 2].min())
    return qpos

"""The real-time balance controller: one step of Eq. (63) per tracker sample (or faster).

It integrates a kinematic model of the robot (pinocchio) whose primary foot stays fixed: each
step computes J_CoG and J_F (Eqs. (59)-(61)), a CoG reference velocity towards the MSP
(:class:`~core.balance.task_priority.CoMReference`), projects the demonstrated joint velocities
into the null space of J_a (Eq. (63)), integrates, clips to the joint limits, and re-anchors the
base so that the primary foot does not drift. The output, joint positions (23,) [rad], is sent to
the robot's position servos.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from core.balance.task_priority import (
    CoMReference,
    augmented_jacobian,
    feet_fixed_jacobians,
    task_priority_velocity,
)
from core.balance.zmp import polygon_center, support_polygon
from core.errors import InvalidParameter, ShapeMismatch
from core.sim.humanoid import FOOT_BODIES, Humanoid

__all__ = ["BalanceGains", "BalanceController"]

_LIMIT_MARGIN = 1e-3  # [rad] kept from every joint limit


@dataclass(frozen=True)
class BalanceGains:
    """Gains of the balance controller.

    Attributes:
        k_q: imitation feedback [1 / s] in q'_d = dq_d/dt + k_q (q_d - q_r).
        k_com: CoG tracking of the reference [1 / s].
        k_foot: relative-foot drift correction [1 / s].
        poles: closed-loop poles of the CoG reference [1 / s].
        margin: the reference ZMP stays this far inside the support polygon [m].
        primary: the primary (fixed) foot, "l" or "r" (it does not matter which, Section 3.1.1).
    """

    k_q: float = 10.0
    k_com: float = 10.0
    k_foot: float = 10.0
    poles: tuple[float, float] = (-4.0, -4.0)
    margin: float = 0.02
    primary: str = "l"


class BalanceController:
    """Task-priority control of the CoG (priority) and the demonstrated joints (null space)."""

    def __init__(self, humanoid: Humanoid, qpos0: np.ndarray,
                 gains: BalanceGains = BalanceGains()) -> None:
        """Start from the standing MuJoCo configuration ``qpos0`` (nq,) with both feet down."""
        if gains.primary not in FOOT_BODIES:
            raise InvalidParameter(f"primary foot {gains.primary!r} is not one of 'l', 'r'")
        self.h, self.gains = humanoid, gains
        self.model, self.data = humanoid.pin_model, humanoid.pin_model.createData()
        secondary = "r" if gains.primary == "l" else "l"
        self.primary = self.model.getFrameId(FOOT_BODIES[gains.primary], pin.BODY)
        self.secondary = self.model.getFrameId(FOOT_BODIES[secondary], pin.BODY)
        self.q = humanoid.pin_configuration(qpos0)
        pin.framesForwardKinematics(self.model, self.data, self.q)
        self.anchor = self.data.oMf[self.primary].copy()
        self.feet_goal = self.anchor.actInv(self.data.oMf[self.secondary])
        self.polygon = self._stance_polygon(qpos0)
        self.msp = polygon_center(self.polygon)
        com = pin.centerOfMass(self.model, self.data, self.q)
        self.reference = CoMReference(com[:2], self.polygon, self.msp, gains.poles, gains.margin)

    def _stance_polygon(self, qpos0: np.ndarray) -> np.ndarray:
        data = mujoco.MjData(self.h.model)
        data.qpos[:] = qpos0
        mujoco.mj_kinematics(self.h.model, data)
        return support_polygon(self.h.sole_points(data).reshape(-1, 3))

    @property
    def joints(self) -> np.ndarray:
        """Current joint reference q_r (23,) [rad]."""
        return self.q[self.h.pin_q_index].copy()

    def step(self, q_d: np.ndarray, qdot_d: np.ndarray, dt: float) -> np.ndarray:
        """One control step, Eq. (63).

        Args:
            q_d: demonstrated joints (23,) [rad] at the end of the step.
            qdot_d: demonstrated joint velocities (23,) [rad / s].
            dt: step [s], > 0.

        Returns:
            The joint reference q_r (23,) [rad] for the servos.
        """
        n = self.h.njoints
        if q_d.shape != (n,) or qdot_d.shape != (n,):
            raise ShapeMismatch(f"q_d {q_d.shape} and qdot_d {qdot_d.shape} must be ({n},)")
        if dt <= 0:
            raise InvalidParameter(f"dt {dt} s must be > 0")
        jac = feet_fixed_jacobians(self.model, self.data, self.q, self.h.pin_v_index,
                                   self.primary, self.secondary)
        xdot_a = np.concatenate([self._com_velocity(jac.com_position, dt), self._feet_velocity()])
        j_a = augmented_jacobian(jac.com[:2], jac.feet)
        qdot_imitate = qdot_d + self.gains.k_q * (q_d - self.joints)
        qdot_r = task_priority_velocity(j_a, xdot_a, qdot_imitate)
        self._integrate(qdot_r, jac.base @ qdot_r, dt)
        return self.joints

    def nullspace_part(self, dq: np.ndarray) -> np.ndarray:
        """(I - J_a^+ J_a) dq (23,), Eq. (63), at the current configuration.

        The part of a joint change ``dq`` (23,) [rad] that moves neither the horizontal CoG nor
        the secondary foot (to first order).
        """
        jac = feet_fixed_jacobians(self.model, self.data, self.q, self.h.pin_v_index,
                                   self.primary, self.secondary)
        j_a = augmented_jacobian(jac.com[:2], jac.feet)
        return dq - np.linalg.pinv(j_a, rcond=1e-6) @ (j_a @ dq)

    def com_shift_map(self) -> np.ndarray:
        """J_a^+ restricted to the CoG rows (23, 2), Eqs. (61)-(62), at the current configuration.

        ``com_shift_map() @ dc`` is the smallest joint change [rad] that moves the horizontal CoG
        by ``dc`` (2,) [m] while the feet keep their relative pose (to first order): the
        controller's own way of moving the CoG, reused to shift its reference.
        """
        jac = feet_fixed_jacobians(self.model, self.data, self.q, self.h.pin_v_index,
                                   self.primary, self.secondary)
        j_a = augmented_jacobian(jac.com[:2], jac.feet)
        return np.linalg.pinv(j_a, rcond=1e-6)[:, :2]

    def _com_velocity(self, com: np.ndarray, dt: float) -> np.ndarray:
        height = com[2] - self.anchor.translation[2]
        velocity = self.reference.step(height, dt)
        return velocity + self.gains.k_com * (self.reference.position - com[:2])

    def _feet_velocity(self) -> np.ndarray:
        relative = self.data.oMf[self.primary].actInv(self.data.oMf[self.secondary])
        lin = relative.translation - self.feet_goal.translation
        ang = pin.log3(relative.rotation @ self.feet_goal.rotation.T)
        return -self.gains.k_foot * np.concatenate([lin, ang])

    def _integrate(self, qdot_r: np.ndarray, v_base: np.ndarray, dt: float) -> None:
        v = np.zeros(self.model.nv)
        v[:6], v[self.h.pin_v_index] = v_base, qdot_r
        q = pin.integrate(self.model, self.q, v * dt)
        q[self.h.pin_q_index] = np.clip(q[self.h.pin_q_index], self.h.lower + _LIMIT_MARGIN,
                                        self.h.upper - _LIMIT_MARGIN)
        pin.framesForwardKinematics(self.model, self.data, q)
        base = pin.XYZQUATToSE3(q[:7])
        fix = self.anchor * self.data.oMf[self.primary].inverse()
        q[:7] = pin.SE3ToXYZQUAT(fix * base)
        self.q = q

    def base_qpos(self) -> np.ndarray:
        """The kinematic model's base pose as MuJoCo's (x, y, z, qw, qx, qy, qz) (7,)."""
        return np.concatenate([self.q[:3], self.q[[6, 3, 4, 5]]])

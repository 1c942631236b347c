"""The real-time balance controller: one step of Eq. (63) per tracker sample (or faster).

It integrates a kinematic model of the robot (pinocchio) whose primary foot stays fixed: each
step computes J_CoG and J_F (Eqs. (59)-(61)), a CoG reference velocity towards the MSP
(:class:`~core.balance.task_priority.CoMReference`), projects the demonstrated joint velocities
into the null space of J_a (Eq. (63)), integrates, clips to the joint limits, and re-anchors the
base so that the primary foot does not drift. The output, joint positions (23,) [rad], is sent to
the robot's position servos.

Changing support (beyond the thesis, :mod:`core.balance.support`): each step may name a
:class:`Support`, the planned phase and the support the CoG is to be brought over. The CoG
reference then converges to the centre of that support's polygon (one sole, or both), its ZMP
kept inside the polygon of the feet that are down; a foot is
lifted only once the CoG reference and the model's CoG lie inside the stance sole's polygon
(shrunk by the margin), so the CoG is over the stance foot before the foot leaves the ground.
In single support the stance foot is the fixed (primary) one and J_F's task drives the swing
foot to the planned place relative to it; at touchdown both feet hold their relative pose
again. The controller's phase, which may lag the plan, is :attr:`BalanceController.phase`.

Joint limits (a stated choice; the thesis does not say): a joint is never sent past its range
(less a margin), and the limits rank below the priority tasks only in that they are kept
first: a joint that Eq. (63)'s velocity would take past a limit within the step is held at
the velocity that brings it to the limit, and Eq. (63) is solved again over the other joints
with the held joints' contribution taken out of x'_a (saturation in the null space, Flacco,
De Luca and Khatib 2012), until no free joint is pushed past a limit. The CoG and the feet thus
hold whenever the free joints can realise them. Clipping the integrated joints instead would
leave the feet task to a joint that cannot move: a demonstration whose leg asks for more than
the robot's range (the back ankle of a staggered stance, placed at its dorsiflexion limit)
would tilt that foot against the other, and the robot would rock off the sole's edge.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from core.balance.support import DOUBLE, LEFT, RIGHT
from core.balance.task_priority import (
    CoMReference,
    augmented_jacobian,
    feet_fixed_jacobians,
    pinv_solve,
    task_priority_velocity,
)
from core.balance.zmp import inside_polygon, polygon_center, support_polygon
from core.errors import InvalidParameter, ShapeMismatch
from core.sim.humanoid import FOOT_BODIES, Humanoid

__all__ = ["BalanceGains", "BalanceController", "Support"]

_LIMIT_MARGIN = 1e-3  # [rad] kept from every joint limit
_SIDE = {LEFT: "l", RIGHT: "r"}
_MAX_FOOT_SPEED = 1.0  # [m / s] the swing foot's commanded speed at most


@dataclass(frozen=True)
class Support:
    """The planned support at one control step.

    Attributes:
        phase: :data:`~core.balance.support.DOUBLE`, ``LEFT`` or ``RIGHT`` (stance foot).
        shift: the support whose polygon the CoG is to be over (the coming stance foot
            ahead of a lift).
        swing: (3,) [m] the swing foot's target relative to the stance foot, in the world
            frame (the robot's heading at the start: x forward, z up); used in single support.
    """

    phase: int
    shift: int
    swing: np.ndarray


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
        self._foot_frames = {side: self.model.getFrameId(FOOT_BODIES[side], pin.BODY)
                             for side in "lr"}
        self.q = humanoid.pin_configuration(qpos0)
        self._lower = humanoid.lower + _LIMIT_MARGIN
        self._upper = humanoid.upper - _LIMIT_MARGIN
        pin.framesForwardKinematics(self.model, self.data, self.q)
        self.anchor = self.data.oMf[self.primary].copy()
        self.feet_goal = self.anchor.actInv(self.data.oMf[self.secondary])
        self.sole_offsets = self._sole_offsets(qpos0)
        self.polygon = self._stance_polygon(qpos0)
        self.msp = polygon_center(self.polygon)
        self.phase = DOUBLE
        self._polygons: dict[int, np.ndarray] = {}
        self._centres: dict[int, np.ndarray] = {}
        self._hull_orders: dict[int, np.ndarray] = {}
        com = pin.centerOfMass(self.model, self.data, self.q)
        self.reference = CoMReference(com[:2], self.polygon, self.msp, gains.poles, gains.margin)

    def _stance_polygon(self, qpos0: np.ndarray) -> np.ndarray:
        data = mujoco.MjData(self.h.model)
        data.qpos[:] = qpos0
        mujoco.mj_kinematics(self.h.model, data)
        return support_polygon(self.h.sole_points(data).reshape(-1, 3))

    def _sole_offsets(self, qpos0: np.ndarray) -> dict[str, np.ndarray]:
        """Each sole's sensor points (4, 3) [m] in its foot frame (MuJoCo at ``qpos0``)."""
        data = mujoco.MjData(self.h.model)
        data.qpos[:] = qpos0
        mujoco.mj_kinematics(self.h.model, data)
        points = self.h.sole_points(data)
        out = {}
        for k, side in enumerate("lr"):
            body = self.h.model.body(FOOT_BODIES[side]).id
            rot = data.xmat[body].reshape(3, 3)
            out[side] = (points[k] - data.xpos[body]) @ rot
        return out

    def sole_polygon(self, support: int) -> np.ndarray:
        """The model's support polygon (M, 2) [m] of ``support``: one sole or both."""
        return support_polygon(self._sole_points(support))

    def _sole_points(self, support: int) -> np.ndarray:
        """The model's sole sensor points (4 or 8, 3) [m] of ``support`` in the world."""
        sides = "lr" if support == DOUBLE else _SIDE[support]
        points = []
        for side in sides:
            placement = self.data.oMf[self._foot_frames[side]]
            points.append(self.sole_offsets[side] @ placement.rotation.T + placement.translation)
        return np.concatenate(points) if len(points) > 1 else points[0]

    def _sole_hull(self, stance: int) -> np.ndarray:
        """:meth:`sole_polygon` of one sole (4, 2), its vertex order kept while it holds.

        A sole's four sensor points are all vertices of their hull; while the kept cyclic
        order still turns left at every vertex it is that hull (the same edges as
        :func:`~core.balance.zmp.support_polygon`'s, possibly from another first vertex), and
        the hull is computed again otherwise.
        """
        points = self._sole_points(stance)[:, :2]
        order = self._hull_orders.get(stance)
        if order is not None and _turns_left(points[order]):
            return points[order]
        polygon = support_polygon(points)
        if len(polygon) == len(points):
            self._hull_orders[stance] = np.array(
                [np.flatnonzero((points == vertex).all(axis=1))[0] for vertex in polygon])
        return polygon

    @property
    def joints(self) -> np.ndarray:
        """Current joint reference q_r (23,) [rad] (a copy)."""
        return self.q[self.h.pin_q_index]

    def step(self, q_d: np.ndarray, qdot_d: np.ndarray, dt: float,
             support: Support | None = None) -> np.ndarray:
        """One control step, Eq. (63).

        Args:
            q_d: demonstrated joints (23,) [rad] at the end of the step.
            qdot_d: demonstrated joint velocities (23,) [rad / s].
            dt: step [s], > 0.
            support: the planned support (None: both feet down, as in the thesis).

        Returns:
            The joint reference q_r (23,) [rad] for the servos.
        """
        n = self.h.njoints
        if q_d.shape != (n,) or qdot_d.shape != (n,):
            raise ShapeMismatch(f"q_d {q_d.shape} and qdot_d {qdot_d.shape} must be ({n},)")
        if dt <= 0:
            raise InvalidParameter(f"dt {dt} s must be > 0")
        if support is not None:
            self._follow(support)
        jac = feet_fixed_jacobians(self.model, self.data, self.q, self.h.pin_v_index,
                                   self.primary, self.secondary)
        xdot_a = np.concatenate([self._com_velocity(jac.com_position, dt),
                                 self._feet_velocity(dt)])
        j_a = np.concatenate([jac.com[:2], jac.feet])  # Eq. (61)
        qdot_imitate = qdot_d + self.gains.k_q * (q_d - self.joints)
        qdot_r = task_priority_velocity(j_a, xdot_a, qdot_imitate)
        qdot_r = self._within_limits(j_a, xdot_a, qdot_imitate, qdot_r, dt)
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
        return dq - pinv_solve(j_a, j_a @ dq)

    def com_shift_map(self) -> np.ndarray:
        """J_a^+ restricted to the CoG rows (23, 2), Eqs. (61)-(62), at the current configuration.

        ``com_shift_map() @ dc`` is the smallest joint change [rad] that moves the horizontal CoG
        by ``dc`` (2,) [m] while the feet keep their relative pose (to first order): the
        controller's own way of moving the CoG, reused to shift its reference.
        """
        jac = feet_fixed_jacobians(self.model, self.data, self.q, self.h.pin_v_index,
                                   self.primary, self.secondary)
        j_a = augmented_jacobian(jac.com[:2], jac.feet)
        return pinv_solve(j_a, np.eye(len(j_a))[:, :2])

    def _com_velocity(self, com: np.ndarray, dt: float) -> np.ndarray:
        height = com[2] - self.anchor.translation[2]
        velocity = self.reference.step(height, dt)
        return velocity + self.gains.k_com * (self.reference.position - com[:2])

    def _feet_velocity(self, dt: float) -> np.ndarray:
        relative = self.data.oMf[self.primary].actInv(self.data.oMf[self.secondary])
        lin = -self.gains.k_foot * (relative.translation - self.feet_goal.translation)
        if self.phase != DOUBLE:
            speed = float(np.linalg.norm(lin))
            lin *= min(1.0, _MAX_FOOT_SPEED / max(speed, 1e-12))
        ang = pin.log3(relative.rotation @ self.feet_goal.rotation.T)
        return np.concatenate([lin, -self.gains.k_foot * ang])

    def _follow(self, support: Support) -> None:
        """Move to the planned phase when it is safe; aim the CoG and the swing foot."""
        if support.phase != self.phase:
            if self.phase != DOUBLE:
                self._touch_down()
            elif self._over(support.phase):
                self._lift(support.phase)
        target = support.shift if self.phase == DOUBLE else self.phase
        self.reference.polygon = self._polygon(self.phase)  # the ZMP stays in the support
        self.reference.msp = self._centre(target)
        if self.phase != DOUBLE:
            self.feet_goal.translation = self._in_primary(support.swing)

    def _polygon(self, support: int) -> np.ndarray:
        """:meth:`sole_polygon`, kept until the phase changes (the feet down do not move)."""
        if support not in self._polygons:
            self._polygons[support] = self.sole_polygon(support)
        return self._polygons[support]

    def _centre(self, support: int) -> np.ndarray:
        """The centre of :meth:`_polygon`, kept with it."""
        if support not in self._centres:
            self._centres[support] = polygon_center(self._polygon(support))
        return self._centres[support]

    def _over(self, stance: int) -> bool:
        """Whether the CoG reference and the model's CoG are inside the stance sole (shrunk)."""
        polygon = self._sole_hull(stance)
        com = pin.centerOfMass(self.model, self.data, self.q)[:2]
        points = np.array([self.reference.position, com])
        return bool(inside_polygon(points, polygon, self.gains.margin / 2).all())

    def _lift(self, stance: int) -> None:
        """Single support on ``stance``: it becomes the fixed foot, the other may move."""
        if FOOT_BODIES[_SIDE[stance]] != self.model.frames[self.primary].name:
            self.primary, self.secondary = self.secondary, self.primary
            self.anchor = self.data.oMf[self.primary].copy()
        self.feet_goal = self.anchor.actInv(self.data.oMf[self.secondary])
        self.phase = stance
        self._polygons, self._centres = {}, {}

    def _touch_down(self) -> None:
        """Both feet down: the swing foot set level with the stance foot, held there."""
        relative = self.data.oMf[self.primary].actInv(self.data.oMf[self.secondary])
        self.feet_goal = pin.SE3(self.feet_goal.rotation, relative.translation * [1, 1, 0])
        self.phase = DOUBLE
        self._polygons, self._centres = {}, {}

    def _in_primary(self, swing: np.ndarray) -> np.ndarray:
        """A world vector (3,) expressed in the primary foot's frame."""
        return self.data.oMf[self.primary].rotation.T @ np.asarray(swing, dtype=float)

    def _within_limits(self, j_a: np.ndarray, xdot_a: np.ndarray, qdot_d: np.ndarray,
                       qdot_r: np.ndarray, dt: float) -> np.ndarray:
        """q'_r with no joint leaving its limits in this step, the tasks kept by the others.

        A joint whose velocity would take it past a limit (less :data:`_LIMIT_MARGIN`) is held
        at the velocity that brings it to the limit, and Eq. (63) is solved again over the
        free joints, the held joints' task velocities subtracted from x'_a, until none is
        pushed past its limit (saturation in the null space, Flacco et al. 2012). Clipping
        alone would break the priority tasks: a leg held at a limit by clipping tilts its foot
        against the other.
        """
        q = self.q[self.h.pin_q_index]
        reached = q + dt * qdot_r
        if (reached >= self._lower).all() and (reached <= self._upper).all():
            return qdot_r  # the common case: no joint at a limit
        v_min, v_max = (self._lower - q) / dt, (self._upper - q) / dt
        held = np.zeros(len(q), dtype=bool)
        while True:
            over = ((qdot_r < v_min) | (qdot_r > v_max)) & ~held
            if not over.any() or (over | held).all():
                return qdot_r
            held |= over
            out = np.where(held, np.minimum(np.maximum(qdot_r, v_min), v_max), 0.0)
            free = ~held
            task = xdot_a - j_a[:, held] @ out[held]
            out[free] = task_priority_velocity(j_a[:, free], task, qdot_d[free])
            qdot_r = out

    def _integrate(self, qdot_r: np.ndarray, v_base: np.ndarray, dt: float) -> None:
        v = np.zeros(self.model.nv)
        v[:6], v[self.h.pin_v_index] = v_base, qdot_r
        q = pin.integrate(self.model, self.q, v * dt)
        index = self.h.pin_q_index
        q[index] = np.minimum(np.maximum(q[index], self._lower), self._upper)
        pin.framesForwardKinematics(self.model, self.data, q)
        base = pin.XYZQUATToSE3(q[:7])
        fix = self.anchor * self.data.oMf[self.primary].inverse()
        q[:7] = pin.SE3ToXYZQUAT(fix * base)
        self.q = q

    def base_qpos(self) -> np.ndarray:
        """The kinematic model's base pose as MuJoCo's (x, y, z, qw, qx, qy, qz) (7,)."""
        return np.concatenate([self.q[:3], self.q[[6, 3, 4, 5]]])


def _turns_left(polygon: np.ndarray) -> bool:
    """Whether a closed polygon (M, 2) turns strictly left at every vertex."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    after = np.roll(edges, -1, axis=0)
    return bool((edges[:, 0] * after[:, 1] - edges[:, 1] * after[:, 0] > 0.0).all())

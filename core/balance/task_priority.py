"""Balance while imitating: the task-priority controller of Section 3.1.1, Eqs. (58)-(63).

Notation: q (23,) are the actuated joints (order ``core.sim.humanoid.G1_JOINTS``) [rad]; the
floating base is not a control variable: it follows from keeping the primary foot fixed.

* ``J_CoG`` (2 or 3, 23): CoG velocity in the world frame per joint velocity, with the soles fixed
  (Eq. (59)). Sugihara's mapping is computed here by eliminating the base velocity v_b from the
  primary-foot constraint J_P,b v_b + J_P,q q' = 0, i.e. v_b = -J_P,b^-1 J_P,q q'; this is the
  same matrix as Eq. (59) (tests compare it with finite differences of the CoG while the primary
  foot is held still).
* ``J_F`` (6, 23): velocity of the secondary foot in the primary foot's frame (Eq. (61)).
* ``J_a = [J_CoG; J_F]``, ``x'_a = [x'_CoG_ref; 0]`` (Eq. (61)) and
  ``q'_r = J_a^+ x'_a + (I - J_a^+ J_a) q'_d`` (Eqs. (62)-(63)).

Speed: J_a has full row rank on the G1's stances (condition 12-25 on the clips), so
J_a^+ = J_a^T (J_a J_a^T)^-1, and J_a^+ r is one Cholesky solve of the 8 x 8 Gram matrix
(:func:`pinv_solve`) instead of an SVD of J_a; that is np.linalg.pinv (cut at 1e-6 of the largest
singular value) to round-off whenever no singular value is cut. When the Gram matrix's estimated
reciprocal condition is below 1e-8 (J_a's condition above about 1e4, still 100 times short of
the cut), the SVD is taken instead.

Choices (stated, not in the thesis): only the horizontal CoG (x, y) is constrained, so that a
squat (vertical CoG motion) passes through the null space; the relative-foot row of x'_a carries a
small drift correction ``-k_foot * error`` (zero error gives the thesis's 0); the demonstrated
velocity is q'_d = dq_d/dt + k_q (q_d - q_r), so the imitation does not drift.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from core.balance.zmp import GRAVITY, polygon_center, polygon_radius
from core.errors import InvalidParameter, ShapeMismatch

__all__ = [
    "FeetFixedJacobians",
    "feet_fixed_jacobians",
    "augmented_jacobian",
    "nullspace_projector",
    "task_priority_velocity",
    "pinv_solve",
    "pole_placement_gains",
    "CoMReference",
]


_FRAME = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class FeetFixedJacobians:
    """Jacobians with the primary foot fixed in the world.

    Attributes:
        com: CoG Jacobian J_CoG (3, n) in the world frame, Eq. (59).
        feet: relative foot Jacobian J_F (6, n): secondary foot's (linear, angular) velocity in
            the primary foot's frame.
        base: base velocity (6, n) in pinocchio's free-flyer coordinates per joint velocity.
        com_position: CoG (3,) [m] in the world frame.
    """

    com: np.ndarray
    feet: np.ndarray
    base: np.ndarray
    com_position: np.ndarray


def feet_fixed_jacobians(model: pin.Model, data: pin.Data, q: np.ndarray, v_index: np.ndarray,
                         primary: int, secondary: int) -> FeetFixedJacobians:
    """CoG and relative-foot Jacobians with the primary foot fixed, Eqs. (59)-(61).

    Args:
        model: pinocchio model with a free-flyer root.
        data: its data (overwritten).
        q: pinocchio configuration (nq,).
        v_index: indices (n,) of the actuated joints in pinocchio's velocity vector.
        primary: frame id of the primary (fixed) foot.
        secondary: frame id of the other foot.

    Returns:
        The Jacobians w.r.t. the actuated joint velocities.
    """
    jcom = pin.jacobianCenterOfMass(model, data, q, False)
    pin.computeJointJacobians(model, data)
    pin.updateFramePlacements(model, data)
    jp = pin.getFrameJacobian(model, data, primary, _FRAME)
    _, _, solved, info = lapack.dgesv(jp[:, :6], jp[:, v_index])
    if info != 0:
        raise InvalidParameter(f"the primary foot's base Jacobian is singular (dgesv info {info})")
    base = -solved
    rows = np.concatenate([jcom, pin.getFrameJacobian(model, data, secondary, _FRAME)])
    rows = rows[:, v_index] + rows[:, :6] @ base  # (9, n): CoG, then the secondary foot
    rot = data.oMf[primary].rotation.T
    return FeetFixedJacobians(com=rows[:3],
                              feet=np.concatenate([rot @ rows[3:6], rot @ rows[6:]]),
                              base=base, com_position=data.com[0].copy())


def augmented_jacobian(j_com: np.ndarray, j_feet: np.ndarray) -> np.ndarray:
    """J_a = [J_CoG; J_F] (k + 6, n), Eq. (61)."""
    if j_com.shape[1] != j_feet.shape[1]:
        raise ShapeMismatch(f"J_CoG {j_com.shape} and J_F {j_feet.shape} differ in columns")
    return np.vstack([j_com, j_feet])


def nullspace_projector(j_a: np.ndarray, j_a_pinv: np.ndarray | None = None) -> np.ndarray:
    """I - J_a^+ J_a (n, n), the projector onto the null space of J_a, Eq. (63)."""
    pinv = np.linalg.pinv(j_a) if j_a_pinv is None else j_a_pinv
    return np.eye(j_a.shape[1]) - pinv @ j_a


def task_priority_velocity(j_a: np.ndarray, xdot_a: np.ndarray, qdot_d: np.ndarray
                           ) -> np.ndarray:
    """q'_r = J_a^+ x'_a + (I - J_a^+ J_a) q'_d (n,), Eq. (63).

    Args:
        j_a: augmented Jacobian (m, n).
        xdot_a: task velocity (m,): [x'_CoG_ref; relative foot velocity].
        qdot_d: demonstrated joint velocities (n,) [rad / s].

    Returns:
        Joint velocity reference (n,) [rad / s]; balance has priority over imitation.
    """
    if xdot_a.shape != (j_a.shape[0],) or qdot_d.shape != (j_a.shape[1],):
        raise ShapeMismatch(f"J_a {j_a.shape}, x'_a {xdot_a.shape}, q'_d {qdot_d.shape} disagree")
    return qdot_d + pinv_solve(j_a, xdot_a - j_a @ qdot_d)


_PINV_RCOND = 1e-6  # np.linalg.pinv's cut, relative to the largest singular value
_GRAM_RCOND = 1e-8  # below this estimated reciprocal condition of J J^T: the SVD


def pinv_solve(j: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """J^+ rhs (n,) or (n, k) for J (m, n) and rhs (m,) or (m, k), Eq. (62).

    By Cholesky of J J^T (m, m): J^+ = J^T (J J^T)^-1 for J of full row rank. When J J^T is
    ill-conditioned (estimated reciprocal condition below 1e-8, or not positive definite)
    np.linalg.pinv (cut at 1e-6) is applied instead, so rank-deficient J are handled as by the
    SVD.
    """
    gram = j @ j.T
    chol, info = lapack.dpotrf(gram)
    if info == 0:
        # ||G||_1 <= m max_i G_ii for a positive definite G: the estimate errs to the SVD side
        rcond, info = lapack.dpocon(chol, len(gram) * float(gram.diagonal().max()))
        if info == 0 and rcond >= _GRAM_RCOND:
            y, info = lapack.dpotrs(chol, rhs)
            if info == 0:
                return j.T @ y
    return np.linalg.pinv(j, rcond=_PINV_RCOND) @ rhs


def pole_placement_gains(poles: tuple[float, float], omega: float) -> tuple[float, float]:
    """ZMP feedback gains (k1, k2) placing the poles of the inverted pendulum (55)-(57).

    With p = x_MSP + k1 (x - x_MSP) + k2 x' and x'' = omega^2 (x - p), the closed loop is
    x'' + omega^2 k2 x' - omega^2 (1 - k1) (x - x_MSP) = 0, with roots ``poles``.

    Args:
        poles: two real closed-loop poles [1 / s], < 0.
        omega: pendulum frequency [rad / s], Eq. (57).
    """
    if any(p >= 0 for p in poles):
        raise InvalidParameter(f"poles {poles} must be negative (stable)")
    if omega <= 0:
        raise InvalidParameter(f"omega {omega} must be > 0")
    w2 = omega * omega
    return 1.0 + poles[0] * poles[1] / w2, -(poles[0] + poles[1]) / w2


class CoMReference:
    """A CoG reference that converges to the MSP with its ZMP kept inside the support polygon.

    Each step chooses the reference's ZMP by pole placement, clips it into the polygon (shrunk
    by ``margin``), and integrates the pendulum x'' = omega^2 (x - p), Eqs. (55)-(57).
    """

    def __init__(self, start: np.ndarray, polygon: np.ndarray, msp: np.ndarray,
                 poles: tuple[float, float] = (-4.0, -4.0), margin: float = 0.02) -> None:
        """Start at rest at ``start`` (2,) [m]; ``polygon`` (M, 2), ``msp`` (2,) [m]."""
        self.position = np.asarray(start, dtype=float)[:2].copy()
        self.velocity = np.zeros(2)
        self.polygon, self.msp, self.poles, self.margin = polygon, np.asarray(msp), poles, margin
        self.zmp = self.position.copy()
        self._region: tuple[np.ndarray, ...] | None = None
        self._region_of: np.ndarray | None = None

    def step(self, height: float, dt: float) -> np.ndarray:
        """Advance by ``dt`` [s] with the CoG at ``height`` [m]; return the velocity (2,) [m/s]."""
        omega = math.sqrt(GRAVITY / float(height))
        k1, k2 = pole_placement_gains(self.poles, omega)
        zmp = self.msp + k1 * (self.position - self.msp) + k2 * self.velocity
        self.zmp = self._project(zmp)
        self.velocity = self.velocity + (omega * omega) * (self.position - self.zmp) * dt
        self.position = self.position + self.velocity * dt
        return self.velocity.copy()

    def _project(self, point: np.ndarray) -> np.ndarray:
        """:func:`~core.balance.zmp.project_to_polygon`, its edges kept for the same polygon.

        The shrunk polygon is computed again only when ``self.polygon`` is another object.
        """
        if self._region is None or self._region_of is not self.polygon:
            shrunk = _shrunk(self.polygon, self.margin)
            starts, seg = shrunk, np.roll(shrunk, -1, axis=0) - shrunk
            normals = np.stack([-seg[:, 1], seg[:, 0]], axis=1)
            self._region = (starts, seg, normals, (seg * seg).sum(axis=1),
                            np.einsum("mk,mk->m", starts, normals))
            self._region_of = self.polygon
        starts, seg, normals, length2, offsets = self._region
        if (normals @ point >= offsets).all():  # inside every edge's line
            return point.copy()
        s = np.clip(np.einsum("mk,mk->m", point - starts, seg) / length2, 0.0, 1.0)
        candidates = starts + s[:, None] * seg
        return candidates[np.argmin(np.sum((candidates - point) ** 2, axis=1))]


def _shrunk(polygon: np.ndarray, margin: float) -> np.ndarray:
    """The polygon scaled about its centre so that its vertices move in by ``margin`` [m]."""
    poly = np.asarray(polygon, dtype=float)
    centre = polygon_center(poly)
    scale = 1.0 - margin / max(polygon_radius(poly), 1e-12)
    if scale <= 0:
        raise InvalidParameter(f"margin {margin} m is larger than the polygon (d(MSP) "
                               f"{polygon_radius(poly):.4f} m)")
    return centre + scale * (poly - centre)

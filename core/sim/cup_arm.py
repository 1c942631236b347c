"""A 7-DOF arm of the KUKA LWR / iiwa class holding a cup (thesis Sec. 4.4), MuJoCo + pinocchio.

No iiwa ships in the installed packages (robosuite-models has G1, H1, Z1, ... but not robosuite's
iiwa), so the arm is built here: ``assets/cup_arm.xml`` has the iiwa 14's link lengths (0.36 m
base to shoulder, 0.42 m to the elbow, 0.40 m to the wrist, 0.126 m to the flange), its joint
axes (z, y, z, -y, z, y, z) and joint limits, and approximate link masses. The one MJCF file is
loaded by MuJoCo (the scene) and by pinocchio (``pin.buildModelFromMJCF``, the kinematics of the
IK); joints are matched by name. tests/sim/test_cup_arm.py checks that both give the same cup
pose at random configurations.

The cup (radius 0.04 m, inner height 0.10 m) is held 0.10 m in front of the flange with its axis
along the flange's -x. Frame ``cup`` is the centre of the cup's bottom, z along the cup's axis.
The arm carries it upright: the IK tracks the cup's position and keeps its orientation at
R_world_cup = I (6-D task, damped least squares, one redundant DOF pulled towards a rest
posture in the null space), so the cup only translates, as the slosh model
(:mod:`core.sim.slosh`) assumes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from core.errors import InvalidData, InvalidParameter, ShapeMismatch

__all__ = ["CUP_ARM_JOINTS", "CupArm", "IkResult", "cup_arm_mjcf_path"]

CUP_ARM_JOINTS: tuple[str, ...] = ("a1", "a2", "a3", "a4", "a5", "a6", "a7")
"""Joint names in the order of every joint vector q (7,)."""

REST_POSTURE = np.array([0.0, 0.915, 0.0, -1.812, 0.0, -1.156, 0.0])
"""[rad] elbow up, cup upright at (0.72, 0, 0.25) m: the null-space target and IK seed."""


def cup_arm_mjcf_path() -> Path:
    """Path of the arm's MJCF file."""
    return Path(__file__).with_name("assets") / "cup_arm.xml"


@dataclass(frozen=True)
class IkResult:
    """Joint path that carries the cup along a position path, and how well it does.

    Attributes:
        q: (P, 7) joint angles [rad].
        position_error: (P,) |cup position - target| [m].
        orientation_error: (P,) angle between the cup's axes and the upright frame [rad].
    """

    q: np.ndarray
    position_error: np.ndarray
    orientation_error: np.ndarray


@dataclass(frozen=True)
class CupArm:
    """The arm in both engines.

    Attributes:
        model: the MuJoCo model.
        pin_model: the pinocchio model of the same file.
    """

    model: mujoco.MjModel = field(init=False)
    pin_model: pin.Model = field(init=False)

    def __post_init__(self) -> None:
        path = str(cup_arm_mjcf_path())
        object.__setattr__(self, "model", mujoco.MjModel.from_xml_path(path))
        pm = pin.buildModelFromMJCF(path)
        names = [pm.names[i] for i in range(1, pm.njoints)]
        if names != list(CUP_ARM_JOINTS):
            raise InvalidData(f"pinocchio joints {names} differ from {CUP_ARM_JOINTS}")
        object.__setattr__(self, "pin_model", pm)

    @property
    def _pin_frame(self) -> int:
        return self.pin_model.getFrameId("cup", pin.FrameType.OP_FRAME)

    @property
    def _mj_qpos(self) -> np.ndarray:
        return np.array([self.model.joint(n).qposadr[0] for n in CUP_ARM_JOINTS])

    @property
    def lower(self) -> np.ndarray:
        """(7,) lower joint limits [rad]."""
        return self.pin_model.lowerPositionLimit.copy()

    @property
    def upper(self) -> np.ndarray:
        """(7,) upper joint limits [rad]."""
        return self.pin_model.upperPositionLimit.copy()

    def cup_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cup frame by pinocchio: position (3,) [m] and rotation (3, 3), q (7,) [rad]."""
        q = _check_q(q)
        data = self.pin_model.createData()
        pin.framesForwardKinematics(self.pin_model, data, q)
        m = data.oMf[self._pin_frame]
        return m.translation.copy(), m.rotation.copy()

    def cup_pose_mujoco(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cup site by MuJoCo: position (3,) [m] and rotation (3, 3), q (7,) [rad]."""
        q = _check_q(q)
        data = mujoco.MjData(self.model)
        data.qpos[self._mj_qpos] = q
        mujoco.mj_kinematics(self.model, data)
        site = data.site("cup")
        return site.xpos.copy(), site.xmat.reshape(3, 3).copy()

    def cup_positions_mujoco(self, q: np.ndarray) -> np.ndarray:
        """Cup positions (P, 3) [m] by MuJoCo along a joint path q (P, 7) (what a replay shows)."""
        q = np.asarray(q, float)
        if q.ndim != 2 or q.shape[1] != 7:
            raise ShapeMismatch(f"q must be (P, 7), got {q.shape}")
        return np.array([self.cup_pose_mujoco(qk)[0] for qk in q])

    def ik(self, targets: np.ndarray, q_init: np.ndarray | None = None, *,
           iterations: int = 50, damping: float = 1e-4, tol: float = 1e-9,
           posture_gain: float = 0.1) -> IkResult:
        """Joint path carrying the upright cup through target positions, sample after sample.

        Damped least squares on the 6-D error (position; orientation log(R^T) to R = I), in
        pinocchio's local-world-aligned frame, with a null-space pull towards
        :data:`REST_POSTURE`; each sample starts from the previous one's solution, and joints
        are clipped to their limits.

        Args:
            targets: (P, 3) cup positions [m].
            q_init: (7,) seed for the first sample (default :data:`REST_POSTURE`).
            iterations: Gauss-Newton steps per sample (the first sample gets 10x).
            damping: lambda^2 of the damped pseudo-inverse [m^2].
            tol: stop a sample once the squared 6-D error is below this.
            posture_gain: weight of the null-space step towards the rest posture.

        Returns:
            The joint path and its residual errors.

        Raises:
            ShapeMismatch: targets not (P, 3).
            InvalidParameter: iterations < 1.
        """
        targets = np.asarray(targets, float)
        if targets.ndim != 2 or targets.shape[1] != 3:
            raise ShapeMismatch(f"targets must be (P, 3), got {targets.shape}")
        if iterations < 1:
            raise InvalidParameter(f"iterations must be >= 1, got {iterations}")
        q = REST_POSTURE.copy() if q_init is None else _check_q(q_init).copy()
        data = self.pin_model.createData()
        out, pos_err, rot_err = [], [], []
        for k, x in enumerate(targets):
            n = iterations * (10 if k == 0 else 1)
            q = self._solve(data, q, x, n, damping, tol, posture_gain)
            p, r = self._pose(data, q)
            out.append(q.copy())
            pos_err.append(np.linalg.norm(p - x))
            rot_err.append(np.linalg.norm(pin.log3(r)))
        return IkResult(np.array(out), np.array(pos_err), np.array(rot_err))

    def _pose(self, data: pin.Data, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pin.framesForwardKinematics(self.pin_model, data, q)
        m = data.oMf[self._pin_frame]
        return m.translation, m.rotation

    def _solve(self, data: pin.Data, q: np.ndarray, x: np.ndarray, n: int, damping: float,
               tol: float, posture_gain: float) -> np.ndarray:
        """Damped least-squares IK of one sample (see :meth:`ik`)."""
        model, frame = self.pin_model, self._pin_frame
        for _ in range(n):
            p, r = self._pose(data, q)
            err = np.concatenate([x - p, -pin.log3(r)])
            if err @ err < tol:
                break
            pin.computeJointJacobians(model, data, q)
            jac = pin.getFrameJacobian(model, data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            inv = jac.T @ np.linalg.inv(jac @ jac.T + damping * np.eye(6))
            null = np.eye(7) - inv @ jac
            q = np.clip(q + inv @ err + posture_gain * null @ (REST_POSTURE - q),
                        self.pin_model.lowerPositionLimit, self.pin_model.upperPositionLimit)
        return q


def _check_q(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, float)
    if q.shape != (7,):
        raise ShapeMismatch(f"q must be (7,) joint angles in {CUP_ARM_JOINTS}, got {q.shape}")
    return q

"""Inverse kinematics of the cup arm: the cup carried upright through target positions.

Damped least squares on the 6-D error (position; orientation log(R^T) to R = I, the cup
upright), in pinocchio's local-world-aligned frame, with a null-space pull towards a rest
posture (one redundant DOF); each sample starts from the previous one's solution, and joints
are clipped to their limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from core.errors import InvalidParameter, ShapeMismatch

__all__ = ["IkResult", "cup_ik"]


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



def cup_ik(model: pin.Model, frame: int, targets: np.ndarray, q_init: np.ndarray,
           rest: np.ndarray, *, iterations: int = 50, damping: float = 1e-4, tol: float = 1e-9,
           posture_gain: float = 0.1,
           stop_beyond: tuple[float, float] | None = None) -> IkResult:
    """Joint path carrying the upright cup through target positions, sample after sample.

    Args:
        model: the arm's pinocchio model.
        frame: id of the cup frame in ``model``.
        targets: (P, 3) cup positions [m].
        q_init: (7,) seed for the first sample [rad].
        rest: (7,) the null-space target posture [rad].
        iterations: Gauss-Newton steps per sample (the first sample gets 10x).
        damping: lambda^2 of the damped pseudo-inverse [m^2].
        tol: stop a sample once the squared 6-D error is below this.
        posture_gain: weight of the null-space step towards the rest posture.
        stop_beyond: (position [m], angle [rad]): stop after the first sample whose errors
            exceed either (the result then ends with it); None: solve every sample.

    Returns:
        The joint path and its residual errors (P samples, or fewer with ``stop_beyond``).

    Raises:
        ShapeMismatch: targets not (P, 3).
        InvalidParameter: iterations < 1.
    """
    targets = np.asarray(targets, float)
    if targets.ndim != 2 or targets.shape[1] != 3:
        raise ShapeMismatch(f"targets must be (P, 3), got {targets.shape}")
    if iterations < 1:
        raise InvalidParameter(f"iterations must be >= 1, got {iterations}")
    q = np.array(q_init, float)
    data = model.createData()
    out, pos_err, rot_err = [], [], []
    for k, x in enumerate(targets):
        n = iterations * (10 if k == 0 else 1)
        q = _solve(model, data, frame, q, x, n, damping, tol, posture_gain, rest)
        p, r = _pose(model, data, frame, q)
        out.append(q.copy())
        pos_err.append(np.linalg.norm(p - x))
        rot_err.append(np.linalg.norm(pin.log3(r)))
        if stop_beyond is not None and (pos_err[-1] > stop_beyond[0]
                                        or rot_err[-1] > stop_beyond[1]):
            break
    return IkResult(np.array(out), np.array(pos_err), np.array(rot_err))


def _pose(model: pin.Model, data: pin.Data, frame: int, q: np.ndarray
          ) -> tuple[np.ndarray, np.ndarray]:
    pin.framesForwardKinematics(model, data, q)
    m = data.oMf[frame]
    return m.translation, m.rotation


def _solve(model: pin.Model, data: pin.Data, frame: int, q: np.ndarray, x: np.ndarray, n: int,
           damping: float, tol: float, posture_gain: float, rest: np.ndarray) -> np.ndarray:
    """Damped least-squares IK of one sample (see :func:`cup_ik`)."""
    for _ in range(n):
        p, r = _pose(model, data, frame, q)
        err = np.concatenate([x - p, -pin.log3(r)])
        if err @ err < tol:
            break
        pin.computeJointJacobians(model, data, q)
        jac = pin.getFrameJacobian(model, data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        inv = jac.T @ np.linalg.inv(jac @ jac.T + damping * np.eye(6))
        null = np.eye(q.size) - inv @ jac
        q = np.clip(q + inv @ err + posture_gain * null @ (rest - q),
                    model.lowerPositionLimit, model.upperPositionLimit)
    return q

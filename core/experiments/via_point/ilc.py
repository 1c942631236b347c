"""The via-point task's ILC step of Algorithm 1 (Eq. (68) with Eq. (79)).

From the last trial's tip path x(t):

    e(t) = (x_vp - x(t)) exp(-(t - t_vp)^2 / sigma),   sigma = 0.05 (as printed: in s^2),
    x_d(t) = kappa (x(t) + eta e(t + dt)),   kappa = 1, eta = 0.4;

the joint path by Jacobian pseudo-inverse IK (pinocchio) started from the last trial's joints,
then the weights refitted by least squares on the DMP's position map (start and goal stay the
task's).
"""

from __future__ import annotations

import numpy as np

from core.experiments.via_point.config import ViaPointCostConfig, ViaPointIlcConfig
from core.sim.planar_arm import PlanarArm
from core.trajectory import LinearRollout

__all__ = ["ilc_error", "inverse_kinematics", "fit_dmp_weights"]


def ilc_error(t: np.ndarray, tip: np.ndarray, costs: ViaPointCostConfig,
              ilc: ViaPointIlcConfig) -> np.ndarray:
    """Eq. (79): e(t) = (x_vp - x(t)) exp(-(t - t_vp)^2 / sigma), (N, 2) [m].

    Args:
        t: (N,) sample times [s].
        tip: (N, 2) tip path [m].
        costs: the via point and its time.
        ilc: the error's width sigma.
    """
    weight = np.exp(-((t - costs.via_time) ** 2) / ilc.sigma)
    return (np.asarray(costs.via_point) - tip) * weight[:, None]


def inverse_kinematics(arm: PlanarArm, q_init: np.ndarray, x_target: np.ndarray,
                       iterations: int) -> np.ndarray:
    """Jacobian pseudo-inverse IK per sample: q <- q + J^+(q) (x_d - x(q)) (pinocchio).

    Args:
        arm: the planar arm.
        q_init: (N, n) joint path to start from [rad].
        x_target: (N, 2) desired tip path [m].
        iterations: Gauss-Newton steps per sample.

    Returns:
        (N, n) joint path.
    """
    q = np.array(q_init, dtype=float)
    for k in range(len(q)):
        for _ in range(iterations):
            err = x_target[k] - arm.tip_position(q[k])
            q[k] += np.linalg.pinv(arm.tip_jacobian(q[k])) @ err
    return q


def fit_dmp_weights(linear: LinearRollout, q: np.ndarray) -> np.ndarray:
    """Least-squares weights (n, M) whose DMP path is closest to q (N, n), start/goal fixed."""
    w, *_ = np.linalg.lstsq(linear.position_matrix, q - linear.position_offset, rcond=None)
    return w.T

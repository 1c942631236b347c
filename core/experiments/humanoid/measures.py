"""Balance and fidelity of a rollout on the samples of the motion (the experiment's clock).

``zmp_inside_fraction``: the pendulum ZMP (Eqs. (55)-(57)) inside the support polygon in force
at that sample, the hull of the loaded sole sensors (:func:`core.balance.support_in_force`; a
sample after a fall counts as outside); Delta_ZMP (Eq. (65)): the CoP of the sole sensors
(Eq. (67)) minus the MSP, the centre of that polygon, squared; Delta_d (Eq. (66)): the
executed joints minus q_d, squared, summed over the 23 joints. Both criteria of Eq. (64) come
from the same executed rollout (Delta_d on the joints the robot executed, not on those
commanded: the servos lag); the commanded Delta_d is kept apart as ``delta_d_command``. A
trial that falls or whose pendulum ZMP leaves the polygon on any sample is discarded (reward 0,
as in Section 4.2).
"""

from __future__ import annotations

import numpy as np

from core.balance import (
    Rollout,
    center_of_pressure,
    com_acceleration,
    pendulum_zmp,
    support_in_force,
)
from core.experiments.humanoid.results import Measures
from core.experiments.humanoid.reward import reward
from core.experiments.humanoid.scene import MotionScene

__all__ = ["measure", "measure_steps", "zmp_path", "cop_error"]


def measure(scene: MotionScene, rollout: Rollout, q_cmd: np.ndarray) -> Measures:
    """Measures on the tracker samples of the motion; q_cmd (T, 23) commanded there."""
    return measure_steps(scene, rollout, q_cmd)[0]


def measure_steps(scene: MotionScene, rollout: Rollout, q_cmd: np.ndarray
                  ) -> tuple[Measures, np.ndarray]:
    """Measures and per-step rewards (T,): Eq. (64) on each sample / T (0 if discarded).

    Both criteria come from the same executed rollout: Delta_ZMP from its sole sensors, Delta_d
    from its measured joints (samples after a fall are missing; such a trial is discarded).
    The per-step rewards sum to the per-sample mean of Eq. (64).
    """
    idx = np.arange(scene.start, rollout.planned, scene.up)
    ok = idx[idx < len(rollout.t)]
    n = len(idx)
    inside = np.zeros(n, dtype=bool)
    cop_d2, d2 = np.full(n, np.nan), np.full(n, np.nan)
    if len(ok) >= 2:
        acc = com_acceleration(rollout.com_vel[ok], scene.rate / scene.up)
        zmp = pendulum_zmp(rollout.com[ok], acc)
        points = rollout.sole_points[ok].reshape(len(ok), 8, 3)
        forces = rollout.sole_forces[ok].reshape(len(ok), 8)
        inside[: len(ok)], msp = support_in_force(points, forces, zmp)
        cop = center_of_pressure(points, forces)
        cop_d2[: len(ok)] = np.sum((cop - msp) ** 2, axis=1)
        d2[: len(ok)] = np.sum((rollout.q[ok] - scene.q_d[: len(ok)]) ** 2, axis=1)
    delta_zmp = float(np.nanmean(cop_d2)) if np.isfinite(cop_d2).any() else float("inf")
    delta_d = float(np.nanmean(d2)) if np.isfinite(d2).any() else float("inf")
    delta_d_command = float(np.mean(np.sum((q_cmd - scene.q_d) ** 2, axis=1)))
    stable = not rollout.fell and bool(inside.all()) and bool(np.isfinite(cop_d2).all())
    lam, alpha, beta = scene.zmp_weight, scene.alpha, scene.beta
    total = reward(lam, alpha, beta, delta_zmp, delta_d) if stable else 0.0
    steps = reward(lam, alpha, beta, cop_d2, d2) / n if stable else np.zeros(n)
    far = float(np.sqrt(np.nanmax(cop_d2))) if np.isfinite(cop_d2).any() else float("inf")
    measures = Measures(bool(rollout.fell), float(inside.mean()), delta_zmp, delta_d,
                        delta_d_command, far, float(total))
    return measures, steps


def zmp_path(scene: MotionScene, rollout: Rollout) -> np.ndarray:
    """Pendulum ZMP (T, 2) [m] at the tracker samples of the motion (NaN after a fall)."""
    idx = np.arange(scene.start, rollout.planned, scene.up)
    out = np.full((len(idx), 2), np.nan)
    ok = idx[idx < len(rollout.t)]
    if len(ok) >= 2:
        acc = com_acceleration(rollout.com_vel[ok], scene.rate / scene.up)
        out[: len(ok)] = pendulum_zmp(rollout.com[ok], acc)
    return out


def cop_error(scene: MotionScene, rollout: Rollout, length: int) -> np.ndarray:
    """x_CoP - x_MSP (length, 2) [m] of a rollout at the control samples of the motion.

    Eq. (67) from the sole sensors, the MSP the centre of the polygon in force; 0 before the
    motion, after a fall and where no polygon is in force (none for the trials this is used
    on: the balanced DMP and its feed-forward probe).
    """
    n = len(rollout.t)
    cop = np.zeros((length, 2))
    if n:
        points, forces = rollout.sole_points.reshape(n, 8, 3), rollout.sole_forces.reshape(n, 8)
        centre = center_of_pressure(points, forces)
        _, msp = support_in_force(points, forces, np.nan_to_num(centre))
        cop[:n] = centre - msp
    cop[: scene.start] = 0.0
    return np.nan_to_num(cop)

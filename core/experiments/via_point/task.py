"""The via-point task as functions of the weights: trajectories, per-step costs, the ILC step.

The policy is a joint-space DMP with ``dmp.n_basis`` basis functions per joint, theta = the
forcing weights (n, M), start (q = 0, fully extended) and goal (the half circle) fixed by the
task, theta_1 = 0 (the DMP's spring-damper motion between them). With a demonstration
(:mod:`.recorded`) the start and goal are its joint path's first and last joints, the
duration its own, and theta_1 the weights fitted to its joint path. Cost per sample
t_n = n dt, n = 0 .. N - 1 (Eqs. (77)-(78)):

    r(t) = sum_i (11 - i) (K_a q''_i(t)^2 + K_u theta_i^T theta_i) / sum_i (11 - i)
    r(t_300ms) += K_vp |x_vp - x(t_300ms)|^2,      terminal cost r(N + 1) = 0.

Trials are kinematic: joint positions and accelerations come from the DMP's affine map of the
weights (:meth:`core.trajectory.DMP.linear_map`), the tip from vectorised forward kinematics
(equal to pinocchio's and MuJoCo's, tests/sim).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from core.experiments.via_point.config import ViaPointConfig
from core.experiments.via_point.ilc import fit_dmp_weights, ilc_error, inverse_kinematics
from core.experiments.via_point.recorded import TipPath, recorded_tip_path
from core.learning import PolicySearchProblem, ilc_update
from core.sim.planar_arm import PlanarArm, semicircle_configuration, tip_positions
from core.trajectory import DMP, Gains, GaussianBasis, LinearRollout

__all__ = ["ViaPointTask"]


@dataclass(frozen=True)
class ViaPointTask:
    """The task as functions of the weights: trajectories, per-step costs, the ILC step.

    Attributes:
        config: the experiment configuration.
        arm: the planar arm (MuJoCo + pinocchio).
        dmp: the joint-space DMP, its weights zero (start, goal and duration of the task).
        linear: the DMP's affine map from weights to q, q', q'' on the sample grid.
        placed: the recorded hand path and its joint path (None: the built-in start).
        theta0: (n, M) the first policy theta_1 (0, or the demonstration's fitted weights).
    """

    config: ViaPointConfig
    arm: PlanarArm = field(init=False)
    dmp: DMP = field(init=False)
    linear: LinearRollout = field(init=False)
    placed: TipPath | None = field(init=False)
    theta0: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        c, n = self.config.dmp, self.config.arm.n_links
        placed = recorded_tip_path(self.config) if self.config.demonstration.given else None
        gains = Gains(alpha_x=c.alpha_x)
        basis = GaussianBasis.along_phase(c.n_basis, gains.alpha_x)
        ends = ((np.zeros(n), semicircle_configuration(n), c.duration) if placed is None
                else (placed.q[0], placed.q[-1], float(placed.t[-1])))
        start, goal, tau = ends
        dmp = DMP(np.zeros((n, c.n_basis)), start, goal, tau, basis, np.zeros(c.n_basis), basis,
                  gains)
        linear = dmp.linear_map(c.dt)
        theta0 = np.zeros((n, c.n_basis))
        if placed is not None:
            q = np.stack([np.interp(linear.t, placed.t, placed.q[:, j]) for j in range(n)], 1)
            theta0 = fit_dmp_weights(linear, q)
        set_ = object.__setattr__
        set_(self, "arm", PlanarArm(n, self.config.arm.link_length))
        set_(self, "dmp", dmp)
        set_(self, "linear", linear)
        set_(self, "placed", placed)
        set_(self, "theta0", theta0)

    @property
    def t(self) -> np.ndarray:
        """(N,) sample times [s]."""
        return self.linear.t

    @property
    def via_index(self) -> int:
        """Index of the sample at the via time."""
        return int(np.argmin(np.abs(self.t - self.config.costs.via_time)))

    @property
    def psi(self) -> np.ndarray:
        """(N, M) basis features Psi(n) x(n) of the forcing term, the learner's activations."""
        return self.dmp.features(self.t)

    @property
    def joint_weights(self) -> np.ndarray:
        """(n,) (n + 1 - i) / sum_i (n + 1 - i): proximal joints weigh more, Eq. (77)."""
        w = np.arange(self.config.arm.n_links, 0, -1, dtype=float)
        return w / w.sum()

    def joints(self, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions and accelerations of K trials.

        Args:
            thetas: (K, n, M) weights.

        Returns:
            q (K, N, n) [rad] and q'' (K, N, n) [rad/s^2].
        """
        q, _, qdd = self.linear.apply(thetas)
        return q, qdd

    def costs(self, thetas: np.ndarray) -> np.ndarray:
        """Per-step costs of K trials, Eqs. (77)-(78); terminal cost 0.

        Args:
            thetas: (K, n, M) weights.

        Returns:
            (K, N + 1) costs.
        """
        c = self.config.costs
        q, qdd = self.joints(thetas)
        size = np.sum(thetas**2, axis=2)  # (K, n)
        r = np.einsum("i,kti->kt", self.joint_weights, c.k_a * qdd**2 + c.k_u * size[:, None, :])
        tip = tip_positions(q[:, self.via_index], self.config.arm.link_length)
        miss = np.asarray(c.via_point) - tip
        r[:, self.via_index] += c.k_vp * np.sum(miss**2, axis=1)
        return np.concatenate([r, np.zeros((len(thetas), 1))], axis=1)

    def via_distance(self, theta: np.ndarray) -> float:
        """Distance [m] of the tip from the via point at the via time for weights (n, M)."""
        q, _ = self.joints(theta[None])
        tip = self.arm.tip_position(q[0, self.via_index])
        return float(np.linalg.norm(np.asarray(self.config.costs.via_point) - tip))

    def ilc_error(self, tip: np.ndarray) -> np.ndarray:
        """Eq. (79) on this task's time grid, (N, 2) [m] (:func:`~.ilc.ilc_error`)."""
        return ilc_error(self.t, tip, self.config.costs, self.config.ilc)

    def inverse_kinematics(self, q_init: np.ndarray, x_target: np.ndarray) -> np.ndarray:
        """Pseudo-inverse IK of a tip path x_target (N, 2) from q_init (N, n) [rad]."""
        return inverse_kinematics(self.arm, q_init, x_target, self.config.ilc.ik_iterations)

    def fit_weights(self, q: np.ndarray) -> np.ndarray:
        """Least-squares weights (n, M) whose DMP path is closest to q (N, n), start/goal fixed."""
        return fit_dmp_weights(self.linear, q)

    def ilc_step(self, theta: np.ndarray) -> np.ndarray:
        """The ILC step of Algorithm 1: weights of the last trial -> ILC-updated weights.

        Args:
            theta: (n, M) weights of the last trial.

        Returns:
            (n, M) weights of the next exploration trial.
        """
        c = self.config.ilc
        q, _ = self.joints(theta[None])
        tip = tip_positions(q[0], self.config.arm.link_length)
        target = ilc_update(tip, self.ilc_error(tip), c.kappa, c.eta, c.lead)
        return self.fit_weights(self.inverse_kinematics(q[0], target))

    def problem(self) -> PolicySearchProblem:
        """The task as a learner sees it: theta_1, Psi, and the batched cost function."""
        return PolicySearchProblem(theta0=self.theta0, psi=self.psi, rollout=self.costs)

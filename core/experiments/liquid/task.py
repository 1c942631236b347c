"""The task as functions of theta: the policy, the plant, the costs and the ILC step together.

:class:`LiquidTask` builds the demonstration (:mod:`.demonstration`), its AL-DMP and speed
parameterisation (:mod:`.policy`), the knowledge base, and the arm along the AL-DMP's path
(:mod:`.plant`); a rollout of theta is its timing t(sigma) run on the plant.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from core.errors import ExperimentError
from core.experiments.liquid.config import LiquidConfig
from core.experiments.liquid.costs import step_costs, step_phases
from core.experiments.liquid.demonstration import (
    TASK_VIA_POINTS,
    demonstration,
    knowledge_base_demos,
)
from core.experiments.liquid.ilc import ilc_from_sensor
from core.experiments.liquid.plant import CupPlant, CupTrials
from core.experiments.liquid.policy import SpeedPolicy
from core.experiments.liquid.recorded import PlacedPath, recorded_path
from core.learning import PolicySearchProblem
from core.sim.cup_arm import CupArm
from core.trajectory import ALDMP

__all__ = ["LiquidTask", "uniform_speedup_limit"]


@dataclass(frozen=True)
class LiquidTask:
    """The task as functions of theta: timing, cup motion, slosh, costs, the ILC step.

    Attributes:
        config: the experiment configuration.
        demo_t: (T,) demonstration time [s].
        demo_y: (T, 3) demonstrated cup path [m].
        placed: the recorded hand path and its placement (None: the built-in demonstration).
        policy: the AL-DMP of the demonstration and its speed parameterisation.
        plant: the arm along the AL-DMP's path y(sigma), the slosh and the sensor.
        knowledge_base: five theta (1, M) from the knowledge-base demonstrations.
    """

    config: LiquidConfig
    demo_t: np.ndarray = field(init=False)
    demo_y: np.ndarray = field(init=False)
    placed: PlacedPath | None = field(init=False)
    policy: SpeedPolicy = field(init=False)
    plant: CupPlant = field(init=False)
    knowledge_base: tuple[np.ndarray, ...] = field(init=False)

    def __post_init__(self) -> None:
        c = self.config
        placed = recorded_path(c) if c.demonstration.given else None
        if placed is None:
            t, y = demonstration(np.asarray(TASK_VIA_POINTS), c.policy.demo_duration)
        else:
            t, y = placed.t, placed.y
        policy = SpeedPolicy.fit(t, y, c.policy)
        set_ = object.__setattr__
        set_(self, "placed", placed)
        set_(self, "demo_t", t)
        set_(self, "demo_y", y)
        set_(self, "policy", policy)
        kb = [SpeedPolicy.fit(tk, yk, c.policy).dmp.speed_weights
              for tk, yk in knowledge_base_demos()]
        set_(self, "knowledge_base", tuple(policy.theta_from_v(v) for v in kb))
        set_(self, "plant", CupPlant(c, policy.dmp.path(c.plant.path_steps + 1)[0]))

    # ------------------------------------------------------------ the parts, by their names
    @property
    def dmp(self) -> ALDMP:
        """The AL-DMP of the demonstration."""
        return self.policy.dmp

    @property
    def sigma(self) -> np.ndarray:
        """(J + 1,) sigma grid of the path."""
        return self.plant.sigma

    @property
    def path(self) -> np.ndarray:
        """(J + 1, 3) AL-DMP path y(sigma) [m]."""
        return self.plant.path

    @property
    def arm(self) -> CupArm:
        """The arm (MuJoCo plant, pinocchio IK)."""
        return self.plant.arm

    @property
    def joints(self) -> np.ndarray:
        """(J + 1, 7) joint path q(sigma) carrying the cup upright along ``path`` [rad]."""
        return self.plant.joints

    @property
    def centers(self) -> np.ndarray:
        """(M,) centres c_j of the speed basis (theta_j = v_j c_j)."""
        return self.policy.centers

    @property
    def theta0(self) -> np.ndarray:
        """(1, M) the demonstration's own speed profile, theta_1."""
        return self.policy.theta0

    def sigma_dot(self, thetas: np.ndarray, x: np.ndarray, scale: float = 1.0) -> np.ndarray:
        """Clamped speed profile (K, ...) [1/s] at phases x (:meth:`SpeedPolicy.sigma_dot`)."""
        return self.policy.sigma_dot(thetas, x, scale)

    @property
    def step_phases(self) -> np.ndarray:
        """(N + S,) phase of each cost step (:func:`~.costs.step_phases`)."""
        return step_phases(self.policy, self.config.costs)

    @property
    def psi(self) -> np.ndarray:
        """(N + S, M) the learner's activations: the features of theta at the steps' phases."""
        return self.policy.features(self.step_phases)

    # ------------------------------------------------------------ rollouts
    def timing(self, thetas: np.ndarray, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """t(sigma) (K, J + 1) [s] by the trapezoidal rule on 1/sigma_dot, and sigma_dot."""
        return self.policy.timing(thetas, self.plant.sigma, scale)

    def cup_motion(self, thetas: np.ndarray, scale: float = 1.0) -> dict[str, np.ndarray]:
        """The commanded cup motion of K policies (:meth:`CupPlant.cup_motion`)."""
        return self.plant.cup_motion(*self.timing(thetas, scale))

    def arm_reference(self, thetas: np.ndarray, scale: float = 1.0) -> dict[str, np.ndarray]:
        """The commanded joint motion of K policies (:meth:`CupPlant.arm_reference`)."""
        return self.plant.arm_reference(*self.timing(thetas, scale))

    def simulate(self, thetas: np.ndarray, scale: float = 1.0) -> CupTrials:
        """Run K transfers on the plant (:meth:`CupPlant.simulate`).

        Args:
            thetas: (K, 1, M) policies.
            scale: uniform speed-up factor on sigma_dot (1: as parameterised).
        """
        return self.plant.simulate(*self.timing(thetas, scale))

    def costs(self, thetas: np.ndarray) -> np.ndarray:
        """Per-step costs (K, N + S + 1) of running thetas (:meth:`step_costs`)."""
        return self.step_costs(self.simulate(thetas))

    def step_costs(self, trials: CupTrials) -> np.ndarray:
        """Per-step costs (K, N + S + 1): r(n) = max U_s - U_0 per step, r(N+1) = xi_T T."""
        return step_costs(trials, self.config)

    def ilc_step(self, theta: np.ndarray) -> np.ndarray:
        """The ILC step of Algorithm 1 after running theta (1, M) once more."""
        return self.ilc_from_sensor(theta, self.simulate(theta[None]).step_voltage[0])

    def ilc_from_sensor(self, theta: np.ndarray, step_voltage: np.ndarray) -> np.ndarray:
        """The ILC step from a trial's sensor peaks (N + S,) [V] (:func:`~.ilc.ilc_from_sensor`)."""
        return ilc_from_sensor(self.policy, self.config, theta, step_voltage)

    def problem(self) -> PolicySearchProblem:
        """The task as a learner sees it: theta_1 (the demonstration), Psi, the costs."""
        return PolicySearchProblem(theta0=self.theta0, psi=self.psi, rollout=self.costs)

    def profile(self, theta: np.ndarray, n: int = 101) -> np.ndarray:
        """Speed of the cup |dy/dt| [m/s] at sigma = k / (n - 1) for theta (1, M) (Fig. 35)."""
        sigma = np.linspace(0.0, 1.0, n)
        x = np.exp(-self.dmp.gains.alpha_x * sigma)
        speed = np.linalg.norm(self.plant.tangent, axis=1)
        return np.interp(sigma, self.sigma, speed) * self.sigma_dot(theta[None], x)[0]

    def arm_path(self, n: int = 200) -> tuple[np.ndarray, np.ndarray]:
        """Joint path (n, 7) [rad] carrying the cup along the AL-DMP path, and its IK error [m]."""
        return self.plant.arm_path(n)


def uniform_speedup_limit(task: LiquidTask, theta: np.ndarray | None = None, *,
                          tol: float = 1e-3) -> float:
    """Shortest duration [s] of a profile sped up uniformly (sigma_dot x c) without a spill.

    Bisection on the factor c (the spill is monotone in c in practice, not by proof).

    Args:
        task: the task.
        theta: (1, M) profile to speed up (default the demonstration's).
        tol: relative tolerance on c.

    Raises:
        ExperimentError: the profile spills even at its own speed.
    """
    theta = task.theta0 if theta is None else theta
    if task.simulate(theta[None]).spilled[0]:
        raise ExperimentError("the profile spills at its own speed; no uniform speed-up is dry")
    lo, hi = 1.0, 2.0
    while not task.simulate(theta[None], hi).spilled[0]:
        lo, hi = hi, 2.0 * hi
    while hi - lo > tol * lo:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if task.simulate(theta[None], mid).spilled[0] else (mid, hi)
    return float(task.simulate(theta[None], lo).duration[0])

"""The liquid-transfer experiment's configuration: one frozen group per concept.

``LiquidConfig(seed, trials, handover, ..., demonstration, hand_path, learner, policy, plant,
cup, costs, ilc)``; every
field declares its bounds next to it (:func:`core.config.param`), so the CLI
(``--set ilc.eta=0.08``), REST (``{"ilc": {"eta": 0.08}}``) and the studio refuse the same
values with the same message (:func:`core.config.make_config`). Rules that tie fields of
different groups together are checked in ``LiquidConfig.__post_init__``.
"""

from __future__ import annotations

from dataclasses import dataclass

from core.config import check_config, nested, param
from core.errors import InvalidParameter
from core.experiments.demonstration import Demonstration
from core.experiments.liquid.demonstration import TASK_VIA_POINTS
from core.learning import DirectedExplorationConfig
from core.sim.cup_arm import CUP_ARM_TIMESTEP
from core.sim.slosh import SloshParams

__all__ = [
    "HANDOVERS",
    "CUP_WORKSPACE",
    "HandPathConfig",
    "LiquidLearnerConfig",
    "SpeedPolicyConfig",
    "CupPlantConfig",
    "CupConfig",
    "LiquidCostConfig",
    "LiquidIlcConfig",
    "LiquidConfig",
]

HANDOVERS = ("policy", "best_dry", "shortest_dry")
"""What a trial hands over: Algorithm 1's last PI2 policy, its cheapest trial kept dry, or its
shortest trial kept dry (see ``LiquidConfig.handover``)."""

MAX_ITERATIONS = 1000
"""Most learning iterations (and profile / replay periods) a run may ask for."""

CUP_WORKSPACE = ((0.65, 0.85), (-0.40, 0.40), (0.05, 0.55))
"""[m] the box (x, y, z ranges of the cup's bottom centre, robot base frame) a recorded hand
path is fitted into: the arm reaches every point of a 1.25 x 2.5 x 2.5 cm grid over it with the
cup upright, each point solved alone from the rest posture (tests/experiments/
test_liquid_recorded.py checks a 10 cm grid). The built-in path lies inside it."""


@dataclass(frozen=True)
class HandPathConfig:
    """How a recorded hand path becomes the cup's path (:mod:`.recorded`; with a demonstration).

    Attributes:
        start: where the path's start is put, the cup on the tray [m] (inside
            :data:`CUP_WORKSPACE`).
        scale: uniform scale of the path about its start; 0: the largest factor <= 1 that keeps
            the whole path inside :data:`CUP_WORKSPACE` (a path that fits keeps its size).
        smoothing_hz: cut-off of the zero-phase low-pass (4th-order Butterworth, forward and
            backward) on the positions [Hz]; 0: none.
        rest_radius: the still ends are cut: the motion starts at the last sample within this
            distance of the first one and ends at the first sample within it of the last one
            [m]; 0: keep every sample.
    """

    start: tuple[float, float, float] = param(TASK_VIA_POINTS[0], ge=-2.0, le=2.0)
    scale: float = param(0.0, ge=0.0, le=10.0)
    smoothing_hz: float = param(4.0, ge=0.0, le=100.0)
    rest_radius: float = param(0.005, ge=0.0, le=0.5)

    def __post_init__(self) -> None:
        check_config(self)
        for axis, value, (lo, hi) in zip("xyz", self.start, CUP_WORKSPACE, strict=True):
            if not lo < value < hi:
                raise InvalidParameter(f"hand_path.start {axis} = {value} m must lie inside the "
                                       f"arm's workspace ({lo}, {hi}) m")


@dataclass(frozen=True)
class LiquidLearnerConfig:
    """Algorithm 1's learning parameters (:mod:`core.learning.directed`), one rollout each.

    Attributes:
        iterations: learning iterations per trial, one rollout each (the initial trial and
            the final evaluation come on top).
        n_best: N_b, best past trials reused by every PI2 update.
        exploration_std: std of the random exploration of theta [1/s].
        std_decay: factor on the exploration std after every random iteration.
        h: PI2 temperature sharpness.
        shape_rate: learning rate of the diagonal shape of the exploration covariance,
            Sigma = std^2 diag(s^2) (:mod:`core.learning.directed`; 0: Sigma = std^2 I as in
            Algorithm 1; a stated deviation).
        shape_bound: b, the shape factors s_j stay in [1/b, b].
        use_knowledge_base: start with the five knowledge-base profiles.
        use_ilc: use the ILC phase of Algorithm 1.
    """

    iterations: int = param(150, ge=1, le=MAX_ITERATIONS)
    n_best: int = param(5, ge=1, le=MAX_ITERATIONS)
    exploration_std: float = param(0.02, ge=0.0, le=10.0)
    std_decay: float = param(0.97, gt=0.0, le=1.0)
    h: float = param(10.0, gt=0.0, le=1000.0)
    shape_rate: float = param(0.4, ge=0.0, le=1.0)
    shape_bound: float = param(3.0, ge=1.0, le=100.0)
    use_knowledge_base: bool = True
    use_ilc: bool = True

    def __post_init__(self) -> None:
        check_config(self)

    def directed(self) -> DirectedExplorationConfig:
        """Algorithm 1's parameters (one rollout per iteration, no extra policy rollouts)."""
        return DirectedExplorationConfig(
            iterations=self.iterations, n_best=self.n_best,
            exploration_std=self.exploration_std, std_decay=self.std_decay,
            rollouts_per_iteration=1, h=self.h, evaluate_policy=False,
            shape_rate=self.shape_rate, shape_bound=self.shape_bound)


@dataclass(frozen=True)
class SpeedPolicyConfig:
    """The demonstration and its AL-DMP, whose speed weights are the policy.

    Attributes:
        demo_duration: duration of the built-in demonstration [s] (a recorded one keeps its own).
        n_basis: AL-DMP path basis functions.
        n_speed_basis: M, speed basis functions (parameters learned).
    """

    demo_duration: float = param(10.0, ge=1.0, le=60.0)
    n_basis: int = param(30, ge=1, le=100)
    n_speed_basis: int = param(20, ge=1, le=100)

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class CupPlantConfig:
    """How a rollout is simulated: the cup's path, the arm in MuJoCo, the slosh step.

    Attributes:
        path_steps: sigma grid of the timing quadrature and the cup's path.
        settle: simulated time after arrival [s].
        dt: slosh simulation step [s] (the slosh period is about 0.3 s).
        arm_substeps: MuJoCo arm steps per slosh step; dt / arm_substeps must be the arm
            model's step (1 ms).
        ik_points: samples of the joint path solved by IK (a cubic spline in sigma between;
            at most path_steps + 1).
        servo_bandwidth_hz: natural frequency of the arm's joint servos [Hz].
    """

    path_steps: int = param(2000, ge=10, le=100_000)
    settle: float = param(1.0, gt=0.0, le=10.0)
    dt: float = param(0.005, ge=CUP_ARM_TIMESTEP, le=0.02)
    arm_substeps: int = param(5, ge=1, le=20)
    ik_points: int = param(201, ge=20, le=100_001)
    servo_bandwidth_hz: float = param(10.0, gt=0.0, le=100.0)

    def __post_init__(self) -> None:
        check_config(self)
        step = self.dt / self.arm_substeps
        if abs(step - CUP_ARM_TIMESTEP) > 1e-9:
            raise InvalidParameter(
                f"plant.dt / plant.arm_substeps must be the arm's step {CUP_ARM_TIMESTEP} s, "
                f"got {self.dt} / {self.arm_substeps} = {step:.6g} s")
        if self.ik_points > self.path_steps + 1:
            raise InvalidParameter(f"plant.ik_points must be <= plant.path_steps + 1 = "
                                   f"{self.path_steps + 1}, got {self.ik_points}")


@dataclass(frozen=True)
class CupConfig:
    """The cup, its liquid and the spill sensor (:class:`core.sim.slosh.SloshParams`).

    Attributes:
        radius: cup radius R [m].
        fill_height: liquid depth h [m] (below cup_height).
        cup_height: cup inner height H [m].
        damping_ratio: zeta of the slosh mode.
        ring_width: width of the sensor's rim ring [m] (at most the freeboard H - h).
        threshold: U_0 [V]; the sensor reads up to 9 V.
    """

    radius: float = param(0.04, gt=0.0, le=0.5)
    fill_height: float = param(0.094, gt=0.0, le=1.0)
    cup_height: float = param(0.10, gt=0.0, le=1.0)
    damping_ratio: float = param(0.01, ge=0.0, lt=1.0)
    ring_width: float = param(0.002, gt=0.0, le=0.1)
    threshold: float = param(4.5, gt=0.0, lt=SloshParams.u_max)

    def __post_init__(self) -> None:
        check_config(self)
        self.slosh()  # the rules between the fields: h < H, w <= H - h

    def slosh(self) -> SloshParams:
        """The cup and its sensor as the slosh model takes them."""
        return SloshParams(self.radius, self.fill_height, self.cup_height, self.damping_ratio,
                           ring_width=self.ring_width, threshold=self.threshold)


@dataclass(frozen=True)
class LiquidCostConfig:
    """The per-step costs, Eqs. (73)-(74), (80).

    Attributes:
        cost_steps: N, sigma bins of the per-step cost.
        settle_steps: bins of the settle time in the per-step cost.
        xi_t: xi_T, weight of the duration in the terminal cost [1/s].
    """

    cost_steps: int = param(100, ge=1, le=10_000)
    settle_steps: int = param(20, ge=1, le=1000)
    xi_t: float = param(50.0, gt=0.0, le=1e6)

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class LiquidIlcConfig:
    """The ILC step of Algorithm 1 on the speed profile, Eqs. (69)-(72).

    Attributes:
        xi_nu: xi_nu of the ILC error [dimensionless].
        xi_d: xi_d of the ILC error [1/(s V)].
        nu_max: upper bound of sigma_dot in the ILC error [1/s].
        eta: ILC gain eta.
        kappa: ILC forgetting factor kappa.
        dt: ILC prediction step delta_t [s].
        nu_min: lower bound on the ILC's new sigma_dot [1/s] before the fit (Eq. (70) alone
            can drive it below zero where the error is large and the speed small; a stated
            deviation). 0.33 1/s is 0.29 m/s along the path: the ILC does not keep the
            demonstrations' careful starts and stops.
    """

    xi_nu: float = param(0.1, ge=0.0, le=100.0)
    xi_d: float = param(0.05, ge=0.0, le=100.0)
    nu_max: float = param(1.0, gt=0.0, le=100.0)
    eta: float = param(0.08, ge=0.0, le=10.0)
    kappa: float = param(1.0, ge=0.0, le=1.0)
    dt: float = param(0.1, ge=0.0, le=10.0)
    nu_min: float = param(0.33, ge=0.0, le=10.0)

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class LiquidConfig:
    """Configuration of the liquid-transfer experiment (JSON-safe fields, all defaulted).

    Attributes:
        seed: root seed; trial s draws from SeedSequence([seed, s]).
        trials: independent learning trials (8 in the thesis).
        handover: what a trial hands over (and its final evaluation rollout runs): "policy",
            Algorithm 1's last PI2 policy theta_{I+1}; "best_dry", the learning trial with the
            lowest total cost C among those whose sensor never read over U_0; "shortest_dry",
            the shortest such trial. The simulation is deterministic, so a dry trial run again
            is dry again; with "policy" nothing guarantees that.
        profile_every: record the speed profile every this many iterations (Fig. 35).
        replay_every: add the arm's joint path, timed by the iteration's rollout, to the
            progress report of iteration 1, every k-th and the last one
            (:mod:`core.experiments.replay`; 0: never).
        demonstration: a recording segment whose hand path the cup follows (its duration is
            the demonstration's); none: the built-in demonstration (``policy.demo_duration``).
        hand_path: how the recorded hand path is placed in the arm's reach.
        learner: Algorithm 1's learning parameters.
        policy: the demonstration and the AL-DMP speed parameterisation.
        plant: the simulated arm and the time grids of a rollout.
        cup: the cup, its liquid and the spill sensor.
        costs: the per-step costs.
        ilc: the ILC step.
    """

    seed: int = param(0, ge=0, le=2**31 - 1)
    trials: int = param(8, ge=1, le=100)
    handover: str = param("shortest_dry", choices=HANDOVERS)
    profile_every: int = param(10, ge=1, le=MAX_ITERATIONS)
    replay_every: int = param(0, ge=0, le=MAX_ITERATIONS)
    demonstration: Demonstration = nested(Demonstration)
    hand_path: HandPathConfig = nested(HandPathConfig)
    learner: LiquidLearnerConfig = nested(LiquidLearnerConfig)
    policy: SpeedPolicyConfig = nested(SpeedPolicyConfig)
    plant: CupPlantConfig = nested(CupPlantConfig)
    cup: CupConfig = nested(CupConfig)
    costs: LiquidCostConfig = nested(LiquidCostConfig)
    ilc: LiquidIlcConfig = nested(LiquidIlcConfig)

    def __post_init__(self) -> None:
        check_config(self)
        if self.plant.path_steps < 10 * self.costs.cost_steps:
            raise InvalidParameter(
                f"plant.path_steps must be >= 10 costs.cost_steps = "
                f"{10 * self.costs.cost_steps}, got {self.plant.path_steps}")

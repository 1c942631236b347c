"""The via-point experiment's configuration: one frozen group per concept.

``ViaPointConfig(seed, series, methods, replay_every, demonstration, hand_path, learner, dmp,
arm, costs, ilc)``; every
field declares its bounds next to it (:func:`core.config.param`), so the CLI
(``--set learner.iterations=50``), REST (``{"learner": {"iterations": 50}}``) and the studio
refuse the same values with the same message (:func:`core.config.make_config`). Rules that tie
fields of different groups together are checked in ``ViaPointConfig.__post_init__``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.config import check_config, nested, param
from core.errors import InvalidParameter
from core.experiments.demonstration import Demonstration
from core.learning import DirectedExplorationConfig

__all__ = [
    "METHODS",
    "PLANES",
    "REACH_MARGIN",
    "TipPathConfig",
    "ViaPointLearnerConfig",
    "ViaPointDmpConfig",
    "PlanarArmConfig",
    "ViaPointCostConfig",
    "ViaPointIlcConfig",
    "ViaPointConfig",
]

METHODS = ("pi2", "directed")
"""Plain PI2 (random exploration only) and directed exploration (Algorithm 1 with ILC)."""

MAX_ITERATIONS = 10_000
"""Most learning iterations (and the longest replay period) a run may ask for."""

PLANES = ("xy", "xz", "yz")
"""Which two coordinates of a 3-D hand path are the arm's plane (x, y of the arm)."""

REACH_MARGIN = 0.9
"""A recorded tip path stays within this fraction of the arm's reach n L (off full stretch,
where the arm is singular)."""


@dataclass(frozen=True)
class TipPathConfig:
    """How a recorded hand path becomes the arm's tip path (:mod:`.recorded`).

    Lengths are fractions of the arm's reach n L (1 m for the thesis's arm), so that the rule
    fits any arm; ``|centre| + radius`` <= 0.9 keeps every placed point reachable, off full
    stretch.

    Attributes:
        plane: the hand path's two coordinates that become the arm's (x, y) when it has three
            or more ("xy", "xz" or "yz"); a 2-D path is taken as it is.
        centre: where the centre of the path's bounding box is put [fraction of the reach].
        radius: the path is scaled uniformly about its box's centre by the largest factor <= 1
            that keeps every point within this distance of ``centre`` [fraction of the reach].
    """

    plane: str = param("xy", choices=PLANES)
    centre: tuple[float, float] = param((0.4, 0.3), ge=-REACH_MARGIN, le=REACH_MARGIN)
    radius: float = param(0.35, gt=0.0, le=REACH_MARGIN)

    def __post_init__(self) -> None:
        check_config(self)
        far = math.hypot(*self.centre) + self.radius
        if far > REACH_MARGIN + 1e-12:
            raise InvalidParameter(f"hand_path: |centre| + radius = {far:.4g} (fractions of "
                                   f"the arm's reach) must be <= {REACH_MARGIN}")


@dataclass(frozen=True)
class ViaPointLearnerConfig:
    """Algorithm 1's learning parameters, shared by both methods.

    Attributes:
        iterations: learning iterations per series.
        rollouts_per_iteration: trials per random-exploration iteration (both methods).
        n_best: N_b, best past trials reused by every PI2 update.
        exploration_std: std of the random exploration of the weights [weight units].
        std_decay: factor on the exploration std after every random iteration.
        h: PI2 temperature sharpness.
    """

    iterations: int = param(200, ge=1, le=MAX_ITERATIONS)
    rollouts_per_iteration: int = param(10, ge=1, le=1000)
    n_best: int = param(10, ge=1, le=MAX_ITERATIONS)
    exploration_std: float = param(5.0, ge=0.0, le=1e4)
    std_decay: float = param(0.99, gt=0.0, le=1.0)
    h: float = param(10.0, gt=0.0, le=1000.0)

    def __post_init__(self) -> None:
        check_config(self)

    def directed(self) -> DirectedExplorationConfig:
        """The Algorithm 1 parameters shared by both methods (the policy evaluated each time)."""
        return DirectedExplorationConfig(
            iterations=self.iterations,
            n_best=self.n_best,
            exploration_std=self.exploration_std,
            std_decay=self.std_decay,
            rollouts_per_iteration=self.rollouts_per_iteration,
            h=self.h,
            evaluate_policy=True,
        )


@dataclass(frozen=True)
class ViaPointDmpConfig:
    """The joint-space DMP: the movement's time grid and the forcing basis.

    Attributes:
        duration: movement time [s].
        dt: sample time [s] (at most duration / 2).
        n_basis: basis functions per joint.
        alpha_x: DMP phase gain (1, not the library default ln 100: with ln 100 the phase is
            0.06 at 300 ms and K_u theta^T theta swamps the task).
    """

    duration: float = param(0.5, gt=0.0, le=10.0)
    dt: float = param(0.01, ge=1e-4, le=5.0)
    n_basis: int = param(5, ge=1, le=100)
    alpha_x: float = param(1.0, gt=0.0, le=100.0)

    def __post_init__(self) -> None:
        check_config(self)
        if not self.dt <= self.duration / 2:
            raise InvalidParameter(f"dmp.dt must be in (0, dmp.duration / 2 = "
                                   f"{self.duration / 2}] s, got {self.dt}")


@dataclass(frozen=True)
class PlanarArmConfig:
    """The planar arm (:class:`core.sim.planar_arm.PlanarArm`).

    Attributes:
        n_links: links of the arm.
        link_length: [m].
    """

    n_links: int = param(10, ge=1, le=50)
    link_length: float = param(0.1, gt=0.0, le=10.0)

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class ViaPointCostConfig:
    """The per-sample costs, Eqs. (77)-(78).

    Attributes:
        via_point: (x, y) [m] (within the arm's reach).
        via_time: [s] (at most dmp.duration, or the demonstration's duration).
        k_a: weight of squared joint accelerations [1/(rad/s^2)^2].
        k_u: weight of theta^T theta per sample.
        k_vp: weight of the squared via-point distance [1/m^2].
    """

    via_point: tuple[float, float] = param((0.5, 0.5), ge=-1000.0, le=1000.0)
    via_time: float = param(0.3, gt=0.0, le=10.0)
    k_a: float = param(0.1, ge=0.0, le=1e12)
    k_u: float = param(0.5, ge=0.0, le=1e12)
    k_vp: float = param(1e8, ge=0.0, le=1e12)

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class ViaPointIlcConfig:
    """The ILC step of Algorithm 1 (Eq. (68) with Eq. (79)) and its inverse kinematics.

    Attributes:
        sigma: width of the Gaussian weighting of the ILC error, Eq. (79) [s^2].
        kappa: ILC forgetting factor kappa.
        eta: ILC gain eta.
        lead: samples the ILC error is read ahead (Eq. (68): 1).
        ik_iterations: Gauss-Newton steps per sample of the pseudo-inverse IK.
    """

    sigma: float = param(0.05, gt=0.0, le=100.0)
    kappa: float = param(1.0, ge=0.0, le=1.0)
    eta: float = param(0.4, ge=0.0, le=10.0)
    lead: int = param(1, ge=0, le=1000)
    ik_iterations: int = param(3, ge=0, le=100)

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class ViaPointConfig:
    """Configuration of the via-point experiment (JSON-safe fields, all with defaults).

    Attributes:
        seed: root seed; series s of method m draws from SeedSequence([seed, m, s]).
        series: learning series per method (15 in the thesis).
        methods: which of "pi2", "directed" to run.
        replay_every: add the policy's joint path to the progress report of iteration 1,
            of every k-th and of the last iteration (:mod:`core.experiments.replay`; 0: never).
        demonstration: a recording segment whose hand path, mapped onto the arm, is the first
            policy (the DMP fitted to its joint path; its duration replaces dmp.duration);
            none: the built-in start (the DMP from the extended arm to the half circle).
        hand_path: how the recorded hand path is mapped onto the arm's plane.
        learner: Algorithm 1's learning parameters.
        dmp: the joint-space DMP.
        arm: the planar arm.
        costs: the per-sample costs.
        ilc: the ILC step.
    """

    seed: int = param(0, ge=0, le=2**31 - 1)
    series: int = param(15, ge=1, le=100)
    methods: tuple[str, ...] = param(METHODS, choices=METHODS, min_items=1,
                                     max_items=len(METHODS))
    replay_every: int = param(0, ge=0, le=MAX_ITERATIONS)
    demonstration: Demonstration = nested(Demonstration)
    hand_path: TipPathConfig = nested(TipPathConfig)
    learner: ViaPointLearnerConfig = nested(ViaPointLearnerConfig)
    dmp: ViaPointDmpConfig = nested(ViaPointDmpConfig)
    arm: PlanarArmConfig = nested(PlanarArmConfig)
    costs: ViaPointCostConfig = nested(ViaPointCostConfig)
    ilc: ViaPointIlcConfig = nested(ViaPointIlcConfig)

    def __post_init__(self) -> None:
        check_config(self)
        if not self.demonstration.given and not self.costs.via_time <= self.dmp.duration:
            raise InvalidParameter(
                f"costs.via_time must be in (0, dmp.duration={self.dmp.duration}] s, "
                f"got {self.costs.via_time}")
        reach = self.arm.n_links * self.arm.link_length
        if math.hypot(*self.costs.via_point) > reach:
            raise InvalidParameter(f"costs.via_point {self.costs.via_point} m is out of the "
                                   f"arm's reach ({reach:.4g} m from the base)")


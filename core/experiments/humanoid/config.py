"""Configuration of the humanoid imitation experiment: nested groups, bounds next to each field.

``HumanoidConfig(seed, demonstration, motions, tracker, stance, control_rate, policy, learner,
exploration, reward, replay_every)``; built from nested JSON or dotted keys
(``learner.iterations=40``) by :func:`core.config.make_config`. The defaults are the settings
``bench/humanoid.py`` evaluates (docs/experiments/humanoid.md says how they were found).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.config import check_config, nested, param
from core.errors import InvalidParameter
from core.experiments.demonstration import Demonstration
from core.experiments.humanoid.motions import CLIPS, MOTIONS

__all__ = ["HumanoidConfig", "TrackerConfig", "StanceConfig", "SupportConfig", "PolicyConfig",
           "LearnerConfig",
           "ExplorationConfig", "RewardConfig", "SCALE_PAIRINGS", "PHYSICS_RATE", "SAMPLE_RATE"]

SCALE_PAIRINGS = ("initial", "msp", "units", "text")
"""How alpha and beta of Eq. (64) are chosen (see :func:`core.experiments.humanoid.reward`)."""
PHYSICS_RATE = 480.0  # [Hz] the G1 scene's physics rate (core.sim.humanoid.build_scene_spec)
SAMPLE_RATE = 30.0  # [Hz] the experiment's clock of measures and policy samples (any data rate)
_MAX_FACTOR = 10.0  # exploration factors beyond this leave the linear range of every direction


@dataclass(frozen=True)
class TrackerConfig:
    """The scripted demonstrator's tracker noise, and the low-pass filter of retargeted joints.

    Attributes:
        position_noise: tracker position noise [m] (scripted motions only: recorded motion
            capture brings its own).
        angle_noise: tracker orientation noise [rad] (scripted motions only).
        filter_cutoff: low-pass cut-off of the retargeted joints [Hz], applied at the data's
            own rate, below the Nyquist frequency of the experiment's 30 Hz clock.
    """

    position_noise: float = param(0.01, ge=0.0, le=0.5)
    angle_noise: float = param(0.035, ge=0.0, le=math.pi)
    filter_cutoff: float = param(3.0, gt=0.0, lt=SAMPLE_RATE / 2)

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class StanceConfig:
    """Where the robot's feet stand: the demonstrator's stance, scaled, within these limits.

    Attributes:
        min_width: least lateral distance of the foot centres [m].
        max_width: largest lateral distance of the foot centres [m].
        max_stagger: largest fore-aft distance of the foot centres [m].
        max_yaw: the most a foot turns from the heading [rad] (the person's feet turned out).
        from_demonstrator: place the feet as the person's (scaled by the leg lengths) or, if
            False, side by side at the robot's default width (0.236 m).
    """

    min_width: float = param(0.16, ge=0.12, le=0.5)
    max_width: float = param(0.36, ge=0.12, le=0.5)
    max_stagger: float = param(0.24, ge=0.0, le=0.35)
    max_yaw: float = param(0.4, ge=0.0, le=0.8)
    from_demonstrator: bool = True

    def __post_init__(self) -> None:
        check_config(self)
        if self.min_width > self.max_width:
            raise InvalidParameter(f"stance.min_width={self.min_width} must be <= "
                                   f"stance.max_width={self.max_width}")


@dataclass(frozen=True)
class SupportConfig:
    """Changing support (beyond the thesis): a lifted foot of the demonstrator's is lifted too.

    Attributes:
        change: follow the demonstrator's lifted feet (False: both feet stay down, as in the
            thesis).
        lead: how long before a planned lift the CoG starts moving over the stance foot [s].
        lift_height: ankle rise that counts as a lifted foot [m].
        lift_speed: ankle speed above which a third of that rise counts [m / s].
        min_swing: shortest lift that counts [s].
        reach_x: farthest fore-aft place of the swing foot from the stance foot [m].
        max_width: farthest lateral place of the swing foot [m].
        max_height: highest the swing foot is lifted [m].
    """

    change: bool = True
    lead: float = param(0.6, ge=0.0, le=3.0)
    lift_height: float = param(0.05, gt=0.0, le=0.5)
    lift_speed: float = param(0.4, gt=0.0, le=10.0)
    min_swing: float = param(0.15, ge=0.0, le=2.0)
    reach_x: float = param(0.3, ge=0.0, le=0.5)
    max_width: float = param(0.4, ge=0.16, le=0.6)
    max_height: float = param(0.25, ge=0.0, le=0.5)

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class PolicyConfig:
    """The DMP that encodes the balanced transfer and the blend parameters PoWER explores.

    Attributes:
        basis_rate: DMP basis functions per joint per second of motion [1 / s] (at least 2,
            at most one per two control samples): fast punches need about 14 / s.
        n_blend: policy parameters per direction (coarse blend basis over the DMP's basis
            functions, see :class:`~core.experiments.humanoid.policy.Policy`).
    """

    basis_rate: float = param(14.0, gt=0.0, le=60.0)
    n_blend: int = param(8, ge=1, le=100)

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class LearnerConfig:
    """PoWER's iterations and what the experiment hands over.

    Attributes:
        iterations: PoWER iterations per motion (each runs the current policy once, to measure
            it, and ``rollouts`` exploring trials).
        rollouts: exploring trials per iteration.
        n_best: PoWER's N_b, best past trials reused; the policy stays at its start until
            N_b trials exist (as Algorithm 1).
        keep_balance: hand over the iterate of highest reward (64) among those whose
            Delta_ZMP does not exceed the balanced DMP's (iterate 0, which always qualifies)
            instead of the last iterate (False, as Algorithm 1): learning may trade stability
            for fidelity while it explores, never in what it hands over.
    """

    iterations: int = param(40, ge=1, le=1000)
    rollouts: int = param(4, ge=1, le=64)
    n_best: int = param(10, ge=1, le=1000)
    keep_balance: bool = True

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class ExplorationConfig:
    """Standard deviation of PoWER's exploration of theta, and its factor per direction.

    Attributes:
        std: standard deviation of the exploration of theta (dimensionless: 1 moves a basis
            function's weights all the way from the balanced to the demonstrated DMP).
        legs: factor on ``std`` for the legs' "towards the demonstration" blend while their
            error does not dominate (the legs keep the robot up).
        legs_dominant: that factor when the legs' share of the balanced transfer's Delta_d
            is at least ``legs_share``: then fidelity is mostly the legs'. 0 by default: on
            the real clips that error is the stance's kinematic mismatch, and a trial along
            this row tips the robot (the legs explore their null-space row instead).
        legs_share: the share of Delta_d (Eq. (66)) over which the legs' error dominates.
        towards: factor on ``std`` for the "towards the demonstration" blends of the waist and
            the arms.
        null: factor on ``std`` for the null-space blends of every group (towards
            q_r + (I - J_a^+ J_a)(q_d - q_r): fidelity that, to first order, moves neither the
            CoG nor the feet, so the legs explore it too).
        amplitude: factor on ``std`` for the amplitude blends of every group: shrinking a
            motion trades fidelity for stability (0 by default: the CoG shifts give stability
            without that trade).
        feedforward: factor on ``std`` for the balanced feed-forward blend (waist and arms,
            with its CoG compensation; unit: one ILC step, see
            :func:`~core.experiments.humanoid.whole_body.whole_body_rows`).
        cog: factor on ``std`` for the CoG preview-shift blend (unit: the measured
            least-squares cancellation of the initial CoP error).
    """

    std: float = param(0.5, gt=0.0, le=_MAX_FACTOR)
    legs: float = param(0.0, ge=0.0, le=_MAX_FACTOR)
    legs_dominant: float = param(0.0, ge=0.0, le=_MAX_FACTOR)
    legs_share: float = param(0.5, ge=0.0, le=1.0)
    towards: float = param(1.0, ge=0.0, le=_MAX_FACTOR)
    null: float = param(2.0, ge=0.0, le=_MAX_FACTOR)
    amplitude: float = param(0.0, ge=0.0, le=_MAX_FACTOR)
    feedforward: float = param(1.0, ge=0.0, le=_MAX_FACTOR)
    cog: float = param(1.0, ge=0.0, le=_MAX_FACTOR)

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class RewardConfig:
    """Eq. (64): r = lambda / (1 + alpha Delta_ZMP) + (1 - lambda) / (1 + beta Delta_d).

    Attributes:
        zmp_weight: lambda, the weight of the ZMP term (1 - lambda weighs fidelity). The
            thesis took 0.6 for waving while squatting and 0.4 for boxing (Section 4.2).
        scale_pairing: how alpha and beta are chosen, one of :data:`SCALE_PAIRINGS`
            (:func:`~core.experiments.humanoid.reward.reward_scales`).
    """

    zmp_weight: float = param(0.3, ge=0.0, le=1.0)
    scale_pairing: str = param("initial", choices=SCALE_PAIRINGS)

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class HumanoidConfig:
    """Configuration of the humanoid imitation experiment (all JSON-safe).

    Attributes:
        seed: seed of the tracker noise and of PoWER's exploration.
        demonstration: a recording segment whose skeleton stream the robot imitates; when
            none is given, the built-in ``motions``.
        motions: built-in motions (:data:`~core.experiments.humanoid.motions.MOTIONS`),
            imitated when no demonstration is given: by default the real clips (the scripted
            ``boxing`` and ``waving_squat`` are test fixtures).
        tracker: the scripted tracker's noise and the joints' filter.
        stance: where the feet stand.
        support: changing support (a lifted foot of the demonstrator's).
        control_rate: rate of the balance controller and of the servo references [Hz], a
            whole multiple of the experiment's 30 Hz clock; the servos need it to divide the
            physics rate (480 Hz).
        policy: the DMP and the blend parameterisation.
        learner: PoWER's iterations and the hand-over.
        exploration: the exploration of theta.
        reward: lambda and the scales of Eq. (64).
        replay_every: add the current policy's commanded joints (base held standing) to the
            progress report of a motion's iteration 1, every k-th and the last one
            (:mod:`core.experiments.replay`; 0: never).
    """

    seed: int = param(0, ge=0, le=2**31 - 1)
    demonstration: Demonstration = nested(Demonstration)
    motions: tuple[str, ...] = param(tuple(CLIPS), choices=tuple(sorted(MOTIONS)),
                                     min_items=1, max_items=8)
    tracker: TrackerConfig = nested(TrackerConfig)
    stance: StanceConfig = nested(StanceConfig)
    support: SupportConfig = nested(SupportConfig)
    control_rate: float = param(120.0, ge=SAMPLE_RATE, le=PHYSICS_RATE)
    policy: PolicyConfig = nested(PolicyConfig)
    learner: LearnerConfig = nested(LearnerConfig)
    exploration: ExplorationConfig = nested(ExplorationConfig)
    reward: RewardConfig = nested(RewardConfig)
    replay_every: int = param(0, ge=0, le=1000)

    def __post_init__(self) -> None:
        check_config(self)
        ratio = self.control_rate / SAMPLE_RATE
        if abs(ratio - round(ratio)) > 1e-9:
            raise InvalidParameter(f"control_rate={self.control_rate} Hz must be a whole "
                                   f"multiple of the experiment's {SAMPLE_RATE:.0f} Hz clock")

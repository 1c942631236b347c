"""Humanoid imitation (thesis Sections 3.1 and 4.2): direct copy, balanced transfer, then PoWER.

For each motion the demonstrator is tracked (30 Hz, noisy), retargeted to the G1's joints and
low-pass filtered (q_d). Then, each in MuJoCo from the same standing start:

(a) *direct*: q_d is sent to the servos as it is; *balanced*: the task-priority controller
    (Eq. (63)) runs at ``control_rate`` and its output q_r is sent instead.
(b) the balanced q_r is encoded as a DMP (23 DOF, ``n_basis`` functions; the weights are the
    least-squares fit of the DMP's exact rollout, which is linear in them, to q_r; the forcing
    regression of ``DMP.fit`` left a 2-15 times larger fit error) and improved by PoWER under
    reward (64): r = lambda / (1 + alpha Delta_ZMP) + (1 - lambda) / (1 + beta Delta_d).
    PoWER's parameters are the DMP's shape parameters restricted to fixed directions in weight
    space, each modulated in time by ``n_blend`` coarse parameters (see ``_Policy``). Per joint
    group (legs, waist, right arm, left arm): towards the demonstration's own DMP fit; towards
    q_r + (I - J_a^+ J_a)(q_d - q_r), the part of the fidelity gap in the balance task's null
    space (it moves neither the CoG nor the feet to first order); scaling the motion's
    amplitude. Then two whole-body rows (``_whole_body``): a CoG preview shift (J_a^+, feet
    kept) against the initial rollout's measured CoP error, and a balanced feed-forward, the
    initial rollout's servo error q_r - q_exec added to the waist and arm commands (one step of
    iterative learning control; not the legs, whose servo error is the torque that carries the
    body) together with the CoG shift that cancels the CoP error it adds. Each CoG shift mixes
    the pendulum inverse of the error and its 90-degree lead by least squares on the measured
    CoP responses of two small probe rollouts (``_cog_shifts``, ``_cancelling``).
    Each trial plays the DMP open loop (no balance controller); a trial that falls or whose
    pendulum ZMP leaves the support polygon on any sample gets reward 0 (it is discarded, as in
    Section 4.2). PoWER gets per-step rewards: Eq. (64) evaluated on each sample's squared
    errors, divided by the number of samples (their sum is the per-sample mean of (64)). As in
    Algorithm 1, the policy stays at its start until N_b trials exist.

Why fidelity and stability were opposed, and what changed. Delta_d used to be taken on the
commanded joints while Delta_ZMP came from the executed rollout's sensors. But the position
servos lag: on waving the arms executed 20 times farther from q_d than they were commanded
(seed 1: 0.0105 vs 0.0005 rad^2; the executed Delta_d is 0.0186), so the commands were already
at the demonstration and every ZMP gain had to cost commanded fidelity (the previous result:
waving Delta_d +135 %). Eq. (64) scores one trajectory zeta with both terms, so both are now
measured on it: Delta_d on the joints the robot executed (``delta_d``; the commanded one is kept
as ``delta_d_command``). The ZMP error of waving is 84 % in 0.6-1.5 Hz (seed 1): the stance is
an oscillator (ankle servos, 2 x 400 N m/rad, against m g h ~ 210 N m/rad and m h^2 ~ 13 kg m^2:
about 1 Hz, damping ratio ~0.15) that the 1 Hz waving drives at resonance; a 5 mm CoG command at
1 Hz moved the CoG 12 mm, 125 degrees late. A CoG preview shift with the right phase cancels
most of it for mm of leg motion, almost free in fidelity; feed-forward on the arms buys
fidelity but, arms then waving fully, excites the stance more, which its own CoG shift
cancels. The amplitude direction, which trades fidelity for stability, is off by default
(``amplitude_exploration = 0``). Tried and dropped: exploring all 23 x N weights directly (in 20
iterations of 4 trials the search in ~10^3 dimensions did not lower Delta_d at all); a CoG
shift by the pendulum inverse alone (the resonance's lag made it raise Delta_ZMP with either
sign); the two shifts and the feed-forward as separate rows for PoWER (the feed-forward only
pays together with its compensation, which independent exploration rarely samples: waving
Delta_d -9 % after 100 iterations, seed 1).

Measures, on the tracker's samples of the motion (after a 0.5 s stand and a 1 s blend-in):
``zmp_inside_fraction`` (pendulum ZMP, Eqs. (55)-(57), inside the stance support polygon; a
sample after a fall counts as outside), Delta_ZMP (Eq. (65), CoP of the sole sensors (Eq. (67))
minus the MSP, squared) and Delta_d (Eq. (66), executed joints minus q_d, squared, summed over
the 23 joints), all from the same MuJoCo rollout.

Settings (lambda, exploration, ``keep_balance``) were chosen on tuning seeds 1-4;
``bench/humanoid.py`` evaluates seed 0. lambda = 0.6 for waving (more weight on the ZMP) and 0.4
for boxing (more on fidelity), as in Section 4.2 (Fig. 27-28). With the feed-forward explored at
full scale (``feedforward_exploration = 1``) and the last iterate handed over, boxing's Delta_ZMP
fell 5-8 % on seeds 1 / 2 but rose 16-19 % on seeds 3 / 4 (and 0): fully executed punches excite
the stance more than the linear CoG compensation cancels. lambda 0.45 or a doubled CoG
exploration did not change that (seeds 3 / 4: +10 to +20 %). Exploring the feed-forward at 0.3
and handing over the best iterate whose Delta_ZMP does not rise (``keep_balance``) gave, boxing
on seeds 1-4, Delta_d -75 / -74 / -47 / -74 % at Delta_ZMP -19 / -19 / -0.3 / -11 %, and waving on
seeds 1 / 2 Delta_d -38 / -48 % at Delta_ZMP -65 / -60 % (100 iterations each).

Scale factors (INDEX.md's doubt). The text pairs alpha = 1/|q_max - q_min|^2 with Delta_ZMP and
beta = 1/d(MSP)^2 with Delta_d; the units say the reverse. On the G1, |q_max - q_min|^2 summed
over the 23 joints is about 370 rad^2, so whichever term it scales barely varies (its changes
over learning are below 1e-4 of the reward) and PoWER cannot learn that criterion; and with
d(MSP)^2 (0.0125 m^2 here) alpha Delta_ZMP stays near 0.04, so even lambda = 0.8 hardly
weighs the ZMP. The default ``scale_pairing="initial"`` takes the thesis's stated purpose,
"scaling Delta_ZMP and Delta_d into the same range", literally: alpha = 1/Delta_ZMP and
beta = 1/Delta_d of the balanced transfer, so both terms start at 1/2 of their weight.
``"msp"`` (both by 1/d(MSP)^2), ``"units"`` (alpha = 1/d(MSP)^2, beta = 1/|q_max - q_min|^2)
and ``"text"`` (alpha = 1/|q_max - q_min|^2, beta = 1/d(MSP)^2) are there to compare.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from core.balance.controller import BalanceController
from core.balance.playback import Rollout, com_acceleration, play_references
from core.balance.retarget import Retargeter, smooth_joints
from core.balance.skeleton import MOTIONS, TRACKER_FPS, demonstrate
from core.balance.zmp import (
    GRAVITY,
    center_of_pressure,
    inside_polygon,
    pendulum_inverse,
    pendulum_zmp,
    polygon_center,
    polygon_radius,
)
from core.errors import ExperimentError, InvalidParameter
from core.experiments.replay import check_replay_every, g1_replay, replay_due
from core.learning.power import PoWER
from core.sim.humanoid import G1_JOINTS, Humanoid
from core.trajectory.dmp import DMP

__all__ = ["HumanoidConfig", "HumanoidResult", "MotionResult", "Measures", "run_humanoid",
           "plot_humanoid"]

_STAND, _BLEND = 0.5, 1.0  # [s] standing still, then blending into the motion
PLOT_JOINTS = ("r_shoulder_pitch_joint", "r_shoulder_roll_joint", "r_shoulder_yaw_joint",
               "r_elbow_pitch_joint", "l_shoulder_pitch_joint", "l_elbow_pitch_joint",
               "torso_joint", "l_leg_knee_joint")
"""Joints shown in the Fig. 26/29-like plots (SFE, SAA, HR, EB of each arm, TR, knee)."""


@dataclass(frozen=True)
class HumanoidConfig:
    """Configuration of the humanoid imitation experiment (all JSON-safe).

    Attributes:
        seed: seed of the tracker noise and of PoWER's exploration.
        motions: demonstrated motions, a subset of ``core.balance.MOTIONS``.
        iterations: PoWER iterations per motion (each runs the current policy once, to measure
            it, and ``rollouts`` exploring trials).
        rollouts: exploring trials per iteration.
        n_basis: DMP basis functions per joint.
        n_blend: policy parameters per joint group (coarse blend basis, see ``_Policy``).
        n_best: PoWER's N_b, best past trials reused.
        exploration: standard deviation of the exploration of theta (dimensionless: 1 moves
            a basis function's weights all the way from the balanced to the demonstrated DMP).
        leg_exploration: factor on ``exploration`` for the legs, which keep the robot up.
        null_exploration: factor on ``exploration`` for the null-space blends of every group
            (towards q_r + (I - J_a^+ J_a)(q_d - q_r): fidelity that, to first order, moves
            neither the CoG nor the feet, so the legs explore it too).
        amplitude_exploration: factor on ``exploration`` for the amplitude blends of every
            group, for motions with lambda > 0.5 only: shrinking a motion trades fidelity for
            stability (0 by default: the CoG shifts give stability without that trade).
        feedforward_exploration: factor on ``exploration`` for the balanced feed-forward blend
            (waist and arms, with its CoG compensation; unit: one ILC step, see
            ``_whole_body``).
        cog_exploration: factor on ``exploration`` for the CoG preview-shift blend (unit: the
            measured least-squares cancellation of the initial CoP error).
        zmp_weight_waving: lambda of Eq. (64) for ``waving_squat`` (more weight on the ZMP).
        zmp_weight_boxing: lambda of Eq. (64) for ``boxing`` (more weight on fidelity).
        scale_pairing: "initial", "msp", "units" or "text", see the module docstring.
        control_rate: rate of the balance controller and of the servo references [Hz].
        position_noise: tracker position noise [m].
        angle_noise: tracker orientation noise [rad].
        filter_cutoff: low-pass cut-off of the retargeted joints [Hz].
        replay_every: add the current policy's commanded joints (base held standing) to the
            progress report of a motion's iteration 1, every k-th and the last one
            (:mod:`core.experiments.replay`; 0: never).
        keep_balance: hand over the iterate of highest reward (64) among those whose
            Delta_ZMP does not exceed the balanced DMP's (iterate 0, which always qualifies)
            instead of the last iterate (False, as Algorithm 1): learning may trade stability
            for fidelity while it explores, never in what it hands over.
    """

    seed: int = 0
    motions: tuple[str, ...] = ("boxing", "waving_squat")
    iterations: int = 40
    rollouts: int = 4
    n_basis: int = 100
    n_blend: int = 8
    n_best: int = 10
    exploration: float = 0.5
    leg_exploration: float = 0.0
    amplitude_exploration: float = 0.0
    null_exploration: float = 1.0
    feedforward_exploration: float = 0.3
    cog_exploration: float = 1.0
    zmp_weight_waving: float = 0.6
    zmp_weight_boxing: float = 0.4
    scale_pairing: str = "initial"
    control_rate: float = 120.0
    position_noise: float = 0.01
    angle_noise: float = 0.035
    filter_cutoff: float = 3.0
    replay_every: int = 0
    keep_balance: bool = True

    def __post_init__(self) -> None:
        unknown = [m for m in self.motions if m not in MOTIONS]
        if unknown or not self.motions:
            raise InvalidParameter(f"motions {list(self.motions)} must be a non-empty subset of "
                                   f"{sorted(MOTIONS)}")
        for name in ("iterations", "rollouts", "n_basis", "n_best", "n_blend"):
            if getattr(self, name) < 1:
                raise InvalidParameter(f"{name} = {getattr(self, name)} must be >= 1")
        for name in ("zmp_weight_waving", "zmp_weight_boxing"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise InvalidParameter(f"{name} = {getattr(self, name)} must be in [0, 1]")
        if self.scale_pairing not in ("initial", "msp", "units", "text"):
            raise InvalidParameter(f"scale_pairing {self.scale_pairing!r} is not one of "
                                   "'initial', 'msp', 'units', 'text'")
        ratio = self.control_rate / TRACKER_FPS
        if ratio < 1 or abs(ratio - round(ratio)) > 1e-9:
            raise InvalidParameter(f"control_rate {self.control_rate} Hz must be a whole "
                                   f"multiple of the tracker's {TRACKER_FPS:.0f} Hz")
        check_replay_every(self.replay_every)
        if self.exploration <= 0:
            raise InvalidParameter(f"exploration {self.exploration} rad must be > 0")
        for name in ("leg_exploration", "null_exploration", "amplitude_exploration",
                     "feedforward_exploration", "cog_exploration"):
            if getattr(self, name) < 0:
                raise InvalidParameter(f"{name} = {getattr(self, name)} must be >= 0")

    def zmp_weight(self, motion: str) -> float:
        """Lambda of Eq. (64) for ``motion``."""
        return self.zmp_weight_waving if motion.startswith("waving") else self.zmp_weight_boxing


@dataclass(frozen=True)
class Measures:
    """Balance and fidelity of one run in MuJoCo.

    Attributes:
        fell: the robot fell.
        zmp_inside_fraction: share of samples with the pendulum ZMP inside the polygon.
        delta_zmp: Eq. (65) with the sensors' CoP [m^2].
        delta_d: Eq. (66) with the joints the robot executed (measured in MuJoCo) [rad^2].
        delta_d_command: Eq. (66) with the joints commanded to the servos instead [rad^2].
        max_zmp_distance: largest |CoP - MSP| [m].
        reward: Eq. (64) (0 for a discarded trial).
    """

    fell: bool
    zmp_inside_fraction: float
    delta_zmp: float
    delta_d: float
    delta_d_command: float
    max_zmp_distance: float
    reward: float


@dataclass(frozen=True)
class MotionResult:
    """Everything measured for one motion.

    Attributes:
        motion: its name.
        zmp_weight: lambda used.
        alpha: scale of Delta_ZMP in Eq. (64) [1 / m^2].
        beta: scale of Delta_d in Eq. (64) [1 / rad^2].
        direct: the direct copy.
        balanced: the balanced transfer (Eq. (63)).
        initial: the DMP of the balanced transfer before learning.
        learned: the learned DMP (the policy of iteration ``chosen_iteration``).
        curve: per iteration, the current policy's Measures (index 0: before learning).
        chosen_iteration: the iterate handed over (see ``HumanoidConfig.keep_balance``).
        t: tracker sample times (T,) [s] of the motion.
        plot_joints: joint names of the traces.
        q_demo, q_balanced, q_learned: traces (T, J) [rad] of ``plot_joints``.
        zmp_direct, zmp_balanced: pendulum ZMP paths (T, 2) [m] (NaN after a fall).
        polygon: stance support polygon (M, 2) [m]; msp (2,) [m].
    """

    motion: str
    zmp_weight: float
    alpha: float
    beta: float
    direct: Measures
    balanced: Measures
    initial: Measures
    learned: Measures
    curve: tuple[Measures, ...]
    chosen_iteration: int
    t: np.ndarray
    plot_joints: tuple[str, ...]
    q_demo: np.ndarray
    q_balanced: np.ndarray
    q_learned: np.ndarray
    zmp_direct: np.ndarray
    zmp_balanced: np.ndarray
    polygon: np.ndarray
    msp: np.ndarray


@dataclass(frozen=True)
class HumanoidResult:
    """Result of :func:`run_humanoid`.

    Attributes:
        config: the configuration run.
        motions: one result per motion, in config order.
        controller_step_us: mean wall time of one balance-controller step [us].
        controller_step_p99_us: 99th percentile of the step time [us].
        controller_step_max_us: slowest step [us] (the first steps warm caches up).
    """

    config: HumanoidConfig
    motions: tuple[MotionResult, ...]
    controller_step_us: float
    controller_step_p99_us: float
    controller_step_max_us: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form (arrays as nested lists, NaN as None)."""
        return _json_safe({"config": asdict(self.config), "motions": [asdict(m) for m in
                           self.motions], "controller_step_us": self.controller_step_us,
                           "controller_step_p99_us": self.controller_step_p99_us,
                           "controller_step_max_us": self.controller_step_max_us})


def _json_safe(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_json_safe(v) for v in x]
    if isinstance(x, np.ndarray):
        return _json_safe(x.tolist())
    if isinstance(x, float | np.floating):
        return float(x) if np.isfinite(x) else None
    if isinstance(x, np.bool_ | np.integer):
        return x.item()
    return x


# ---------------------------------------------------------------- the scene for one motion
@dataclass(frozen=True)
class _Scene:
    h: Humanoid
    qpos0: np.ndarray
    rate: float
    up: int
    start: int  # first control sample of the motion
    q_d: np.ndarray  # (T, 23) demonstrated at the tracker samples
    polygon: np.ndarray
    msp: np.ndarray
    alpha: float
    beta: float
    zmp_weight: float


def _demonstration(h: Humanoid, motion: str, cfg: HumanoidConfig, rng: np.random.Generator
                   ) -> np.ndarray:
    tracks = demonstrate(motion, rng, cfg.position_noise, cfg.angle_noise)
    return smooth_joints(Retargeter(h).joints(tracks), tracks.fps, cfg.filter_cutoff)


def _upsample(q: np.ndarray, up: int) -> np.ndarray:
    t_in = np.arange(len(q)) * up
    t_out = np.arange((len(q) - 1) * up + 1)
    return np.stack([np.interp(t_out, t_in, q[:, j]) for j in range(q.shape[1])], axis=1)


def _with_preroll(q0: np.ndarray, motion: np.ndarray, rate: float) -> np.ndarray:
    n_stand, n_blend = round(_STAND * rate), round(_BLEND * rate)
    w = 0.5 * (1.0 - np.cos(np.pi * np.arange(n_blend) / n_blend))
    return np.vstack([np.tile(q0, (n_stand, 1)), q0 + w[:, None] * (motion[0] - q0), motion])


def _measure(scene: _Scene, rollout: Rollout, q_cmd: np.ndarray) -> Measures:
    """Measures on the tracker samples of the motion; q_cmd (T, 23) commanded there."""
    return _measure_steps(scene, rollout, q_cmd)[0]


def _measure_steps(scene: _Scene, rollout: Rollout, q_cmd: np.ndarray
                   ) -> tuple[Measures, np.ndarray]:
    """Measures and per-step rewards (T,): Eq. (64) on each sample / T (0 if discarded).

    Both criteria come from the same executed rollout: Delta_ZMP from its sole sensors, Delta_d
    from its measured joints (samples after a fall are missing; such a trial is discarded).
    """
    idx = np.arange(scene.start, rollout.planned, scene.up)
    ok = idx[idx < len(rollout.t)]
    n = len(idx)
    inside = np.zeros(n, dtype=bool)
    cop_d2, d2 = np.full(n, np.nan), np.full(n, np.nan)
    if len(ok) >= 2:
        acc = com_acceleration(rollout.com_vel[ok], scene.rate / scene.up)
        zmp = pendulum_zmp(rollout.com[ok], acc)
        inside[: len(ok)] = inside_polygon(zmp, scene.polygon)
        cop = center_of_pressure(rollout.sole_points[ok].reshape(len(ok), 8, 3),
                                 rollout.sole_forces[ok].reshape(len(ok), 8))
        cop_d2[: len(ok)] = np.sum((cop - scene.msp) ** 2, axis=1)
        d2[: len(ok)] = np.sum((rollout.q[ok] - scene.q_d[: len(ok)]) ** 2, axis=1)
    delta_zmp = float(np.nanmean(cop_d2)) if np.isfinite(cop_d2).any() else float("inf")
    delta_d = float(np.nanmean(d2)) if np.isfinite(d2).any() else float("inf")
    delta_d_command = float(np.mean(np.sum((q_cmd - scene.q_d) ** 2, axis=1)))
    stable = not rollout.fell and bool(inside.all()) and bool(np.isfinite(cop_d2).all())
    reward = _reward(scene, delta_zmp, delta_d) if stable else 0.0
    steps = _reward(scene, cop_d2, d2) / n if stable else np.zeros(n)
    far = float(np.sqrt(np.nanmax(cop_d2))) if np.isfinite(cop_d2).any() else float("inf")
    measures = Measures(bool(rollout.fell), float(inside.mean()), delta_zmp, delta_d,
                        delta_d_command, far, float(reward))
    return measures, steps


def _reward(scene: _Scene, delta_zmp: Any, delta_d: Any) -> Any:
    """Eq. (64): lambda / (1 + alpha Delta_ZMP) + (1 - lambda) / (1 + beta Delta_d)."""
    lam = scene.zmp_weight
    return lam / (1 + scene.alpha * delta_zmp) + (1 - lam) / (1 + scene.beta * delta_d)


def _scene(h: Humanoid, motion: str, cfg: HumanoidConfig, rng: np.random.Generator) -> _Scene:
    q_d = _demonstration(h, motion, cfg, rng)
    q0 = h.stance_joints()
    qpos0 = h.standing_qpos(q0)
    polygon = BalanceController(h, qpos0).polygon
    msp = polygon_center(polygon)
    ranges = float(np.sum((h.upper - h.lower) ** 2))
    d_msp = polygon_radius(polygon) ** 2
    alpha, beta = {"msp": (1 / d_msp, 1 / d_msp), "units": (1 / d_msp, 1 / ranges),
                   "text": (1 / ranges, 1 / d_msp), "initial": (np.nan, np.nan)}[cfg.scale_pairing]
    up = round(cfg.control_rate / TRACKER_FPS)
    start = round(_STAND * cfg.control_rate) + round(_BLEND * cfg.control_rate)
    return _Scene(h, qpos0, cfg.control_rate, up, start, q_d, polygon, msp, alpha, beta,
                  cfg.zmp_weight(motion))


# ---------------------------------------------------------------- (a) direct and balanced
def _direct(scene: _Scene) -> tuple[Measures, Rollout]:
    ref = _with_preroll(scene.h.stance_joints(), _upsample(scene.q_d, scene.up), scene.rate)
    rollout = play_references(scene.h, scene.qpos0, ref, scene.rate)
    return _measure(scene, rollout, ref[scene.start::scene.up]), rollout


def _balanced_references(scene: _Scene
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Controller output q_r, its null-space target, CoG shift maps and step wall times.

    Shapes: q_r and the target (T_c, 23) [rad], the maps (T_c, 23, 2) [rad / m], times (T_c,) [s].
    The null-space target is q_r + (I - J_a^+ J_a)(q_d - q_r): the part of the fidelity gap
    that moves neither the horizontal CoG nor the feet (to first order, Eq. (63)). The CoG shift
    map is J_a^+'s CoG columns (:meth:`BalanceController.com_shift_map`) at each step.
    """
    q_d = _with_preroll(scene.h.stance_joints(), _upsample(scene.q_d, scene.up), scene.rate)
    qdot_d = np.gradient(q_d, 1.0 / scene.rate, axis=0)
    controller = BalanceController(scene.h, scene.qpos0)
    out, null, times = np.empty_like(q_d), np.empty_like(q_d), np.empty(len(q_d))
    shift = np.empty((len(q_d), q_d.shape[1], 2))
    for k in range(len(q_d)):
        tic = time.perf_counter()
        out[k] = controller.step(q_d[k], qdot_d[k], 1.0 / scene.rate)
        times[k] = time.perf_counter() - tic
        null[k] = out[k] + controller.nullspace_part(q_d[k] - out[k])
        shift[k] = controller.com_shift_map()
    return out, null, shift, times


def _play(scene: _Scene, ref: np.ndarray) -> tuple[Measures, Rollout]:
    rollout = play_references(scene.h, scene.qpos0, ref, scene.rate)
    return _measure(scene, rollout, ref[scene.start::scene.up]), rollout


def _zmp_path(scene: _Scene, rollout: Rollout) -> np.ndarray:
    idx = np.arange(scene.start, rollout.planned, scene.up)
    out = np.full((len(idx), 2), np.nan)
    ok = idx[idx < len(rollout.t)]
    if len(ok) >= 2:
        acc = com_acceleration(rollout.com_vel[ok], scene.rate / scene.up)
        out[: len(ok)] = pendulum_zmp(rollout.com[ok], acc)
    return out


# ---------------------------------------------------------------- (b) DMP + PoWER
_RIDGE = 1e-7  # relative ridge of the position least-squares fit of the DMP weights
_GROUPS = ("_leg_", "torso", "r_shoulder|r_elbow", "l_shoulder|l_elbow")
"""Joint groups of the policy: legs, waist, right arm, left arm."""
_KINDS = ("towards", "null", "amplitude")
"""Per-group policy directions, in the order of theta's rows (then ``_WHOLE``)."""
_WHOLE = ("feedforward", "cog")
"""Whole-body rows after the per-group ones: balanced feed-forward, CoG preview shift."""
_PROBE = 0.1  # theta of the probes that measure the CoP response of the CoG shifts


def _group_of(name: str) -> int:
    for g, pattern in enumerate(_GROUPS):
        if any(p in name for p in pattern.split("|")):
            return g
    raise ExperimentError(f"joint {name!r} is in no policy group")


def _bumps(t: np.ndarray, n: int, duration: float) -> np.ndarray:
    """Normalised Gaussian bumps (T, n) evenly spread over [0, duration] (width = spacing)."""
    centers = np.linspace(0.0, duration, n)
    width = duration / max(n - 1, 1)
    act = np.exp(-0.5 * ((t[:, None] - centers[None, :]) / width) ** 2)
    return act / act.sum(axis=1, keepdims=True)


@dataclass(frozen=True)
class _Policy:
    """DMP shape parameters as time-varying blends of fixed directions in weight space.

    w(theta) = w_b + sum_r D_r * (B theta_r)  (B theta_r (N,) scales basis function n's column),
    with w_b (23, N) the balanced DMP and D_r (23, N) the directions (see ``_directions``);
    theta (R, M). ``blend`` B (N, M) spreads the M coarse parameters over the DMP's N basis
    functions by their peak times; ``psi`` (T, M) is B at the tracker samples.
    """

    dmp: DMP
    balanced_weights: np.ndarray  # (23, N)
    position_matrix: np.ndarray  # (T_c, N)
    position_offset: np.ndarray  # (T_c, 23)
    gram: np.ndarray  # (N, N), ridge-regularised M^T M
    psi: np.ndarray  # (T, M)
    blend: np.ndarray  # (N, M)
    directions: np.ndarray  # (R, 23, N)

    def fit(self, y: np.ndarray) -> np.ndarray:
        """Weights (23, N) whose rollout fits y (T_c, 23) best (ridge least squares)."""
        return self.fit_change(y - self.position_offset)

    def fit_change(self, dy: np.ndarray) -> np.ndarray:
        """Weight change (23, N) whose rollout change fits dy (T_c, 23) best (linear)."""
        return np.linalg.solve(self.gram, self.position_matrix.T @ dy).T

    def weights(self, theta: np.ndarray) -> np.ndarray:
        return self.balanced_weights + np.einsum("rjn,rn->jn", self.directions,
                                                 theta @ self.blend.T)

    def references(self, preroll: np.ndarray, theta: np.ndarray) -> np.ndarray:
        motion = self.position_offset + self.position_matrix @ self.weights(theta).T
        return np.vstack([preroll, motion])


def _policy(scene: _Scene, balanced: np.ndarray, n_basis: int, n_blend: int) -> _Policy:
    """The balanced DMP and its linear rollout map; no directions yet."""
    motion = balanced[scene.start:]
    t = np.arange(len(motion)) / scene.rate
    dmp = DMP.fit(t, motion, n_basis)
    lin = dmp.linear_map(1.0 / scene.rate, t[-1])
    if lin.position_matrix.shape[0] != len(motion):
        raise ExperimentError(f"DMP grid has {lin.position_matrix.shape[0]} samples, the motion "
                              f"{len(motion)}")
    m = lin.position_matrix
    gram = m.T @ m
    gram += _RIDGE * np.trace(gram) / len(gram) * np.eye(len(gram))
    peaks = t[np.argmax(dmp.activations(t), axis=0)]
    policy = _Policy(dmp, np.zeros((len(G1_JOINTS), n_basis)), m, lin.position_offset, gram,
                     _bumps(t[:: scene.up], n_blend, t[-1]), _bumps(peaks, n_blend, t[-1]),
                     np.zeros((0, len(G1_JOINTS), n_basis)))
    return replace(policy, balanced_weights=policy.fit(motion))


def _cop_error(scene: _Scene, rollout: Rollout, length: int) -> np.ndarray:
    """x_CoP - x_MSP (length, 2) [m] of a rollout at the control samples of the motion.

    Eq. (67) from the sole sensors; 0 before the motion and after a fall (none for the trials
    this is used on: the balanced DMP and its feed-forward probe).
    """
    n = len(rollout.t)
    cop = np.zeros((length, 2))
    if n:
        cop[:n] = center_of_pressure(rollout.sole_points.reshape(n, 8, 3),
                                     rollout.sole_forces.reshape(n, 8)) - scene.msp
    cop[: scene.start] = 0.0
    return np.nan_to_num(cop)


def _cog_shifts(scene: _Scene, error: np.ndarray, shift: np.ndarray, height: float
                ) -> np.ndarray:
    """Joint changes (2, T_c, 23) [rad] moving the CoG against a CoP error (T_c, 2) [m].

    The CoP error e(t) of an executed rollout (Eq. (67)) is turned into a CoG shift by
    inverting the pendulum (55)-(57) over the whole motion
    (:func:`~core.balance.zmp.pendulum_inverse`, T^2 = z_CoG / g, ``height`` = z_CoG [m]):
    dc - T^2 dc'' = -e would cancel e if the robot were that pendulum (a preview of the known
    motion, as in Kajita's ZMP preview control, ref. [95] of Section 3.1). The servos and the
    stance make the robot a lightly damped oscillator instead (ankle servos against the body's
    inertia and gravity: about 1 Hz on the G1, where the waving excites it) whose phase lag the
    pendulum does not know, so two shifts are returned, dc and T d(dc)/dt (90 degrees ahead),
    and PoWER learns their mix. Each is mapped to the joints by the controller's J_a^+ (CoG
    columns), so the feet keep their relative pose.
    """
    period = float(np.sqrt(height / GRAVITY))
    dc = -pendulum_inverse(error, period, scene.rate)
    lead = period * np.gradient(dc, 1.0 / scene.rate, axis=0)
    return np.stack([np.einsum("tjk,tk->tj", shift, u) for u in (dc, lead)])


def _directions(scene: _Scene, policy: _Policy, balanced: np.ndarray, null: np.ndarray
                ) -> np.ndarray:
    """The per-group directions (3 G, 23, N), rows in ``_KINDS`` order per group.

    Per joint group: towards the demonstration's own DMP fit; towards the null-space target
    q_r + (I - J_a^+ J_a)(q_d - q_r) (fidelity that moves neither the CoG nor the feet, to first
    order); the motion's amplitude (w_b minus a still posture at its mean).
    """
    motion = balanced[scene.start:]
    masks = _group_masks()
    w_b = policy.balanced_weights
    whole = {"towards": policy.fit(_upsample(scene.q_d, scene.up)) - w_b,
             "null": policy.fit(null[scene.start:]) - w_b,
             "amplitude": w_b - policy.fit(np.broadcast_to(motion.mean(axis=0), motion.shape))}
    return np.array([whole[kind] * mask for mask in masks for kind in _KINDS])


def _group_masks() -> list[np.ndarray]:
    groups = np.array([_group_of(name) for name in G1_JOINTS])
    return [(groups == g)[:, None] for g in range(len(_GROUPS))]


def _feedforward(scene: _Scene, policy: _Policy, balanced: np.ndarray, rollout: Rollout
                 ) -> np.ndarray:
    """Servo feed-forward (23, N): the rollout's q_r - q_exec added to the command (waist, arms).

    One step of iterative learning control: the servos lag and sag, so the robot executes less
    than it is told. Not for the legs: a stance leg's servo error is the torque that carries the
    body, and "compensating" it moves the base and the CoP, not the limb.
    """
    motion = balanced[scene.start:]
    executed = motion.copy()
    done = len(rollout.t) - scene.start
    if done > 0:
        executed[:done] = rollout.q[scene.start:]
    legs = _group_masks()[0]
    return policy.fit_change(motion - executed) * ~legs


class _Prober:
    """Plays probe commands (no learning trials) and measures their CoP errors (T_c, 2) [m]."""

    def __init__(self, scene: _Scene, policy: _Policy, preroll: np.ndarray) -> None:
        self.scene, self.policy, self.preroll = scene, policy, preroll

    def error(self, weights_change: np.ndarray) -> tuple[np.ndarray, Rollout]:
        p = self.policy
        motion = p.position_offset + p.position_matrix @ (p.balanced_weights
                                                          + weights_change).T
        ref = np.vstack([self.preroll, motion])
        rollout = play_references(self.scene.h, self.scene.qpos0, ref, self.scene.rate)
        return _cop_error(self.scene, rollout, len(ref)), rollout


def _cancelling(scene: _Scene, prober: _Prober, base: np.ndarray, target: np.ndarray,
                shifts: np.ndarray, policy: _Policy) -> np.ndarray:
    """The mix of the two CoG shifts (2, 23, N) that best cancels ``target`` (T_c, 2) [m].

    The CoP responses of the two shifts are measured (probes of size ``_PROBE``, linear for
    such small shifts, from the commands ``base`` (23, N) change) and the mix is their least
    squares against -target on the motion's samples. The robot's phase lag is thus measured,
    not modelled. Returns the mixed weight change (23, N).
    """
    reference, _ = prober.error(base)
    rows = [policy.fit_change(dq[scene.start:]) for dq in shifts]
    responses = [(prober.error(base + _PROBE * row)[0] - reference) / _PROBE for row in rows]
    cut = slice(scene.start, None)
    a = np.stack([r[cut].ravel() for r in responses], axis=1)
    mix = np.linalg.lstsq(a, -target[cut].ravel(), rcond=None)[0]
    return mix[0] * rows[0] + mix[1] * rows[1]


def _whole_body(scene: _Scene, policy: _Policy, balanced: np.ndarray, shift: np.ndarray,
                preroll: np.ndarray, initial: Rollout) -> np.ndarray:
    """The whole-body rows (2, 23, N): balanced feed-forward, then the CoG preview shift.

    The CoG shift cancels the initial rollout's CoP error; the feed-forward comes with the
    CoG shift that cancels the CoP error it adds (arms executed as demonstrated excite the
    stance more than lagging ones), so neither row trades fidelity for balance to first order.
    Both mixes are measured on probe rollouts (:func:`_cancelling`).
    """
    prober = _Prober(scene, policy, preroll)
    height = float(np.mean(initial.com[:, 2]))
    e0 = _cop_error(scene, initial, len(shift))
    cog = _cancelling(scene, prober, np.zeros_like(policy.balanced_weights), e0,
                      _cog_shifts(scene, e0, shift, height), policy)
    forward = _feedforward(scene, policy, balanced, initial)
    added = prober.error(forward)[0] - e0
    forward = forward + _cancelling(scene, prober, forward, added,
                                    _cog_shifts(scene, added, shift, height), policy)
    return np.array([forward, cog])


def _exploration(cfg: HumanoidConfig, zmp_weight: float) -> np.ndarray:
    """Standard deviation (3 G + 2,) of each theta row: per group ``_KINDS``, then ``_WHOLE``."""
    amplitude = cfg.amplitude_exploration if zmp_weight > 0.5 else 0.0
    per_group = [{"towards": cfg.leg_exploration if g == 0 else 1.0,
                  "null": cfg.null_exploration, "amplitude": amplitude}
                 for g in range(len(_GROUPS))]
    factors = [p[kind] for p in per_group for kind in _KINDS]
    factors += [cfg.feedforward_exploration, cfg.cog_exploration]
    return cfg.exploration * np.array(factors)


def _learn(scene: _Scene, balanced: np.ndarray, null: np.ndarray, shift: np.ndarray,
           cfg: HumanoidConfig, rng: np.random.Generator,
           report: Callable[[Measures, np.ndarray], None]
           ) -> tuple[Measures, Measures, tuple[Measures, ...], int, np.ndarray]:
    policy = _policy(scene, balanced, cfg.n_basis, cfg.n_blend)
    preroll = balanced[: scene.start]
    history_theta: list[np.ndarray] = []
    history_reward: list[np.ndarray] = []

    def trial(params: np.ndarray) -> tuple[Measures, Rollout]:
        ref = policy.references(preroll, params)
        rollout = play_references(scene.h, scene.qpos0, ref, scene.rate)
        measures, steps = _measure_steps(scene, rollout, ref[scene.start::scene.up])
        history_theta.append(params)
        history_reward.append(np.append(steps, 0.0))
        return measures, rollout

    sigma = _exploration(cfg, scene.zmp_weight)
    theta = np.zeros((len(sigma), cfg.n_blend))
    policy = replace(policy, directions=np.zeros((len(sigma), *policy.balanced_weights.shape)))
    initial, initial_rollout = trial(theta)  # theta = 0: the balanced DMP, any directions
    policy = replace(policy, directions=np.concatenate([
        _directions(scene, policy, balanced, null),
        _whole_body(scene, policy, balanced, shift, preroll, initial_rollout)]))
    learner = PoWER(n_best=cfg.n_best)
    curve, thetas = [initial], [theta]
    for _ in range(cfg.iterations):
        for _ in range(cfg.rollouts):
            trial(theta + rng.normal(0.0, 1.0, theta.shape) * sigma[:, None])
        if len(history_theta) >= cfg.n_best:  # as Algorithm 1: wait for N_b trials
            theta = learner.update(theta, np.array(history_theta), np.array(history_reward),
                                   policy.psi)
        curve.append(trial(theta)[0])
        thetas.append(theta)
        report(curve[-1], policy.references(preroll, theta)[scene.start::scene.up])
    chosen = _chosen_iteration(curve, cfg.keep_balance)
    learned_ref = policy.references(preroll, thetas[chosen])
    learned, _ = _play(scene, learned_ref)
    return initial, learned, tuple(curve), chosen, learned_ref[scene.start::scene.up]


def _chosen_iteration(curve: list[Measures], keep_balance: bool) -> int:
    """The iterate to hand over: the last, or the best admissible one (``keep_balance``)."""
    if not keep_balance:
        return len(curve) - 1
    limit = curve[0].delta_zmp
    admissible = [0] + [k for k, m in enumerate(curve[1:], 1)
                        if not m.fell and m.delta_zmp <= limit]
    return max(admissible, key=lambda k: (curve[k].reward, k))


# ---------------------------------------------------------------- driver
def run_humanoid(config: HumanoidConfig = HumanoidConfig(),
                 on_progress: Callable[[int, dict[str, float]], None] | None = None
                 ) -> HumanoidResult:
    """Run parts (a) and (b) for every motion of ``config``.

    Args:
        config: the experiment configuration.
        on_progress: called once per learning iteration (over all motions, in order) with a
            running step index from 0 and that iteration's current-policy measures (and
            its "replay" when ``config.replay_every`` asks for it).

    Returns:
        The result (JSON via ``to_dict``).
    """
    h = Humanoid()
    rng = np.random.default_rng(config.seed)
    step = 0
    results, step_times = [], []

    def report(motion_index: int) -> Callable[[Measures], None]:
        def call(m: Measures, q_cmd: np.ndarray) -> None:
            nonlocal step
            if on_progress is not None:
                metrics: dict[str, Any] = {"motion": float(motion_index), "delta_d": m.delta_d,
                                           "delta_zmp": m.delta_zmp, "reward": m.reward,
                                           "fell": float(m.fell)}
                if replay_due(config.replay_every, step % config.iterations + 1,
                              config.iterations):
                    metrics["replay"] = g1_replay(q_cmd, TRACKER_FPS, scene.qpos0[:7]).to_dict()
                on_progress(step, metrics)
            step += 1
        return call

    for i, motion in enumerate(config.motions):
        scene = _scene(h, motion, config, rng)
        direct, direct_rollout = _direct(scene)
        balanced_ref, null_ref, shift, times = _balanced_references(scene)
        step_times.append(times)
        balanced, balanced_rollout = _play(scene, balanced_ref)
        if config.scale_pairing == "initial":
            scene = replace(scene, alpha=1.0 / balanced.delta_zmp, beta=1.0 / balanced.delta_d)
            balanced = _measure(scene, balanced_rollout, balanced_ref[scene.start::scene.up])
        initial, learned, curve, chosen, q_learned = _learn(scene, balanced_ref, null_ref, shift,
                                                             config, rng, report(i))
        cols = [G1_JOINTS.index(n) for n in PLOT_JOINTS]
        results.append(MotionResult(
            motion=motion, zmp_weight=scene.zmp_weight, alpha=scene.alpha, beta=scene.beta,
            direct=direct, balanced=balanced, initial=initial, learned=learned, curve=curve,
            chosen_iteration=chosen, t=np.arange(len(scene.q_d)) / TRACKER_FPS,
            plot_joints=PLOT_JOINTS,
            q_demo=scene.q_d[:, cols], q_balanced=balanced_ref[scene.start::scene.up][:, cols],
            q_learned=q_learned[:, cols], zmp_direct=_zmp_path(scene, direct_rollout),
            zmp_balanced=_zmp_path(scene, balanced_rollout), polygon=scene.polygon,
            msp=scene.msp))
    all_times = np.concatenate(step_times)
    return HumanoidResult(config, tuple(results), float(all_times.mean() * 1e6),
                          float(np.percentile(all_times, 99) * 1e6), float(all_times.max() * 1e6))


# ---------------------------------------------------------------- plots
def plot_humanoid(result: HumanoidResult, out_dir: Path) -> list[Path]:
    """Joint plots (Fig. 26/29), learning curves (Fig. 27/28) and ZMP paths, as PNG files.

    Returns:
        The written paths.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for m in result.motions:
        paths.append(_plot_joints(plt, m, out_dir / f"humanoid_{m.motion}_joints.png"))
        paths.append(_plot_curves(plt, m, out_dir / f"humanoid_{m.motion}_learning.png"))
        paths.append(_plot_zmp(plt, m, out_dir / f"humanoid_{m.motion}_zmp.png"))
    return paths


def _plot_joints(plt: Any, m: MotionResult, path: Path) -> Path:
    fig, axes = plt.subplots(len(m.plot_joints) // 2, 2, figsize=(10, 9), sharex=True)
    for j, ax in enumerate(axes.T.ravel()):
        ax.plot(m.t, m.q_demo[:, j], color="tab:blue", label="tracked (demonstrated)")
        ax.plot(m.t, m.q_balanced[:, j], color="tab:green", label="balanced transfer")
        ax.plot(m.t, m.q_learned[:, j], color="tab:red", label="learned DMP")
        ax.set_ylabel(f"{m.plot_joints[j].replace('_joint', '')} [rad]", fontsize=7)
    axes[0, 0].legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(f"{m.motion}: demonstrated, balanced and learned joints")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _plot_curves(plt: Any, m: MotionResult, path: Path) -> Path:
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.6))
    it = np.arange(len(m.curve))
    a.plot(it, [c.delta_zmp for c in m.curve], "o-", ms=3)
    a.axhline(m.balanced.delta_zmp, color="tab:green", ls="--", label="balanced transfer")
    a.set(xlabel="iteration", ylabel="Delta_ZMP [m^2]", title="ZMP error (65)")
    b.plot(it, [c.delta_d for c in m.curve], "o-", ms=3, color="tab:red")
    b.axhline(m.balanced.delta_d, color="tab:green", ls="--", label="balanced transfer")
    b.set(xlabel="iteration", ylabel="Delta_d [rad^2]", title="trajectory error (66)")
    a.legend(fontsize=7)
    fig.suptitle(f"{m.motion}: PoWER, lambda = {m.zmp_weight}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _plot_zmp(plt: Any, m: MotionResult, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(5, 5))
    poly = np.vstack([m.polygon, m.polygon[:1]])
    ax.plot(poly[:, 0], poly[:, 1], "k-", label="support polygon")
    ax.plot(*m.msp, "k+", ms=12, label="MSP")
    ax.plot(m.zmp_direct[:, 0], m.zmp_direct[:, 1], ".", ms=3, color="tab:orange",
            label="direct copy")
    ax.plot(m.zmp_balanced[:, 0], m.zmp_balanced[:, 1], ".", ms=3, color="tab:green",
            label="balanced")
    ax.set(xlabel="x [m]", ylabel="y [m]", title=f"{m.motion}: pendulum ZMP (55)-(57)")
    ax.set_aspect("equal")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
